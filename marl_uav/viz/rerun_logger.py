"""Log episodes of :class:`~marl_uav.envs.UAVNetworkEnv` to Rerun (rerun-sdk 0.41).

The logger reads the env after ``reset`` and after every ``step`` (its read-only properties, its
``stats`` and the step's ``infos``) and computes no physics. It writes to an explicit
``rerun.RecordingStream``; :func:`open_recording` makes one for a sink (a spawned viewer, a
``.rrd`` file or a running viewer's gRPC URL) and sends :func:`blueprint`.

Entities (coordinates are the env's metres; Rerun's 2D view draws y downwards)::

    map/area                 the area's boundary (static)
    map/devices              devices: colour = lambda class (legend from the annotation context),
                             radius = buffer fill; map/devices/full rings full buffers,
                             map/devices/mobile dots the mobile ones
    map/uavs                 UAV positions, labelled "uav_i" or "uav_i hovering"
    map/trails               each UAV's path since the episode began
    map/coverage/dc, .../eh  circles of radius D_dc and D_eh around each UAV
    map/targets              a line from each UAV to its target device
    map/charging             lines from each hovering UAV to the devices it charges
    buffers                  bar chart of L_j / L_max over the J devices
    reward/{r_dc,r_eh,r_ec,r_aux,weighted}   one series per UAV
    uav/{served,power_w,harvested_energy_uj} one series per UAV (power: propulsion power drawn
                             in the step; served and harvested energy: totals so far)
    team/{full_buffers,overflow}             N_d now and its sum over the episode's steps
    events                   text log: hover start and end, near collisions, rejected moves
    episodes/{return,served,mean_flight_power_w}   one point per finished episode (return: the
                             team's w . r summed over the steps, as the trainer reports it)

Timelines: ``step`` (a sequence over every logged step, so episodes play one after another),
``mission_time`` (a duration in seconds, restarting each episode) and ``episode``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from marl_uav.config import EnvConfig
from marl_uav.viz.cli import RerunSink
from marl_uav.viz.scene import FULL_COLOR, RATE_CLASS_COLORS, scene_of, uav_colors

APPLICATION_ID = "marl_uav"
CIRCLE_POINTS = 65
REWARD_COMPONENTS = ("r_dc", "r_eh", "r_ec", "r_aux")
_UNIT = np.stack([np.cos(np.linspace(0, 2 * np.pi, CIRCLE_POINTS)), np.sin(np.linspace(0, 2 * np.pi, CIRCLE_POINTS))], axis=1)


def blueprint(config: EnvConfig) -> rrb.Blueprint:
    """The default layout: the map bounded to the area beside buffers, time series and events."""
    pad_x, pad_y = 0.03 * config.area_width_m, 0.03 * config.area_height_m
    bounds = rrb.VisualBounds2D(x_range=[-pad_x, config.area_width_m + pad_x], y_range=[-pad_y, config.area_height_m + pad_y])
    series = [rrb.TimeSeriesView(origin=f"reward/{name}", name=name) for name in (*REWARD_COMPONENTS, "weighted")]
    series += [rrb.TimeSeriesView(origin=f"uav/{name}", name=name) for name in ("served", "power_w", "harvested_energy_uj")]
    series += [rrb.TimeSeriesView(origin="team", name="buffers full / overflow"), rrb.TimeSeriesView(origin="episodes", name="episodes")]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="map", name="map", visual_bounds=bounds),
            rrb.Vertical(
                rrb.BarChartView(origin="buffers", name="buffers L_j / L_max"),
                rrb.Tabs(*series, name="time series"),
                rrb.TextLogView(origin="events", name="events"),
                row_shares=[1, 2, 1],
            ),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="step", state="expanded"),
    )


def open_recording(sink: RerunSink, config: EnvConfig, name: str | None = None) -> rr.RecordingStream:
    """A recording stream sent to ``sink``, with the default blueprint for ``config``."""
    recording = rr.RecordingStream(APPLICATION_ID)
    if name:
        recording.send_recording_name(name)
    layout = blueprint(config)
    if sink.mode == "spawn":
        recording.spawn(default_blueprint=layout)
    elif sink.mode == "save":
        Path(sink.target).parent.mkdir(parents=True, exist_ok=True)
        recording.save(sink.target, default_blueprint=layout)
    else:
        recording.connect_grpc(sink.target, default_blueprint=layout)
    return recording


class _Rows:
    """Rows of one entity kept until :meth:`send`, which ships them in one ``send_columns`` call.

    Logging row by row costs ~100 us a call in rerun-sdk; sending a batch of rows as columns costs
    about as much as one call, which is what keeps a 600-step, 4-UAV episode well under 2 s.
    Components given as arrays are concatenated along their first axis on send; components given
    as lists (strips of different lengths, strings) are sent as one long list.
    """

    def __init__(self, path: str, archetype: type) -> None:
        self.path, self.archetype = path, archetype
        self._reset()

    def _reset(self) -> None:
        self.times: list[tuple[int, float, int]] = []
        self.lengths: list[int] = []
        self.parts: dict[str, list] = {}
        self.as_list: set[str] = set()

    def add(self, when: tuple[int, float, int], length: int, **components: Any) -> None:
        """One row of ``length`` instances at ``when`` = (step, mission time, episode)."""
        self.times.append(when)
        self.lengths.append(length)
        for name, value in components.items():
            part = self.parts.setdefault(name, [])
            if isinstance(value, list):
                self.as_list.add(name)
                part.extend(value)
            else:
                part.append(np.asarray(value))

    def send(self, rec: rr.RecordingStream) -> None:
        if not self.times:
            return
        data = {k: v if k in self.as_list else np.concatenate(v) for k, v in self.parts.items()}
        if self.archetype is rr.BarChart:
            columns = [rr.ComponentColumn(rr.BarChart.descriptor_values(), _ArrowBatch(_bar_chart_values(data["values"], len(self.times))))]
        else:
            columns = self.archetype.columns(**data).partition(self.lengths)
        rec.send_columns(self.path, indexes=_time_columns(self.times), columns=columns)
        self._reset()


def _time_columns(times: list[tuple[int, float, int]]) -> list[rr.TimeColumn]:
    steps, seconds, episodes = zip(*times)
    return [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("mission_time", duration=seconds),
            rr.TimeColumn("episode", sequence=episodes)]


class _ArrowBatch:
    """A ready arrow array where rerun expects a component batch."""

    def __init__(self, array) -> None:
        self._array = array

    def as_arrow_array(self):
        return self._array


def _bar_chart_values(values, rows: int):
    """BarChart:values for ``rows`` float64 vectors of equal length, built in arrow directly.

    ``rr.BarChart.columns`` takes one tensor only, and ``rr.BarChart(...)`` per row costs ~0.5 ms
    (it builds a dense union per call); this builds the same arrow type for all rows at once.
    """
    import pyarrow as pa

    kind = next(iter(rr.BarChart(np.zeros(1)).as_component_batches())).as_arrow_array().type
    flat = np.asarray(values, dtype=np.float64).ravel()
    width = len(flat) // rows
    offsets = pa.array(np.arange(rows + 1, dtype=np.int32) * width)
    shape = pa.ListArray.from_arrays(pa.array(np.arange(rows + 1, dtype=np.int32)), pa.array(np.full(rows, width, np.uint64)),
                                     type=kind.field("shape").type)
    union = kind.field("buffer").type
    names = [field.name for field in union]
    children = [pa.ListArray.from_arrays(offsets, pa.array(flat), type=field.type) if field.name == "F64"
                else pa.array([], type=field.type) for field in union]
    code = union.type_codes[names.index("F64")]
    buffer = pa.Array.from_buffers(union, rows, [None, pa.py_buffer(np.full(rows, code, np.int8)),
                                                 pa.py_buffer(np.arange(rows, dtype=np.int32))], children=children)
    return pa.StructArray.from_arrays([shape, pa.nulls(rows, type=kind.field("names").type), buffer], fields=list(kind))


class RerunLogger:
    """Logs the episodes of one env configuration to ``recording``.

    Call :meth:`reset` after ``env.reset`` and :meth:`step` after every ``env.step``. Per-step
    data is buffered and sent every ``flush_every`` steps and at the end of each episode (so a
    live viewer lags by at most ``flush_every`` steps); :meth:`flush` sends what is buffered.
    """

    def __init__(self, recording: rr.RecordingStream, config: EnvConfig, flush_every: int = 100) -> None:
        if flush_every < 1:
            raise ValueError(f"flush_every={flush_every}: must be >= 1")
        self.rec = recording
        self.config = config
        self.flush_every = flush_every
        self.agents = [f"uav_{i}" for i in range(config.num_uavs)]
        self._colors = uav_colors(config.num_uavs)
        self._global_step = 0
        self._episode = 0
        self._rows = {path: _Rows(path, kind) for path, kind in (
            ("map/devices", rr.Points2D), ("map/devices/full", rr.Points2D), ("map/devices/mobile", rr.Points2D),
            ("map/uavs", rr.Points2D), ("map/trails", rr.LineStrips2D), ("map/coverage/dc", rr.LineStrips2D),
            ("map/coverage/eh", rr.LineStrips2D), ("map/targets", rr.LineStrips2D), ("map/charging", rr.LineStrips2D),
            *((f"reward/{name}", rr.Scalars) for name in (*REWARD_COMPONENTS, "weighted")),
            *((f"uav/{name}", rr.Scalars) for name in ("served", "power_w", "harvested_energy_uj")),
            ("team/full_buffers", rr.Scalars), ("team/overflow", rr.Scalars), ("buffers", rr.BarChart),
            ("events", rr.TextLog),
        )}
        self._log_static()

    def _log_static(self) -> None:
        cfg, rec = self.config, self.rec
        w, h = cfg.area_width_m, cfg.area_height_m
        rec.log("map/area", rr.LineStrips2D([[[0, 0], [w, 0], [w, h], [0, h], [0, 0]]], colors=[[60, 60, 60]]), static=True)
        classes = sorted(set(cfg.arrival_rates_pps))
        rec.log("map", rr.AnnotationContext(
            [(k, f"lambda = {rate:g} packets/s", RATE_CLASS_COLORS[k % len(RATE_CLASS_COLORS)]) for k, rate in enumerate(classes)]
        ), static=True)
        colors = self._colors
        for name in (*REWARD_COMPONENTS, "weighted"):
            rec.log(f"reward/{name}", rr.SeriesLines(names=self.agents, colors=colors), static=True)
        for name in ("served", "power_w", "harvested_energy_uj"):
            rec.log(f"uav/{name}", rr.SeriesLines(names=self.agents, colors=colors), static=True)
        rec.log("team/full_buffers", rr.SeriesLines(names="devices with a full buffer (N_d)"), static=True)
        rec.log("team/overflow", rr.SeriesLines(names="overflow (sum of N_d)"), static=True)
        for name in ("return", "served", "mean_flight_power_w"):
            rec.log(f"episodes/{name}", rr.SeriesPoints(names=name, marker_sizes=3.0), static=True)

    # ------------------------------------------------------------------ per episode and step
    def reset(self, env, infos: dict[str, dict[str, Any]], episode: int) -> None:
        """Call after ``env.reset``: starts episode ``episode`` (trails cleared, counters zeroed)."""
        self._episode = episode
        self.flush()
        steps = int(np.ceil(self.config.mission_s / self.config.slot_s)) + 1  # every step advances >= one slot
        self._trail = np.empty((steps + 1, len(self.agents), 2))  # a new array: sent rows hold views of it
        self._trail[0] = env.uav_positions_m
        self._trail_len = 1
        self._hovering: list[int | None] = [None] * len(self.agents)  # device of each UAV's hover
        self._charging: list[np.ndarray] = [np.empty(0, np.int64)] * len(self.agents)
        self._counts = self._uav_counts(env)
        self._return = 0.0
        self._set_time(env)
        self._log_map(env)
        self._log_text(f"episode {episode} starts", "INFO")

    def step(self, env, infos: dict[str, dict[str, Any]]) -> None:
        """Call after ``env.step`` with its ``infos``."""
        self._global_step += 1
        self._set_time(env)
        counts = self._uav_counts(env)
        self._log_events(env, infos, counts)
        self._trail[self._trail_len] = env.uav_positions_m
        self._trail_len += 1
        self._log_map(env)
        self._log_series(env, infos, counts)
        self._counts = counts
        some = next(iter(infos.values()), {})
        if "episode" in some:
            self._log_episode_end(some["episode"]["team"])
            self.flush()
        elif self._global_step % self.flush_every == 0:
            self.flush()

    def flush(self) -> None:
        """Send every buffered row to the recording."""
        for rows in self._rows.values():
            rows.send(self.rec)

    def close(self) -> None:
        """Send what is buffered (a part-logged episode too) and flush the recording's sink."""
        self.flush()
        self.rec.flush()

    # ------------------------------------------------------------------ pieces
    def _set_time(self, env) -> None:
        self._when = (self._global_step, env.mission_time_s, self._episode)

    @staticmethod
    def _uav_counts(env) -> dict[str, np.ndarray]:
        per_uav = env.stats.per_uav
        keys = ("rejected_moves", "near_collisions", "flight_energy_j", "hover_energy_j", "flight_time_s", "hover_time_s")
        return {k: np.array(per_uav[k]) for k in keys}

    def _log_map(self, env) -> None:
        rows, when, scene = self._rows, self._when, scene_of(env)
        n, j = len(self.agents), len(scene.buffer_fill)
        fill = np.clip(scene.buffer_fill, 0.0, 1.0)
        radius_m = 0.004 * max(scene.area_m) * (1.0 + fill)
        rows["map/devices"].add(when, j, positions=scene.device_xy_m, radii=radius_m, class_ids=scene.rate_class)
        full, mobile = scene.full, scene.mobile
        rows["map/devices/full"].add(when, int(full.sum()), positions=scene.device_xy_m[full], radii=radius_m[full] * 1.6,
                                     colors=np.broadcast_to(FULL_COLOR, (int(full.sum()), 3)))
        rows["map/devices/mobile"].add(when, int(mobile.sum()), positions=scene.device_xy_m[mobile],
                                       radii=radius_m[mobile] * 0.35)
        uav_xy, colors = scene.uav_xy_m, self._colors
        labels = [f"{a} hovering" if b else a for a, b in zip(self.agents, scene.busy)]
        rows["map/uavs"].add(when, n, positions=uav_xy, colors=colors, labels=labels)
        rows["map/trails"].add(when, n, strips=list(self._trail[: self._trail_len].transpose(1, 0, 2)), colors=colors)
        rows["map/coverage/dc"].add(when, n, strips=uav_xy[:, None, :] + scene.dc_radius_m * _UNIT, colors=colors)
        rows["map/coverage/eh"].add(when, n, strips=uav_xy[:, None, :] + scene.eh_radius_m * _UNIT, colors=colors // 2 + 127)
        rows["map/targets"].add(when, n, strips=np.stack([uav_xy, scene.target_xy_m], axis=1), colors=colors)
        beams = [np.array([xy, device]) for i, xy in enumerate(uav_xy) if scene.busy[i]
                 for device in scene.device_xy_m[self._charging[i]]]
        rows["map/charging"].add(when, len(beams), strips=beams)
        rows["buffers"].add(when, 1, values=scene.buffer_fill[None, :])

    def _log_events(self, env, infos: dict[str, dict[str, Any]], counts: dict[str, np.ndarray]) -> None:
        t = env.mission_time_s
        busy_now = env.busy.tolist()
        hover_end = env.hover_end_s.tolist()
        for i, agent in enumerate(self.agents):
            hover = infos.get(agent, {}).get("hover")
            if hover is not None:
                self._hovering[i] = hover["device"]
                self._charging[i] = np.asarray(hover["charged"], dtype=np.int64)
                self._log_text(
                    f"t={t:.1f} s {agent} hovers over device {hover['device']}: {hover['rate_bps'] / 1e6:.3f} Mbit/s for "
                    f"{hover['duration_s']:.2f} s (until t={hover_end[i]:.1f} s), charging {len(self._charging[i])} "
                    f"device(s) {self._charging[i].tolist()}", "INFO")
            if self._hovering[i] is not None and not busy_now[i]:  # with N = 1 in the step the hover began
                self._log_text(f"t={t:.1f} s {agent} ends its hover over device {self._hovering[i]} "
                               f"(upload done at t={hover_end[i]:.1f} s)", "INFO")
                self._hovering[i] = None
            rejected = counts["rejected_moves"][i] - self._counts["rejected_moves"][i]
            if rejected:
                self._log_text(f"t={t:.1f} s {agent} move rejected (it would leave the area)", "WARN")
            near = counts["near_collisions"][i] - self._counts["near_collisions"][i]
            if near:
                self._log_text(f"t={t:.1f} s {agent} within the safety distance of {int(near)} other UAV(s)", "WARN")

    def _log_text(self, text: str, level: str) -> None:
        self._rows["events"].add(self._when, 1, text=[text], level=[level])

    def _log_series(self, env, infos: dict[str, dict[str, Any]], counts: dict[str, np.ndarray]) -> None:
        rows, when, n = self._rows, self._when, len(self.agents)
        vectors = np.array([infos[a]["reward_vector"] for a in self.agents], dtype=np.float64)
        for k, name in enumerate(REWARD_COMPONENTS):
            rows[f"reward/{name}"].add(when, n, scalars=vectors[:, k])
        weighted = vectors @ np.asarray(self.config.weights)
        self._return += float(weighted.sum())
        rows["reward/weighted"].add(when, n, scalars=weighted)
        before = self._counts
        energy_j = counts["flight_energy_j"] + counts["hover_energy_j"] - before["flight_energy_j"] - before["hover_energy_j"]
        time_s = counts["flight_time_s"] + counts["hover_time_s"] - before["flight_time_s"] - before["hover_time_s"]
        rows["uav/power_w"].add(when, n, scalars=energy_j / np.maximum(time_s, 1e-12))
        per_uav = env.stats.per_uav
        rows["uav/served"].add(when, n, scalars=np.array(per_uav["served"]))
        rows["uav/harvested_energy_uj"].add(when, n, scalars=np.array(per_uav["harvested_energy_uj"]))
        full = np.count_nonzero(env.buffers_packets >= self.config.buffer_capacity_packets)
        rows["team/full_buffers"].add(when, 1, scalars=np.array([float(full)]))
        rows["team/overflow"].add(when, 1, scalars=np.array([env.stats.overflow]))

    def _log_episode_end(self, team: dict[str, float]) -> None:
        step, seconds, episode = self._when
        self.rec.set_time("episode", sequence=episode)
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("mission_time", duration=seconds)
        self.rec.log("episodes/return", rr.Scalars(self._return))
        self.rec.log("episodes/served", rr.Scalars(team["served"]))
        self.rec.log("episodes/mean_flight_power_w", rr.Scalars(team["mean_flight_power_w"]))
        self._log_text(f"episode {self._episode} ends: {team['served']:.0f} served, "
                       f"{team['mean_flight_power_w']:.1f} W mean flight power", "INFO")

