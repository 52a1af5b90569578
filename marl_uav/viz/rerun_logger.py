"""Log episodes of :class:`~marl_uav.envs.UAVNetworkEnv` to Rerun (rerun-sdk 0.41).

The logger reads the env after ``reset`` and after every ``step``: the :class:`~marl_uav.viz.scene.Scene` it
hands over (``env.scene()``), its ``episode_summary()`` at the end of an episode, and the step's ``infos``; it
computes no physics and imports no env. It writes to an explicit
``rerun.RecordingStream``; :func:`open_recording` makes one for a sink (a spawned viewer, a
``.rrd`` file or a running viewer's gRPC URL) and sends :func:`blueprint`.

Entities (coordinates are the env's metres; Rerun's 2D view draws y downwards)::

    map/area                 the area's boundary (static)
    map/devices              devices: class id = lambda class (colours and legend from the
                             annotation context on map), radius growing with the buffer fill;
                             map/devices/full: a red halo under full buffers;
                             map/devices/mobile: a black dot on mobile devices
    map/uavs                 UAV positions, labelled "uav_i" or "uav_i hovering"
    map/trails               each UAV's path since the episode began
    map/coverage/dc, .../eh  circles of radius D_dc and D_eh around each UAV
    map/targets              a line from each UAV to its target device
    map/charging             lines from each hovering UAV to the devices its hover charges
    map/uplinks              a line from each hovering UAV to the device uploading to it, coloured and
                             labelled by its channel ("ch c")
    map/candidates           ('learned' association) each UAV's K candidates, labelled with the score
                             the UAV last gave them, the largest dot the best
    buffers                  bar chart of L_j / L_max over the J devices
    reward/{r_dc,r_eh,r_ec,r_aux,weighted}   one series per UAV
    uav/{served,power_w,harvested_energy_uj,altitude_m} one series per UAV (power: mean
                             propulsion power over the step; served and harvested energy: totals so
                             far; altitude: constant in 2-D, and in 3-D also in each UAV's label)
    team/full_buffers, team/overflow         N_d now, and its sum over the slots of mission time so far
    map/bases                (batteries) the charging bases, a square of the landing radius each (static)
    uav/battery              (batteries) each UAV's battery level as a fraction, one series per UAV (its
                             timeline); batteries: the same as a bar chart over the UAVs; UAV labels say
                             "landed" or "lost", a lost UAV is drawn dark grey, and events log each
                             landing, take-off and loss
    ages, team/mean_age_s    (ages) bar chart of each device's age of information (s), and its mean
    events                   text log: hover start and end, near collisions, rejected moves
    episodes/{return,served,mean_flight_power_w}   one point per finished episode (the team's
                             metrics of env.episode_summary(), as the trainer reports them)

Timelines: ``step`` (a sequence over every logged step, reset rows included, so episodes play
one after another), ``mission_time`` (a duration in seconds, restarting each episode) and
``episode``.
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time
import urllib.parse
import warnings
from pathlib import Path
from typing import Any, Callable, Protocol

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from marl_uav.config import ConfigError, EnvConfig
from marl_uav.viz.cli import RerunSink
from marl_uav.viz.scene import (
    BASE_COLOR, FULL_COLOR, LOST_COLOR, OTHER_RATE_COLOR, RATE_CLASS_COLORS, Scene, uav_colors,
)
from marl_uav.viz.shutdown import ABANDONED


class SceneSource(Protocol):
    """What the logger reads of an env (:class:`~marl_uav.envs.UAVNetworkEnv` is one)."""

    def scene(self) -> Scene: ...

    def episode_summary(self) -> dict[str, dict]: ...


Infos = dict[str, dict[str, Any]]
When = tuple[int, float, int]  # (step, mission time in s, episode)

APPLICATION_ID = "marl_uav"
#: Where ``--rerun connect`` sends without a URL: a native viewer's default.
DEFAULT_CONNECT_URL = "rerun+http://127.0.0.1:9876/proxy"
#: How long closing a logger waits for its sink to take what is left (s); beyond that, a disconnect may take
#: _JOIN_GRACE_S more, and the wait is cut into joins of _JOIN_SLICE_S, so that Ctrl-C always gets through.
CLOSE_TIMEOUT_S = 5.0
_JOIN_GRACE_S = 1.0
_JOIN_SLICE_S = 0.1
#: What a native viewer window needs on Linux, one of them (the check its windowing library makes).
_DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")
CIRCLE_POINTS = 65
REWARD_COMPONENTS = ("r_dc", "r_eh", "r_ec", "r_aux")
UAV_SERIES = ("served", "power_w", "harvested_energy_uj", "altitude_m")
#: Colours of the uplink channels (cycled when there are more).
CHANNEL_COLORS = np.array([[0, 150, 255], [255, 80, 200], [0, 200, 120], [255, 140, 0], [150, 90, 255], [120, 120, 0]],
                          dtype=np.uint8)
EPISODE_SERIES = ("return", "served", "mean_flight_power_w")
#: Per-UAV totals of the scene read each step to find what changed in it.
_COUNTED = ("rejected_moves", "near_collisions", "flight_energy_j", "hover_energy_j", "flight_time_s", "hover_time_s")
_ANGLES = np.linspace(0.0, 2.0 * np.pi, CIRCLE_POINTS)
_UNIT_CIRCLE = np.stack([np.cos(_ANGLES), np.sin(_ANGLES)], axis=1)


def blueprint(config: EnvConfig) -> rrb.Blueprint:
    """The default layout: the map bounded to the area beside buffers, time series and events."""
    pad_x, pad_y = 0.03 * config.area_width_m, 0.03 * config.area_height_m
    bounds = rrb.VisualBounds2D(x_range=[-pad_x, config.area_width_m + pad_x],
                                y_range=[-pad_y, config.area_height_m + pad_y])
    series = [rrb.TimeSeriesView(origin=f"reward/{name}", name=name) for name in (*REWARD_COMPONENTS, "weighted")]
    series += [rrb.TimeSeriesView(origin=f"uav/{name}", name=name) for name in UAV_SERIES]
    series += [rrb.TimeSeriesView(origin="team/full_buffers", name="full buffers (N_d)"),
               rrb.TimeSeriesView(origin="team/overflow", name="overflow"),
               rrb.TimeSeriesView(origin="episodes", name="episodes")]
    bars = [rrb.BarChartView(origin="buffers", name="buffers L_j / L_max")]
    if config.batteries:
        series.insert(0, rrb.TimeSeriesView(origin="uav/battery", name="battery"))
        bars.append(rrb.BarChartView(origin="batteries", name="batteries (fraction)"))
    if config.ages:
        series.insert(0, rrb.TimeSeriesView(origin="team/mean_age_s", name="mean age"))
        bars.append(rrb.BarChartView(origin="ages", name="ages of information (s)"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="map", name="map", visual_bounds=bounds),
            rrb.Vertical(
                rrb.Tabs(*bars, name="bars") if len(bars) > 1 else bars[0],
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


def _no_display() -> str | None:
    """Why no viewer window can open here, or None (only Linux without X11 or Wayland is known to lack one)."""
    if sys.platform.startswith("linux") and not any(os.environ.get(v) for v in _DISPLAY_VARIABLES):
        return "there is no display (DISPLAY, WAYLAND_DISPLAY and WAYLAND_SOCKET are unset)"
    return None


def _listening(host: str, port: int, wait_s: float) -> bool:
    """Whether something accepts TCP connections on ``host:port`` within ``wait_s`` seconds."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return True
        except OSError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.1)


def _port_taken(port: int) -> bool:
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(("", port))
        except OSError:
            return True
    return False


def _nothing_shown(who: str, why: str) -> None:
    advice = ("use render_mode='rgb_array' for frames, or the --rerun options of train and evaluate"
              if who.startswith("render_mode") else
              "on a machine without a display use '--rerun serve' (the web viewer) or '--rerun save PATH.rrd'")
    warnings.warn(f"{who}: {why}; nothing is shown and the run goes on without Rerun ({advice})",
                  RerunUnavailable, stacklevel=4)


class RerunUnavailable(UserWarning):
    """A Rerun sink that can show nothing: the run goes on without it."""


def open_recording(sink: RerunSink, config: EnvConfig, name: str | None = None,
                   who: str | None = None) -> rr.RecordingStream | None:
    """A recording stream sent to ``sink``, with the default blueprint for ``config``.

    None, after a :class:`RerunUnavailable` warning, where the sink could show nothing: ``spawn`` without a
    display, or when the viewer it starts does not listen; ``connect`` to a URL where no viewer listens. Logging
    to such a sink would block once Rerun's send buffer is full, and its last flush would wait for ever.
    ``serve`` prints the URL of the web viewer it serves on stderr. ``who`` names the asker in warnings
    (default: the ``--rerun`` option).
    """
    who = who or f"--rerun {sink.mode}"
    layout = blueprint(config)
    if sink.mode == "spawn" and (why := _no_display()):
        _nothing_shown(who, f"{why}, so no viewer window can open")
        return None
    if sink.mode == "connect":
        url = sink.target or DEFAULT_CONNECT_URL
        where = urllib.parse.urlsplit(url.replace("rerun+", "", 1))
        if where.hostname is None or not _listening(where.hostname, where.port or 9876, wait_s=1.0):
            _nothing_shown(f"{who} {url}", "no Rerun viewer listens there (start one with 'rerun' first)")
            return None
    if sink.mode == "serve":
        taken = [port for port in sink.ports if _port_taken(port)]
        if taken:
            raise ConfigError(f"--rerun serve: port(s) {taken} are in use (another run serving?); give others: "
                              "--rerun serve WEB_PORT GRPC_PORT")
    recording = rr.RecordingStream(APPLICATION_ID)
    if name:
        recording.send_recording_name(name)
    if sink.mode == "spawn":
        recording.spawn(default_blueprint=layout)
        if not _listening("127.0.0.1", 9876, wait_s=5.0):
            recording.disconnect()
            _nothing_shown(who, "the Rerun viewer it started does not listen on port 9876 (it could not open?)")
            return None
    elif sink.mode == "save":
        Path(sink.target).parent.mkdir(parents=True, exist_ok=True)
        recording.save(sink.target, default_blueprint=layout)
    elif sink.mode == "serve":
        web_port, grpc_port = sink.ports
        grpc_url = recording.serve_grpc(grpc_port=grpc_port, default_blueprint=layout)
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=grpc_url)
        print(f"Rerun web viewer: open {viewer_url(web_port, grpc_url)}\n  (on another machine, forward both ports "
              f"first: ssh -L {web_port}:localhost:{web_port} -L {grpc_port}:localhost:{grpc_port} HOST). It is "
              "served while the run goes on, and after it until Ctrl-C.", file=sys.stderr, flush=True)
    else:
        recording.connect_grpc(url, default_blueprint=layout)
    return recording


def viewer_url(web_port: int, grpc_url: str) -> str:
    """The page of the web viewer on ``web_port`` that opens the recording served at ``grpc_url``."""
    return f"http://localhost:{web_port}/?url={urllib.parse.quote(grpc_url, safe=':/')}"


def end_within(recording: rr.RecordingStream, timeout_s: float, send_rest: Callable[[], None] = lambda: None) -> bool:
    """Call ``send_rest`` (what is still to be logged), flush ``recording``'s sink and end the stream, waiting at
    most ``timeout_s``; False if that was not enough.

    The flush and the disconnect run on a daemon thread, and this thread waits for it in short joins: Rerun's own
    flush may block inside its native code, past its timeout and deaf to Ctrl-C, when a viewer accepts the
    connection but never reads (a frozen one) and the send buffer is full. A recording that did not end in time
    is abandoned to that thread, which the interpreter does not wait for, and Rerun's exit handler (which would
    wait for it for ever) is unregistered; other recordings of the process then get no flush at exit either, and
    the process should end through :func:`marl_uav.viz.shutdown.exit_process`.
    The caller must drop its own references to ``recording``.
    """
    flushed: list[bool] = []

    def end() -> None:
        send_rest()
        try:
            recording.flush(timeout_sec=timeout_s)
            flushed.append(True)
        except RuntimeError:  # Rerun's "flush timed out", "unable to connect", "connection severed"
            flushed.append(False)
        recording.disconnect()

    worker = threading.Thread(target=end, name="rerun-close", daemon=True)
    worker.start()
    deadline = time.monotonic() + timeout_s + _JOIN_GRACE_S
    try:
        while worker.is_alive() and time.monotonic() < deadline:
            worker.join(_JOIN_SLICE_S)
    except BaseException:  # Ctrl-C while waiting: abandon the recording too, else the exit handler waits for it
        _abandon()
        raise
    if worker.is_alive() or flushed != [True]:
        _abandon()
        return False
    return True


def _abandon() -> None:
    rr.unregister_shutdown()
    ABANDONED.set()


class _Rows:
    """Rows of one entity kept until :meth:`send`, which ships them in one ``send_columns`` call.

    ``rr.log`` costs ~100 us a call (a bar chart ~0.5 ms); a batch of rows sent as columns costs
    about as much as one call. Array components are concatenated along their first axis; list
    components (strips of different lengths, strings) are joined into one list.
    """

    def __init__(self, path: str, archetype: type) -> None:
        self.path, self.archetype = path, archetype
        self.rows: list[tuple[When, int, dict[str, Any]]] = []

    def add(self, when: When, length: int, **components: Any) -> None:
        """One row of ``length`` instances; a single append, so Ctrl-C never leaves half a row."""
        self.rows.append((when, length, components))

    def send(self, rec: rr.RecordingStream) -> None:
        if not self.rows:
            return
        whens, lengths, parts = zip(*self.rows)
        data = {}
        for name in parts[0]:
            values = [p[name] for p in parts]
            data[name] = [x for v in values for x in v] if isinstance(values[0], list) else np.concatenate(values)
        steps, seconds, episodes = zip(*whens)
        indexes = [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("mission_time", duration=seconds),
                   rr.TimeColumn("episode", sequence=episodes)]
        if self.archetype is rr.BarChart:
            values = _ArrowBatch(_bar_chart_values(data["values"]))
            columns = [rr.ComponentColumn(rr.BarChart.descriptor_values(), values)]
        else:
            columns = self.archetype.columns(**data).partition(lengths)
        rec.send_columns(self.path, indexes=indexes, columns=columns)
        self.rows = []


class _ArrowBatch:
    """A ready arrow array where rerun expects a component batch."""

    def __init__(self, array: pa.Array) -> None:
        self._array = array

    def as_arrow_array(self) -> pa.Array:
        return self._array


def _bar_chart_values(values: np.ndarray) -> pa.StructArray:
    """BarChart:values for the rows of ``values`` (rows, J), built in arrow at once.

    ``rr.BarChart.columns`` takes a single tensor, and ``rr.BarChart(row)`` per row costs ~0.5 ms
    (it builds a dense union each call); this builds the same arrow type for all rows. A test
    reads the values back from a saved recording.
    """
    kind = next(iter(rr.BarChart(np.zeros(1)).as_component_batches())).as_arrow_array().type
    rows, width = values.shape
    shape = pa.ListArray.from_arrays(pa.array(np.arange(rows + 1, dtype=np.int32)),
                                     pa.array(np.full(rows, width, np.uint64)), type=kind.field("shape").type)
    union = kind.field("buffer").type
    names = [field.name for field in union]
    offsets = pa.array(np.arange(rows + 1, dtype=np.int32) * width)
    flat = pa.array(np.asarray(values, dtype=np.float64).ravel())
    children = [pa.ListArray.from_arrays(offsets, flat, type=field.type) if field.name == "F64"
                else pa.array([], type=field.type) for field in union]
    codes = pa.py_buffer(np.full(rows, union.type_codes[names.index("F64")], np.int8))
    buffer = pa.Array.from_buffers(union, rows, [None, codes, pa.py_buffer(np.arange(rows, dtype=np.int32))],
                                   children=children)
    return pa.StructArray.from_arrays([shape, pa.nulls(rows, type=kind.field("names").type), buffer], fields=list(kind))


class RerunLogger:
    """Logs the episodes of one env configuration to ``recording``.

    Call :meth:`reset` after ``env.reset`` and :meth:`step` after every ``env.step`` (it is an
    :class:`~marl_uav.baselines.EpisodeObserver`). Per-step data is buffered and sent every
    ``flush_every`` steps and at the end of each episode, so a live viewer lags by at most
    ``flush_every`` steps; :meth:`close` sends what is buffered.
    """

    def __init__(self, recording: rr.RecordingStream, config: EnvConfig, flush_every: int = 100) -> None:
        if flush_every < 1:
            raise ValueError(f"flush_every={flush_every}: must be >= 1")
        self.rec = recording
        self.config = config
        self.flush_every = flush_every
        self.agents = [f"uav_{i}" for i in range(config.num_uavs)]
        self._colors = uav_colors(config.num_uavs)
        self._classes = sorted(set(config.arrival_rates_pps))
        self._global_step = -1
        self._episode: int | None = None
        archetypes = {"map/devices": rr.Points2D, "map/devices/full": rr.Points2D, "map/devices/mobile": rr.Points2D,
                      "map/uavs": rr.Points2D, "buffers": rr.BarChart, "events": rr.TextLog}
        for name in ("trails", "coverage/dc", "coverage/eh", "targets", "charging", "uplinks"):
            archetypes[f"map/{name}"] = rr.LineStrips2D
        self._learned_targets = config.association == "learned"
        if self._learned_targets:
            archetypes["map/candidates"] = rr.Points2D
        if config.batteries:
            archetypes |= {"uav/battery": rr.Scalars, "batteries": rr.BarChart}
        if config.ages:
            archetypes |= {"ages": rr.BarChart, "team/mean_age_s": rr.Scalars}
        for path in (*(f"reward/{n}" for n in (*REWARD_COMPONENTS, "weighted")), *(f"uav/{n}" for n in UAV_SERIES),
                     "team/full_buffers", "team/overflow", *(f"episodes/{n}" for n in EPISODE_SERIES)):
            archetypes[path] = rr.Scalars
        self._rows = {path: _Rows(path, kind) for path, kind in archetypes.items()}
        self._log_static()

    def _log_static(self) -> None:
        cfg, rec, colors = self.config, self.rec, self._colors
        w, h = cfg.area_width_m, cfg.area_height_m
        border = [[0, 0], [w, 0], [w, h], [0, h], [0, 0]]
        rec.log("map/area", rr.LineStrips2D([border], colors=[[60, 60, 60]]), static=True)
        legend = [(k, f"lambda = {rate:g} packets/s", RATE_CLASS_COLORS[k % len(RATE_CLASS_COLORS)])
                  for k, rate in enumerate(self._classes)]
        legend.append((len(self._classes), "lambda outside the config's classes", OTHER_RATE_COLOR))
        rec.log("map", rr.AnnotationContext(legend), static=True)
        rec.log("map/devices/full", rr.Points2D.from_fields(colors=FULL_COLOR, draw_order=29.0), static=True)
        rec.log("map/devices/mobile", rr.Points2D.from_fields(colors=[0, 0, 0], draw_order=31.0), static=True)
        rec.log("map/uavs", rr.Points2D.from_fields(draw_order=50.0), static=True)
        rec.log("map/trails", rr.LineStrips2D.from_fields(radii=0.5), static=True)
        rec.log("map/charging", rr.LineStrips2D.from_fields(colors=[250, 190, 0]), static=True)
        for name in (*(f"reward/{n}" for n in (*REWARD_COMPONENTS, "weighted")), *(f"uav/{n}" for n in UAV_SERIES)):
            rec.log(name, rr.SeriesLines(names=self.agents, colors=colors), static=True)
        rec.log("team/full_buffers", rr.SeriesLines(names="devices with a full buffer (N_d)"), static=True)
        rec.log("team/overflow", rr.SeriesLines(names="overflow (sum of N_d)"), static=True)
        for name in EPISODE_SERIES:
            rec.log(f"episodes/{name}", rr.SeriesPoints(names=name, marker_sizes=3.0), static=True)
        if cfg.batteries:
            rec.log("uav/battery", rr.SeriesLines(names=self.agents, colors=colors), static=True)
        if cfg.ages:
            rec.log("team/mean_age_s", rr.SeriesLines(names="devices' mean age of information (s)"), static=True)

    # ------------------------------------------------------------------ per episode and step
    def reset(self, env: SceneSource, infos: Infos, episode: int) -> None:
        """Call after ``env.reset``: starts episode ``episode`` on a step of its own."""
        self.flush()  # what an interrupted episode left goes out under its own steps
        n = len(self.agents)
        self._global_step += 1
        self._episode = episode
        scene = env.scene()
        self._when = (self._global_step, scene.mission_time_s, episode)
        steps = int(np.ceil(self.config.mission_s / self.config.slot_s)) + 1  # every step advances >= one slot
        self._trail = np.empty((steps + 1, n, 2))  # a new array each episode: buffered rows hold views of it
        self._trail[0] = scene.uav_xy_m
        self._trail_len = 1
        self._hovering: list[int | None] = [None] * n  # device of each UAV's hover in progress
        self._charging = [np.empty(0, np.int64)] * n
        self._counts = self._uav_counts(scene)
        if scene.bases_m is not None:
            side = np.full((len(scene.bases_m), 2), 2 * scene.base_radius_m)
            self.rec.log("map/bases", rr.Boxes2D(centers=scene.bases_m, sizes=side, colors=BASE_COLOR,
                                                 labels=[f"base {b}" for b in range(len(scene.bases_m))]), static=True)
            self._landed, self._lost = scene.landed.copy(), scene.lost.copy()
        self._log_map(scene)
        self._log_text(f"episode {episode} starts", "INFO")

    def step(self, env: SceneSource, infos: Infos) -> None:
        """Call after ``env.step`` with its ``infos``."""
        if self._episode is None:
            raise RuntimeError("RerunLogger.step() before reset()")
        self._global_step += 1
        scene = env.scene()
        self._when = (self._global_step, scene.mission_time_s, self._episode)
        counts = self._uav_counts(scene)
        self._log_events(scene, counts)
        self._trail[self._trail_len] = scene.uav_xy_m
        self._trail_len += 1
        self._log_map(scene)
        self._log_series(scene, infos, counts)
        self._counts = counts
        if scene.ended:
            self._log_episode_end(scene, env.episode_summary()["team"])
            self.flush()
        elif self._global_step % self.flush_every == 0:
            self.flush()

    def flush(self) -> None:
        """Send every buffered row to the recording."""
        for rows in self._rows.values():
            rows.send(self.rec)

    def close(self) -> None:
        """Send what is buffered (a part-logged episode too), flush the recording's sink for at most
        :data:`CLOSE_TIMEOUT_S` (warning once if the viewer did not take it all), and end the recording, which
        stops a server that ``--rerun serve`` started."""
        if self.rec is None:
            return
        recording, self.rec = self.rec, None  # if it does not end in time, the closing thread holds the last reference
        rows = list(self._rows.values())
        if not end_within(recording, CLOSE_TIMEOUT_S, lambda: [r.send(recording) for r in rows]):
            warnings.warn(f"the Rerun sink did not take the whole recording within {CLOSE_TIMEOUT_S:g} s (the viewer "
                          "was closed, stopped listening or hangs): part of it was not shown", RerunUnavailable,
                          stacklevel=2)

    # ------------------------------------------------------------------ pieces
    @staticmethod
    def _uav_counts(scene: Scene) -> dict[str, np.ndarray]:
        return {k: scene.uav_totals[k] for k in _COUNTED}

    def _log_map(self, scene: Scene) -> None:
        rows, when, n = self._rows, self._when, len(self.agents)
        radius_m = 0.004 * max(scene.area_m) * (1.0 + np.clip(scene.buffer_fill, 0.0, 1.0))
        class_ids = np.where(scene.rate_class < 0, len(self._classes), scene.rate_class)
        rows["map/devices"].add(when, len(radius_m), positions=scene.device_xy_m, radii=radius_m, class_ids=class_ids)
        full, mobile = scene.full, scene.mobile
        rows["map/devices/full"].add(when, int(full.sum()), positions=scene.device_xy_m[full],
                                     radii=1.6 * radius_m[full])
        rows["map/devices/mobile"].add(when, int(mobile.sum()), positions=scene.device_xy_m[mobile],
                                       radii=0.35 * radius_m[mobile])
        uav_xy, colors = scene.uav_xy_m, self._colors
        labels = [f"{a} hovering" if b else a for a, b in zip(self.agents, scene.busy)]
        if scene.bases_m is not None:
            labels = [f"{a} lost" if lost else f"{a} landed {f:.0%}" if landed else f"{label} {f:.0%}"
                      for a, label, f, landed, lost in zip(self.agents, labels, scene.battery_fraction, scene.landed,
                                                           scene.lost)]
            colors = np.where(scene.lost[:, None], LOST_COLOR, colors)
        if self.config.flight == "3d":
            labels = [f"{label} {h:.0f} m" for label, h in zip(labels, scene.altitude_m)]
        rows["map/uavs"].add(when, n, positions=uav_xy, colors=colors, labels=labels,
                             radii=np.full(n, 0.01 * max(scene.area_m)))
        rows["map/trails"].add(when, n, strips=list(self._trail[: self._trail_len].transpose(1, 0, 2)), colors=colors)
        rows["map/coverage/dc"].add(when, n, strips=uav_xy[:, None, :] + scene.dc_radius_m * _UNIT_CIRCLE,
                                    colors=colors)
        rows["map/coverage/eh"].add(when, n, strips=uav_xy[:, None, :] + scene.eh_radius_m * _UNIT_CIRCLE,
                                    colors=colors // 2 + 127)
        rows["map/targets"].add(when, n, strips=np.stack([uav_xy, scene.target_xy_m], axis=1), colors=colors)
        hovering = scene.busy if scene.bases_m is None else scene.busy & ~scene.landed & ~scene.lost
        beams = [np.array([xy, device]) for xy, busy, charged in zip(uav_xy, hovering, self._charging) if busy
                 for device in scene.device_xy_m[charged]]
        rows["map/charging"].add(when, len(beams), strips=beams)
        uplinks = [i for i in range(n) if hovering[i]]
        channel_colors = CHANNEL_COLORS[scene.channel[uplinks] % len(CHANNEL_COLORS)]
        rows["map/uplinks"].add(when, len(uplinks), strips=[np.array([uav_xy[i], scene.target_xy_m[i]]) for i in uplinks],
                                colors=channel_colors, labels=[f"ch {c}" for c in scene.channel[uplinks].tolist()])
        if self._learned_targets:
            xy = scene.device_xy_m[scene.candidates].reshape(-1, 2)
            scores = scene.candidate_scores.ravel()
            rows["map/candidates"].add(when, len(xy), positions=xy, labels=[f"{v:+.2f}" for v in scores],
                                       colors=np.repeat(colors, scene.candidates.shape[1], axis=0),
                                       radii=0.004 * max(scene.area_m) * (1.5 + scores))
        rows["buffers"].add(when, 1, values=scene.buffer_fill[None, :])
        if scene.battery_fraction is not None:
            rows["batteries"].add(when, 1, values=scene.battery_fraction[None, :])
        if scene.device_age_s is not None:
            rows["ages"].add(when, 1, values=scene.device_age_s[None, :])

    def _log_events(self, scene: Scene, counts: dict[str, np.ndarray]) -> None:
        t = self._when[1]
        busy_now = scene.busy.tolist()
        hover_end = scene.hover_end_s.tolist()
        started = scene.started_hovers
        for i, agent in enumerate(self.agents):
            hover = started.get(agent)
            if hover is not None:
                self._hovering[i] = hover.device
                self._charging[i] = hover.charged.copy()
                self._log_text(
                    f"t={t:.1f} s {agent} hovers over device {hover.device} on channel {hover.channel}: "
                    f"{hover.rate_bps / 1e6:.3f} Mbit/s "
                    f"for {hover.duration_s:.2f} s (until t={hover_end[i]:.1f} s), charging "
                    f"{len(self._charging[i])} device(s) {self._charging[i].tolist()}", "INFO")
            if self._hovering[i] is not None and not busy_now[i]:  # with N = 1 in the step the hover began
                self._log_text(f"t={t:.1f} s {agent} ends its hover over device {self._hovering[i]} "
                               f"(upload done at t={hover_end[i]:.1f} s)", "INFO")
                self._hovering[i] = None
            if counts["rejected_moves"][i] > self._counts["rejected_moves"][i]:
                self._log_text(f"t={t:.1f} s {agent} move rejected (it would leave the area)", "WARN")
            near = int(counts["near_collisions"][i] - self._counts["near_collisions"][i])
            if near:  # the env counts a near collision for each UAV of the pair, and so does this log
                self._log_text(f"t={t:.1f} s {agent} within the safety distance of {near} other UAV(s)", "WARN")
            if scene.bases_m is not None:
                if scene.lost[i] and not self._lost[i]:
                    hovering = self._hovering[i]
                    cut = "" if hovering is None else f", cutting its hover over device {hovering} short"
                    self._log_text(f"t={t:.1f} s {agent} is lost: its battery emptied{cut}", "ERROR")
                    self._hovering[i] = None
                elif scene.landed[i] != self._landed[i]:
                    self._log_text(f"t={t:.1f} s {agent} " + ("lands on a base" if scene.landed[i] else
                                                              "takes off with a full battery"), "INFO")
        if scene.bases_m is not None:
            self._landed, self._lost = scene.landed.copy(), scene.lost.copy()

    def _log_text(self, text: str, level: str) -> None:
        self._rows["events"].add(self._when, 1, text=[text], level=[level])

    def _log_series(self, scene: Scene, infos: Infos, counts: dict[str, np.ndarray]) -> None:
        rows, when, n = self._rows, self._when, len(self.agents)
        vectors = np.array([infos[a]["reward_vector"] for a in self.agents], dtype=np.float64)
        for k, name in enumerate(REWARD_COMPONENTS):
            rows[f"reward/{name}"].add(when, n, scalars=vectors[:, k])
        weighted = vectors @ np.asarray(self.config.weights)
        rows["reward/weighted"].add(when, n, scalars=weighted)
        before = self._counts
        energy_j = sum(counts[k] - before[k] for k in ("flight_energy_j", "hover_energy_j"))
        time_s = sum(counts[k] - before[k] for k in ("flight_time_s", "hover_time_s"))
        rows["uav/power_w"].add(when, n, scalars=energy_j / np.maximum(time_s, 1e-12))
        per_uav = scene.uav_totals
        rows["uav/served"].add(when, n, scalars=per_uav["served"])
        rows["uav/harvested_energy_uj"].add(when, n, scalars=per_uav["harvested_energy_uj"])
        rows["uav/altitude_m"].add(when, n, scalars=scene.altitude_m)
        rows["team/full_buffers"].add(when, 1, scalars=np.array([float(scene.full.sum())]))
        rows["team/overflow"].add(when, 1, scalars=np.array([scene.overflow]))
        if scene.battery_fraction is not None:
            rows["uav/battery"].add(when, n, scalars=scene.battery_fraction)
        if scene.device_age_s is not None:
            rows["team/mean_age_s"].add(when, 1, scalars=np.array([scene.device_age_s.mean()]))

    def _log_episode_end(self, scene: Scene, team: dict[str, float]) -> None:
        hover_end = scene.hover_end_s.tolist()
        for i, agent in enumerate(self.agents):
            if self._hovering[i] is not None:
                self._log_text(f"t={self._when[1]:.1f} s the mission ends during {agent}'s hover over device "
                               f"{self._hovering[i]} (its upload would end at t={hover_end[i]:.1f} s)", "INFO")
        for name in EPISODE_SERIES:
            self._rows[f"episodes/{name}"].add(self._when, 1, scalars=np.array([team[name]]))
        self._log_text(f"episode {self._episode} ends: {team['served']:.0f} served, "
                       f"{team['mean_flight_power_w']:.1f} W mean flight power, return {team['return']:.4g}", "INFO")


class HumanViewer:
    """``render_mode="human"`` of the env: every reset and step shown in a Rerun viewer that it spawns. Without a
    display, or when the viewer does not start, it warns once (:class:`RerunUnavailable`) and shows nothing."""

    def __init__(self, config: EnvConfig) -> None:
        recording = open_recording(RerunSink("spawn"), config, "UAVNetworkEnv render_mode='human'",
                                   who="render_mode='human'")
        self._logger = None if recording is None else RerunLogger(recording, config, flush_every=1)
        self._episode = -1

    def reset(self, env: SceneSource, infos: Infos) -> None:
        self._episode += 1
        if self._logger is not None:
            self._logger.reset(env, infos, self._episode)

    def step(self, env: SceneSource, infos: Infos) -> None:
        if self._logger is not None:
            self._logger.step(env, infos)

    def close(self) -> None:
        if self._logger is not None:
            self._logger.close()
            self._logger = None
