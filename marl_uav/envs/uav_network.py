"""N-UAV wireless-powered IoT data collection as a PettingZoo ``ParallelEnv``.

UAVNetworkEnv
=============

``N`` rotary-wing UAVs fly over ``J`` IoT devices at a fixed altitude. Each device fills a
buffer with Poisson traffic. Each UAV has a *target* device; when it ends a slot within ``D_dc``
of it, it hovers until the target's buffer is uploaded (hover time ``Q_j / R``), and during the
hover it charges every other device within ``D_eh`` with RF power (non-linear harvesting). The
UAVs trade collected data and harvested energy against their own propulsion energy. With
``num_uavs = 1`` and the default config this is exactly the MDP of the thesis (SPEC section 2);
SPEC section 3 says how it generalises. The physics lives in :mod:`marl_uav.physics`.

Agents
    ``uav_0 ... uav_{N-1}``. All act on one shared clock with slot ``dt`` (``slot_s``).

Action space (per agent)
    ``Box([0, -1], [1, 1], float32)``: speed ``v = a0 * V_max`` and yaw ``theta = a1 * pi`` for
    one slot. Out-of-box values are clipped. NaN/inf, a wrong shape, an unknown or missing agent
    raise ``ValueError`` naming the agent. A move that would leave the area is *rejected*: the
    UAV stays and the slot costs hover power. A hovering (busy) UAV ignores its action.

Observation space (per agent), ``float32`` of length ``6 + 2 (N - 1)``
    ``[dx/X, dy/Y, x/X, y/Y, N_f/400, N_d/J]`` then, for each other UAV in agent order, its
    position relative to this one divided by ``(X, Y)``. ``(dx, dy)`` = target - UAV, ``N_f`` =
    consecutive rejected moves, ``N_d`` = devices whose buffer is full.

Global state (``state()``, ``state_space``), ``float32``
    For each UAV ``[x/X, y/Y, target_x/X, target_y/Y, busy, N_f/400]``, then ``N_d/J``, every
    device's ``L_j/L_max`` and ``min(t/T, 1)``: what a centralised critic needs.

Reward
    Each UAV gets a vector ``r = [r_dc, r_eh, r_ec, r_aux]``:

    - ``r_dc = R/W`` (bit/s/Hz) on a step on which its hover starts, else 0;
    - ``r_eh = n_eh + sum_i P_h,i [uW]`` over the ``n_eh`` devices that hover charges, else 0;
    - ``r_ec = -P(v)`` of the slot (``-P_hov`` if the move was rejected); with
      ``include_hover_energy`` also ``-P_hov t_k / dt`` when a hover of ``t_k`` seconds starts;
    - ``r_aux = -100 (|dx/X| + |dy/Y|) - 10 N_f - 5 N_d + 500 [hover started]
      - 100 (near collisions)``, where ``(dx, dy)`` is measured to the target of this slot.

    A UAV that was hovering throughout the step acted on nothing and gets only the collision
    term. With ``team_reward`` every UAV gets the sum of the vectors. The reward returned is the
    scalar ``w . r`` (``weights``), or the float32 vector itself with ``vector_reward=True``
    (MOMAland convention, with ``reward_spaces`` / ``reward_space(agent)``). ``infos[agent]``
    always carries ``reward_vector``.

Time and episode end
    A step is one slot for the UAVs that are free. A UAV whose hover starts becomes busy; it is
    free again at the first slot boundary after its upload ends (the rest of that slot counts as
    hover). Whenever every UAV is busy the clock jumps to the earliest hover end and that UAV is
    free at once, so with ``N = 1`` a step with a hover lasts ``dt + t_k`` (the paper's macro
    step). There is no terminal state: every agent is *truncated* once mission time ``t >= T``.

Info (per agent)
    ``reward_vector`` (float32, (4,)), ``target`` (device index), ``busy`` (it will ignore its
    next action), ``hover`` (``{"device", "rate_bps", "duration_s"}`` on the step its hover
    starts, else None), and on the last step ``episode``: SPEC section 4 metrics,
    ``{"per_uav": {agent: {...}}, "team": {...}}``.

Arguments
    ``UAVNetworkEnv(config=None, *, render_mode=None, vector_reward=False, **overrides)``:
    ``config`` is an :class:`~marl_uav.config.EnvConfig`, a mapping of its fields, a YAML path or
    None (paper defaults); ``overrides`` set fields by name (``num_uavs=3``). ``reset(seed=s)``
    determines the whole episode. ``reset(options=...)`` may pin a scenario: any of
    ``uav_positions_m`` (N, 2), ``device_positions_m`` (J, 2), ``buffers_packets`` (J,),
    ``arrival_rates_pps`` (J,).
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any, Mapping

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from marl_uav.config import EnvConfig, resolve_env_config
from marl_uav.metrics import EpisodeStats
from marl_uav.physics import (
    add_arrivals,
    channel_gain,
    data_bits,
    harvested_power_w,
    propulsion_power_w,
    random_walk_step_m,
    upload_priority,
    uplink_rate_bps,
)
from marl_uav.physics.harvesting import received_power_w

#: N_f is divided by this in observations and the state (the paper's normaliser).
REJECTED_MOVES_SCALE = 400.0
#: Slots of Poisson arrivals drawn at once; only changes speed, never the distribution.
_ARRIVAL_BLOCK = 256
#: Tolerance of clock comparisons, in seconds.
_EPS_S = 1e-9
_SCENARIO_OPTIONS = ("uav_positions_m", "device_positions_m", "buffers_packets", "arrival_rates_pps")


class UAVNetworkEnv(ParallelEnv):
    """N UAVs collecting data from and charging IoT devices; see the module docstring."""

    metadata = {"name": "uav_network_v0", "is_parallelizable": True, "render_modes": []}

    def __init__(
        self,
        config: EnvConfig | Mapping[str, Any] | str | None = None,
        *,
        render_mode: str | None = None,
        vector_reward: bool = False,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r}: supported modes are {self.metadata['render_modes']}")
        self.config = cfg = resolve_env_config(config, **overrides)
        self.render_mode = render_mode
        self.vector_reward = vector_reward
        n, j = cfg.num_uavs, cfg.num_devices
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._agent_set = frozenset(self.possible_agents)

        self._scale_xy = np.array([cfg.area_width_m, cfg.area_height_m])
        self._weights = np.array(cfg.weights)
        self._power_w = partial(propulsion_power_w, **cfg.rotor_kwargs())
        self._gain = partial(channel_gain, **cfg.channel_kwargs())
        self._rate_bps = partial(uplink_rate_bps, **cfg.rate_kwargs())
        self._harvest_w = partial(harvested_power_w, **cfg.harvest_kwargs())
        self._p_hov_w = cfg.hover_power_w
        self._offdiag = ~np.eye(n, dtype=bool)

        max_nf = math.ceil(cfg.mission_s / cfg.slot_s) / REJECTED_MOVES_SCALE
        own_low = np.array([-1, -1, 0, 0, 0, 0], dtype=np.float32)
        own_high = np.array([1, 1, 1, 1, max_nf, 1], dtype=np.float32)
        obs_low = np.concatenate([own_low, -np.ones(2 * (n - 1), np.float32)])
        obs_high = np.concatenate([own_high, np.ones(2 * (n - 1), np.float32)])
        uav_low = np.zeros(6, np.float32)
        uav_high = np.array([1, 1, 1, 1, 1, max_nf], dtype=np.float32)
        self.state_space = spaces.Box(
            np.concatenate([np.tile(uav_low, n), np.zeros(j + 2, np.float32)]),
            np.concatenate([np.tile(uav_high, n), np.ones(j + 2, np.float32)]),
            dtype=np.float32,
        )
        self.observation_spaces = {a: spaces.Box(obs_low, obs_high, dtype=np.float32) for a in self.possible_agents}
        self.action_spaces = {
            a: spaces.Box(np.array([0, -1], np.float32), np.array([1, 1], np.float32), dtype=np.float32)
            for a in self.possible_agents
        }
        self.reward_spaces = {
            a: spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32) for a in self.possible_agents
        }
        self._act_low = np.array([0.0, -1.0])
        self._act_high = np.array([1.0, 1.0])

        self._rng: np.random.Generator | None = None
        self._fixed_layout = self._draw_layout(np.random.default_rng(cfg.layout_seed)) if cfg.layout == "fixed" else None
        self.stats = EpisodeStats(n)

    # ------------------------------------------------------------------ PettingZoo API
    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[self._check_agent(agent)]

    def reward_space(self, agent: str) -> spaces.Box:
        """Space of the reward vector ``[r_dc, r_eh, r_ec, r_aux]`` (MOMAland convention)."""
        return self.reward_spaces[self._check_agent(agent)]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        cfg = self.config
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        elif self._rng is None:
            self._rng = np.random.default_rng()
        layout_rng, init_rng, self._traffic_rng, self._mobility_rng = self._rng.spawn(4)
        positions, rates, mobile = self._fixed_layout or self._draw_layout(layout_rng)
        self._dev_xy = positions.copy()
        self._lam_pps = rates.copy()
        self._mobile = mobile
        self._buf = init_rng.integers(0, cfg.initial_buffer_max_packets, size=cfg.num_devices).astype(np.float64) \
            if cfg.initial_buffer_max_packets > 0 else np.zeros(cfg.num_devices)
        lo, hi = cfg.start_box_m
        self._uav_xy = init_rng.uniform(lo, hi, size=(cfg.num_uavs, 2))
        if options:
            self._apply_scenario(options)
        self._cap = cfg.buffer_capacity_packets
        self._arrivals = np.empty((0, cfg.num_devices))
        self._arrival_row = 0
        self._t = 0.0
        self._next_move_s = cfg.mobility_interval_s
        n = cfg.num_uavs
        self._busy = np.zeros(n, dtype=bool)
        self._hover_end_s = np.zeros(n)
        self._n_rejected = np.zeros(n)
        self._target = np.full(n, -1, dtype=np.int64)
        self._assign_targets(np.arange(n))
        self._n_full = int(np.count_nonzero(self._buf >= self._cap))
        self.stats = EpisodeStats(n)
        self.agents = list(self.possible_agents)
        obs = self._observe()
        infos = {
            a: {"reward_vector": np.zeros(4, np.float32), "target": int(self._target[i]), "busy": False, "hover": None}
            for i, a in enumerate(self.agents)
        }
        return obs, infos

    def step(self, actions: Mapping[str, Any]):
        if not self.agents:
            raise ValueError("step() called after the episode ended (all agents truncated); call reset() first")
        cfg = self.config
        n = cfg.num_uavs
        act = self._parse_actions(actions)
        stats = self.stats.per_uav
        dt = cfg.slot_s

        # 1. Free UAVs fly one slot; a move that leaves the area is rejected.
        free = ~self._busy
        speed = act[:, 0] * cfg.max_speed_mps
        yaw = act[:, 1] * math.pi
        start = self._uav_xy
        end = start + (speed * dt)[:, None] * np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
        inside = (end[:, 0] >= 0) & (end[:, 0] <= cfg.area_width_m) & (end[:, 1] >= 0) & (end[:, 1] <= cfg.area_height_m)
        moved = free & inside
        rejected = free & ~inside
        power = np.where(moved, self._power_w(speed), self._p_hov_w)
        self._uav_xy = np.where(moved[:, None], end, start)
        self._n_rejected = np.where(rejected, self._n_rejected + 1, np.where(moved, 0.0, self._n_rejected))
        stats["flight_time_s"] += dt * free
        stats["flight_energy_j"] += power * dt * free
        stats["hover_time_s"] += dt * self._busy
        stats["hover_energy_j"] += self._p_hov_w * dt * self._busy
        stats["rejected_moves"] += rejected

        # 2. The clock runs one slot: traffic and mobility.
        self._advance_clock(dt)

        # 3. Arrival: a free UAV within D_dc of its target hovers (segment: on its path).
        target_xy = self._dev_xy[self._target]
        if cfg.arrival_check == "segment":
            arrived, closest = self._segment_arrivals(start, self._uav_xy, target_xy)
            arrived &= free
            self._uav_xy = np.where(arrived[:, None], closest, self._uav_xy)
        else:
            gap = target_xy - self._uav_xy
            arrived = free & (gap[:, 0] ** 2 + gap[:, 1] ** 2 <= cfg.dc_radius_m ** 2)
        rel_target = (self._dev_xy[self._target] - self._uav_xy) / self._scale_xy

        # 4. Near collisions at the end of the slot.
        if n > 1:
            diff = self._uav_xy[:, None, :] - self._uav_xy[None, :, :]
            close = (diff[..., 0] ** 2 + diff[..., 1] ** 2 < cfg.safety_distance_m ** 2) & self._offdiag
            collisions = close.sum(axis=1).astype(np.float64)
            stats["near_collisions"] += collisions
        else:
            collisions = np.zeros(1)

        # 5. UAVs whose upload ended within the slot are free at its end; hovers start.
        ended = self._busy & (self._hover_end_s <= self._t + _EPS_S)
        self._busy &= ~ended
        r_dc = np.zeros(n)
        r_eh = np.zeros(n)
        r_ec = -power * free
        hovers: list[dict | None] = [None] * n
        if arrived.any():
            self._start_hovers(np.flatnonzero(arrived), r_dc, r_eh, r_ec, hovers)
        if ended.any():
            self._assign_targets(np.flatnonzero(ended))

        # 6. Every UAV busy: jump to the earliest hover end, which frees that UAV at once.
        if self._busy.all():
            jump = float(self._hover_end_s.min()) - self._t
            stats["hover_time_s"] += jump
            stats["hover_energy_j"] += self._p_hov_w * jump
            self._advance_clock(jump)
            done = self._hover_end_s <= self._t + _EPS_S
            self._busy &= ~done
            self._assign_targets(np.flatnonzero(done))

        # 7. Rewards.
        self._n_full = n_full = int(np.count_nonzero(self._buf >= self._cap))
        self.stats.overflow += n_full
        r_aux = np.where(
            free,
            -cfg.aux_distance_coef * np.abs(rel_target).sum(axis=1)
            - cfg.aux_rejected_coef * self._n_rejected
            - cfg.aux_overflow_coef * n_full
            + cfg.aux_hover_bonus * arrived,
            0.0,
        ) - cfg.aux_collision_coef * collisions
        vec = np.stack([r_dc, r_eh, r_ec, r_aux], axis=1)
        if cfg.team_reward:
            vec = np.broadcast_to(vec.sum(axis=0), vec.shape)
        vec32 = vec.astype(np.float32)
        agents = self.agents
        if self.vector_reward:
            rewards = {a: vec32[i] for i, a in enumerate(agents)}
        else:
            scalar = vec @ self._weights
            rewards = {a: float(scalar[i]) for i, a in enumerate(agents)}

        # 8. Observations, truncation, infos.
        obs = self._observe()
        over = self._t >= cfg.mission_s - _EPS_S
        infos = {
            a: {"reward_vector": vec32[i], "target": int(self._target[i]), "busy": bool(self._busy[i]), "hover": hovers[i]}
            for i, a in enumerate(agents)
        }
        terminations = dict.fromkeys(agents, False)
        truncations = dict.fromkeys(agents, over)
        if over:
            self.stats.mission_time_s = self._t
            summary = self.stats.summary(self.possible_agents)
            for info in infos.values():
                info["episode"] = summary
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def state(self) -> NDArray[np.float32]:
        cfg = self.config
        per_uav = np.concatenate(
            [
                self._uav_xy / self._scale_xy,
                self._dev_xy[self._target] / self._scale_xy,
                self._busy[:, None],
                self._n_rejected[:, None] / REJECTED_MOVES_SCALE,
            ],
            axis=1,
        )
        return np.concatenate(
            [per_uav.ravel(), [self._n_full / cfg.num_devices], self._buf / self._cap, [min(self._t / cfg.mission_s, 1.0)]]
        ).astype(np.float32)

    def render(self) -> None:
        return None

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ read-only views
    @property
    def mission_time_s(self) -> float:
        """Mission clock t in seconds."""
        return self._t

    @property
    def uav_positions_m(self) -> NDArray[np.float64]:
        """(N, 2) horizontal UAV positions."""
        return self._uav_xy.copy()

    @property
    def device_positions_m(self) -> NDArray[np.float64]:
        """(J, 2) device positions."""
        return self._dev_xy.copy()

    @property
    def buffers_packets(self) -> NDArray[np.float64]:
        """(J,) buffer contents L_j."""
        return self._buf.copy()

    @property
    def arrival_rates_pps(self) -> NDArray[np.float64]:
        """(J,) Poisson rates lambda_j."""
        return self._lam_pps.copy()

    @property
    def mobile_devices(self) -> NDArray[np.int64]:
        """Indices of the devices that move."""
        return self._mobile.copy()

    @property
    def targets(self) -> NDArray[np.int64]:
        """(N,) target device of each UAV."""
        return self._target.copy()

    @property
    def busy(self) -> NDArray[np.bool_]:
        """(N,) whether each UAV is hovering (and will ignore its next action)."""
        return self._busy.copy()

    # ------------------------------------------------------------------ internals
    def _check_agent(self, agent: str) -> str:
        if agent not in self._agent_set:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return agent

    def _draw_layout(self, rng: np.random.Generator):
        """Device positions, rate classes and the mobile subset (SPEC section 1)."""
        cfg = self.config
        m = cfg.device_margin_m
        xy = rng.uniform([m, m], [cfg.area_width_m - m, cfg.area_height_m - m], size=(cfg.num_devices, 2))
        rates = rng.choice(np.array(cfg.arrival_rates_pps), size=cfg.num_devices)
        mobile = np.sort(rng.choice(cfg.num_devices, size=cfg.mobile_devices, replace=False))
        return xy, rates, mobile

    def _apply_scenario(self, options: Mapping[str, Any]) -> None:
        cfg = self.config
        unknown = sorted(set(options) - set(_SCENARIO_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; known: {list(_SCENARIO_OPTIONS)}")
        shapes = {
            "uav_positions_m": (cfg.num_uavs, 2),
            "device_positions_m": (cfg.num_devices, 2),
            "buffers_packets": (cfg.num_devices,),
            "arrival_rates_pps": (cfg.num_devices,),
        }
        attrs = {"uav_positions_m": "_uav_xy", "device_positions_m": "_dev_xy",
                 "buffers_packets": "_buf", "arrival_rates_pps": "_lam_pps"}
        for key, value in options.items():
            arr = np.array(value, dtype=np.float64)
            if arr.shape != shapes[key] or not np.isfinite(arr).all():
                raise ValueError(f"reset option {key}: expected finite values of shape {shapes[key]}, got {value!r}")
            setattr(self, attrs[key], arr)

    def _parse_actions(self, actions: Mapping[str, Any]) -> NDArray[np.float64]:
        if actions.keys() != self._agent_set:
            missing = sorted(self._agent_set - set(actions))
            unknown = sorted(set(actions) - self._agent_set)
            raise ValueError(f"actions must name every agent once: missing {missing}, unknown {unknown}")
        try:
            act = np.array([actions[a] for a in self.possible_agents], dtype=np.float64)
        except (TypeError, ValueError):
            act = None
        if act is None or act.shape != (self.config.num_uavs, 2):
            for a in self.possible_agents:
                shape = np.shape(actions[a])
                if shape != (2,):
                    raise ValueError(f"action of {a} must have shape (2,), got {actions[a]!r} of shape {shape}")
            raise ValueError(f"actions are not numeric: {actions!r}")
        if not np.isfinite(act).all():
            bad = self.possible_agents[int(np.flatnonzero(~np.isfinite(act).all(axis=1))[0])]
            raise ValueError(f"action of {bad} is not finite: {actions[bad]!r}")
        return np.clip(act, self._act_low, self._act_high, out=act)

    def _advance_clock(self, duration_s: float) -> None:
        """Run the device side for ``duration_s``: Poisson arrivals with loss, then mobility."""
        cfg = self.config
        if duration_s == cfg.slot_s:
            if self._arrival_row == len(self._arrivals):
                self._arrivals = self._traffic_rng.poisson(self._lam_pps * cfg.slot_s, size=(_ARRIVAL_BLOCK, cfg.num_devices)).astype(np.float64)
                self._arrival_row = 0
            arrivals = self._arrivals[self._arrival_row]
            self._arrival_row += 1
        elif duration_s > 0:
            arrivals = self._traffic_rng.poisson(self._lam_pps * duration_s).astype(np.float64)
        else:
            return
        self.stats.packets_lost += add_arrivals(self._buf, arrivals, self._cap)
        self._t += duration_s
        while len(self._mobile) and self._next_move_s <= self._t + _EPS_S:
            self._dev_xy[self._mobile] = random_walk_step_m(
                self._dev_xy[self._mobile], self._mobility_rng, step_x_m=cfg.mobility_step_x_m,
                step_y_m=cfg.mobility_step_y_m, width_m=cfg.area_width_m, height_m=cfg.area_height_m,
            )
            self._next_move_s += cfg.mobility_interval_s

    def _segment_arrivals(self, start: NDArray, end: NDArray, target: NDArray) -> tuple[NDArray, NDArray]:
        """Whether each path start->end passes within D_dc of the target, and its closest point."""
        path = end - start
        length2 = (path ** 2).sum(axis=1)
        frac = np.where(length2 > 0, ((target - start) * path).sum(axis=1) / np.maximum(length2, 1e-300), 0.0)
        closest = start + np.clip(frac, 0.0, 1.0)[:, None] * path
        gap = target - closest
        return (gap ** 2).sum(axis=1) <= self.config.dc_radius_m ** 2, closest

    def _start_hovers(self, uavs: NDArray[np.int64], r_dc, r_eh, r_ec, hovers: list) -> None:
        """Start the hovers of ``uavs`` at the current instant (fly-hover-communicate, SPEC section 1)."""
        cfg = self.config
        stats = self.stats.per_uav
        uav_xy = self._uav_xy[uavs]
        targets = self._target[uavs]
        h2 = cfg.altitude_m ** 2
        if cfg.interference == "co_channel":
            # Uplinks in progress now: earlier hovers still uploading and the ones starting here.
            uploading = np.flatnonzero(self._busy & (self._hover_end_s > self._t + _EPS_S))
            sources = np.concatenate([self._target[uploading], targets])
            gap = self._dev_xy[sources][None, :, :] - uav_xy[:, None, :]
            gains = self._gain(np.sqrt((gap ** 2).sum(axis=2) + h2))
            own = gains[:, len(uploading):][np.arange(len(uavs)), np.arange(len(uavs))]
            interference_w = cfg.uplink_power_w * gains.sum(axis=1) - cfg.uplink_power_w * own
            rate = self._rate_bps(own, interference_w=interference_w)
        else:
            gap = self._dev_xy[targets] - uav_xy
            own = self._gain(np.sqrt((gap ** 2).sum(axis=1) + h2))
            rate = self._rate_bps(own)
        bits = data_bits(self._buf[targets], self._cap, cfg.full_buffer_bits)
        duration = bits / rate
        self._buf[targets] = 0.0

        # Energy transfer to every other device within D_eh, for the hover's own duration.
        gap = self._dev_xy[None, :, :] - uav_xy[:, None, :]
        d2 = (gap ** 2).sum(axis=2)
        charged = d2 <= cfg.eh_radius_m ** 2
        charged[np.arange(len(uavs)), targets] = False
        rows, devs = np.nonzero(charged)
        p_h_w = self._harvest_w(received_power_w(self._gain(np.sqrt(d2[rows, devs] + h2)), cfg.downlink_power_w))
        n_eh = np.bincount(rows, minlength=len(uavs)).astype(np.float64)
        sum_p_h_uw = np.bincount(rows, weights=p_h_w * 1e6, minlength=len(uavs))

        r_dc[uavs] = rate / cfg.bandwidth_hz
        r_eh[uavs] = n_eh + sum_p_h_uw
        if cfg.include_hover_energy:
            r_ec[uavs] -= self._p_hov_w * duration / cfg.slot_s
        self._busy[uavs] = True
        self._hover_end_s[uavs] = self._t + duration
        stats["served"][uavs] += 1
        stats["sum_rate"][uavs] += rate / cfg.bandwidth_hz
        stats["rate_sum_bps"][uavs] += rate
        stats["data_bits"][uavs] += bits
        stats["harvested_energy_uj"][uavs] += sum_p_h_uw * duration
        stats["charged_devices"][uavs] += n_eh
        for k, i in enumerate(uavs):
            hovers[i] = {"device": int(targets[k]), "rate_bps": float(rate[k]), "duration_s": float(duration[k])}

    def _assign_targets(self, uavs: NDArray[np.int64]) -> None:
        """Give each UAV in ``uavs`` (in agent order) the untargeted device of highest priority."""
        if len(uavs) == 0:
            return
        priority = upload_priority(self._buf, self._lam_pps, self._cap)
        self._target[uavs] = -1
        for i in uavs:
            taken = self._target[self._target >= 0]
            masked = priority.copy()
            masked[taken] = -np.inf
            self._target[i] = int(np.argmax(masked))

    def _observe(self) -> dict[str, NDArray[np.float32]]:
        cfg = self.config
        n = cfg.num_uavs
        rel = (self._dev_xy[self._target] - self._uav_xy) / self._scale_xy
        own = np.concatenate(
            [
                rel,
                self._uav_xy / self._scale_xy,
                self._n_rejected[:, None] / REJECTED_MOVES_SCALE,
                np.full((n, 1), self._n_full / cfg.num_devices),
            ],
            axis=1,
        )
        if n > 1:
            others = (self._uav_xy[None, :, :] - self._uav_xy[:, None, :]) / self._scale_xy  # [i, j] = j - i
            own = np.concatenate([own, others[self._offdiag].reshape(n, 2 * (n - 1))], axis=1)
        obs = own.astype(np.float32)
        return {a: obs[i] for i, a in enumerate(self.possible_agents)}
