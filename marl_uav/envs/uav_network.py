"""N-UAV wireless-powered IoT data collection as a PettingZoo ``ParallelEnv``.

UAVNetworkEnv
=============

``N`` rotary-wing UAVs fly over ``J`` IoT devices at a fixed altitude (or in 3-D, as an option). Each device fills a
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
    one slot. The options add parts after these, each in [-1, 1], in this order (``env.action_layout``
    names their slices): ``climb`` (``flight: 3d``: climb rate ``a * max_climb_mps``), ``targets``
    (``association: learned``: one score per candidate) and ``channels`` (``channel_choice: learned``:
    one score per channel). Out-of-box values are clipped. NaN/inf, a wrong shape, an unknown or
    missing agent raise ``ValueError`` naming the agent. A move that would leave the area is
    *rejected*: the UAV stays and the slot costs hover power. A hovering (busy) UAV ignores its action.
    ``env.chosen_targets(actions)`` tells, without stepping, the device each UAV's move would fly to (under
    'learned' association the candidate its scores choose, one another UAV holds passed over).

Observation space (per agent), ``float32`` of length ``6 + 2 (N - 1)`` by default
    ``[dx/X, dy/Y, x/X, y/Y, N_f/400, N_d/J]`` then, for each other UAV in agent order, its
    position relative to this one divided by ``(X, Y)``. ``(dx, dy)`` = target - UAV, ``N_f`` =
    consecutive rejected moves, ``N_d`` = devices whose buffer is full. Options add
    (``env.observation_layout``): in 3-D the UAV's ``h / altitude_max_m`` after ``N_d/J`` and each other
    UAV's height difference over ``altitude_max_m`` after its (dx, dy); with learned association
    ``[dx/X, dy/Y, L/L_max, lambda/lambda_max, targeted by another UAV]`` for each of its K nearest
    devices (nearest first); with learned channels each channel's hovering UAVs / N; with batteries
    ``[level / battery_j, (base_x - x)/X, (base_y - y)/Y]`` to the nearest base, last.

Global state (``state()``, ``state_space``), ``float32``
    For each UAV ``[x/X, y/Y, target_x/X, target_y/Y, busy, N_f/400]`` (and ``h / altitude_max_m`` in
    3-D, and its observation's battery part with batteries), then ``N_d/J``, every device's ``L_j/L_max`` and
    ``min(t/T, 1)``: what a centralised critic needs.

Options (docs/model.md gives each with its source; defaults keep N = 1 the paper's MDP)
    ``flight: 3d`` (climb within altitude bounds; 3-D channel distance and elevation; climbing costs
    ``weight_n * V_z``), ``association: nearest | learned`` (targets by distance, a nearest-neighbour tour that
    serves every device once a round, or by the action's scores over the K nearest devices, chosen anew
    on every step until the UAV hovers),
    ``num_channels`` / ``channel_choice`` with ``interference: co_channel`` (a hover's rate follows
    the other uplinks on its channel over its whole duration), ``device_layout: clustered``, and
    ``hover_release: exact`` (a UAV freed mid-slot flies its next action from that moment).

Persistent missions (:mod:`.batteries`, :mod:`.ages`; off by default)
    ``battery_j``: each UAV's battery is drawn by its flight, hover and climb energy. A free UAV that ends a slot
    at speed 0 within ``base_radius_m`` of a base (``bases_m``, or ``num_bases`` on a grid) lands: it is busy,
    drawing nothing and holding no target, while it charges to full at ``charge_power_w`` (or swaps in
    ``swap_s``), and takes off full. A UAV not on a base whose battery is empty at the end of a slot is lost:
    it stops where it is, busy for good with no target, and its r[3] on that step pays ``lost_uav_penalty``;
    what it collected stays. Grounded UAVs come close to no one. ``ages``: each device's age of information and
    buffer age (``env.device_ages()``); ``age_price`` adds ``-age_price x mean age x the step's seconds``,
    shared by the UAVs, to r[3] under ``objective: data``. Infos then also hold ``battery_fraction``, ``landed``
    and ``lost``; the summary adds each UAV's ``lost``, ``landed_at_end``, ``recharges``, ``base_energy_j``,
    ``battery_left_j`` and the team's sums (``uavs_lost``, ...) and ages (``mean_age_s``, ``peak_age_s``,
    ``age_fairness``, ``mean_buffer_age_s``, ``peak_buffer_age_s``).

Reward (``objective``; :mod:`marl_uav.envs.rewards`)
    ``objective: paper`` (the default) is the thesis' reward below. ``objective: data`` pays each UAV, on every
    step, ``r = [Mbit uploaded in the step, uJ its hovers' devices harvested in it, -kJ it spent in it (flight and
    hover), -its near collisions]`` (the last only on a step it acted), scored with ``data_weights`` (default
    ``[1, 0.01, 1, 1]``: the return reads as Mbit collected less 1 Mbit a kJ); an upload pays as it proceeds,
    so a hover that straddles slots pays each its part and a hover over an empty buffer pays nothing.
    ``env.reward_weights`` is the w in use.

    Under ``objective: paper`` each UAV gets a vector ``r = [r_dc, r_eh, r_ec, r_aux]``:

    - ``r_dc = R/W`` (bit/s/Hz) on a step on which its hover starts, else 0;
    - ``r_eh = n_eh + sum_i P_h,i [uW]`` over the ``n_eh`` devices that hover charges, else 0;
    - ``r_ec = -P(v)`` of the slot (``-P_hov`` if the move was rejected); with
      ``include_hover_energy`` also ``-P_hov t_k / dt`` when a hover of ``t_k`` seconds starts;
    - ``r_aux = -100 (|dx/X| + |dy/Y|) - 10 N_f - 5 N_d + 500 [hover started]
      - 100 (near collisions)``, where ``(dx, dy)`` is measured to the target of this slot.

    A UAV that was hovering throughout the step acted on nothing and gets the zero vector (under 'data' it is
    paid what its upload sent and its charging harvested, less its hover energy). With
    ``team_reward`` every UAV gets the team's vector: the sum of the vectors, in which the shared
    ``-5 N_d`` counts once. The reward returned is the scalar ``w . r`` (``weights``), or the float32
    vector itself with ``vector_reward=True`` (MOMAland convention, with ``reward_spaces`` /
    ``reward_space(agent)``). ``infos[agent]["reward_vector"]`` always holds a copy of the vector.

Time and episode end
    A step is one slot for the UAVs that are free. A UAV whose hover starts becomes busy; it is
    free again at the first slot boundary after its upload ends (the rest of that slot counts as
    hover). Whenever every UAV is busy the clock jumps to the earliest hover end and that UAV is
    free at once, so with ``N = 1`` a step with a hover lasts ``dt + t_k`` (the paper's macro
    step). There is no terminal state: every agent is *truncated* once mission time ``t >= T``,
    or after ``max_cycles`` steps if that is set (PettingZoo's convention; default: T alone).

Info (per agent; every key on every step and at reset, each a number or a fixed-shape array)
    ``reward_vector`` (float32, (4,)), ``target`` (device index), ``busy`` (it will ignore its
    next action), and for a hover that starts on this step ``hover_device``, ``hover_rate_bps``,
    ``hover_duration_s`` and ``hover_charged_devices`` (how many devices it charges); without one
    they are -1, 0.0, 0.0 and 0. ``env.started_hovers`` holds those hovers with the indices of the
    devices they charge and their channel. Under ``co_channel`` the rate and duration are those
    projected at the start (later uplinks on the channel change them; the metrics use what happened).

Episode metrics
    ``env.episode_summary()``: SPEC section 4 metrics of the episode so far, complete once it has
    ended (until the next reset): ``{"per_uav": {agent: {...}}, "team": {...}}``. Each UAV's
    ``return`` is the sum of its own ``w . r``; the team's is the team reward's (``-5 N_d`` once a
    step), whether or not ``team_reward`` is set, so runs with and without it compare. With
    ``episode_info=True`` the last step's infos also carry it as ``infos[agent]["episode"]``, for
    clients that reset on their own (SuperSuit's vector envs, RLlib); that one key exists on the last
    step only, which TorchRL's wrapper does not accept, hence off by default.

Arguments
    ``UAVNetworkEnv(config=None, *, render_mode=None, render_size_px=512, vector_reward=False,
    episode_info=False, **overrides)``: ``config`` is an :class:`~marl_uav.config.EnvConfig`, a
    mapping of its fields, a YAML path, a preset's name (``"multi_uav"`` is ``configs/multi_uav.yaml``, from any
    working directory) or None (paper defaults); ``overrides`` set fields by name
    (``num_uavs=3``, ``max_cycles=25``). ``reset(seed=s)`` determines the whole episode.
    ``reset(options=...)`` may pin a scenario: any of ``uav_positions_m`` (N, 2),
    ``device_positions_m`` (J, 2), ``buffers_packets`` (J,), ``arrival_rates_pps`` (J,) and, in 3-D,
    ``uav_altitudes_m`` (N,). :func:`marl_uav.envs.parallel_env` and :func:`marl_uav.envs.env` (AEC) build it the PettingZoo way.

Rendering
    ``render_mode="rgb_array"``: ``render()`` returns the map as an (H, W, 3) uint8 array whose
    longer side is ``render_size_px`` (:mod:`marl_uav.viz.raster`, numpy only).
    ``render_mode="human"``: every reset and step is logged to a Rerun viewer that the first reset
    opens; ``render()`` returns None. Without a display it warns once and shows nothing. To watch
    training or evaluation, use their ``--rerun`` options (:mod:`marl_uav.viz.rerun_logger`).
"""

from __future__ import annotations

import math
import warnings
from functools import partial
from typing import Any, Mapping, Sequence

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from marl_uav.config import EnvConfig, resolve_env_config
from marl_uav.envs.ages import make_ages
from marl_uav.envs.batteries import make_batteries
from marl_uav.envs.flight import make_flight
from marl_uav.envs.layouts import (
    REJECTED_MOVES_SCALE, action_bounds, action_layout, observation_bounds, observation_layout, state_bounds,
)
from marl_uav.envs.targets import Where, make_target_rule
from marl_uav.envs.hovers import HoverStart, Hovers
from marl_uav.envs.rewards import make_reward
from marl_uav.metrics import EpisodeStats
from marl_uav.physics import (
    PowerCurve,
    SlotArrivals,
    buffer_packets,
    channel_gain,
    clustered_positions_m,
    draw_steps_m,
    harvested_power_w,
    lost_packets,
    uniform_positions_m,
    uplink_rate_bps,
    walk_m,
)
from marl_uav.viz.raster import draw_frame
from marl_uav.viz.scene import Scene, rate_classes

#: Slots of Poisson arrivals, and moves of the mobile devices, drawn at once. Block sizes change
#: the speed, not the distribution.
_ARRIVAL_BLOCK = 256
_MOVE_BLOCK = 16
#: Tolerances of clock comparisons (s) and of the area's edge (m: a rounding error is no exit).
_EPS_S = 1e-9
_EPS_M = 1e-9
_SCENARIO_SHAPES = {"uav_positions_m": "N2", "device_positions_m": "J2", "buffers_packets": "J", "arrival_rates_pps": "J",
                    "uav_altitudes_m": "N"}
#: The info of a UAV whose hover did not start on this step (every key is there on every step).
_NO_HOVER = {"hover_device": -1, "hover_rate_bps": 0.0, "hover_duration_s": 0.0, "hover_charged_devices": 0}


def draw_device_map(cfg: EnvConfig, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Device positions (J, 2) in m and rate classes (J,) in packets/s (SPEC section 1), drawn from ``rng``.

    Devices are i.i.d., so the first ``mobile_devices`` of them are a uniformly random subset
    in distribution; taking them as the mobile ones lets mobility work on a contiguous slice.
    """
    m = cfg.device_margin_m
    low, high = np.array([m, m]), np.array([cfg.area_width_m - m, cfg.area_height_m - m])
    if cfg.device_layout == "clustered":
        xy = clustered_positions_m(rng, cfg.num_devices, low, high, clusters=cfg.clusters,
                                   spread_m=cfg.cluster_spread_m)
    else:
        xy = uniform_positions_m(rng, cfg.num_devices, low, high)
    rates = rng.choice(np.array(cfg.arrival_rates_pps), size=cfg.num_devices)
    return xy, rates


def _check_seed(seed: Any) -> None:
    """A reset's seed is an integer >= 0 (numpy's SeedSequence takes no other); anything else is refused here,
    naming the seed, instead of deep in numpy."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"reset(seed={seed!r}): the seed must be an integer >= 0 or None, not {type(seed).__name__}")
    if seed < 0:
        raise ValueError(f"reset(seed={seed!r}): the seed must be an integer >= 0 or None")


class UAVNetworkEnv(ParallelEnv):
    """N UAVs collecting data from and charging IoT devices; the module docstring is the manual.

    Implementation note: device-level state (positions, buffers, rates; J may be thousands)
    lives in numpy arrays and is only touched by vectorised code. UAV-level state (N is a
    handful) lives in plain Python lists, because each slot touches each UAV a few times and a
    numpy call on a tiny array costs more than the arithmetic; every UAV x device interaction
    (hovers, charging, interference, targeting) is vectorised over UAVs and devices.
    """

    metadata = {"name": "uav_network_v0", "is_parallelizable": True, "render_modes": ["human", "rgb_array"],
                "render_fps": 10}

    def __init__(
        self,
        config: EnvConfig | Mapping[str, Any] | str | None = None,
        *,
        render_mode: str | None = None,
        render_size_px: int = 512,
        vector_reward: bool = False,
        episode_info: bool = False,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r}: supported modes are {self.metadata['render_modes']}")
        self.config = cfg = resolve_env_config(config, **overrides)
        if render_size_px < 32:
            raise ValueError(f"render_size_px={render_size_px}: frames need at least 32 pixels")
        self.render_mode = render_mode
        self.render_size_px = render_size_px
        self.vector_reward = vector_reward
        self.episode_info = episode_info
        n, j = cfg.num_uavs, cfg.num_devices
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._agent_set = frozenset(self.possible_agents)

        # Physics bound to this config.
        self._power = PowerCurve(cfg.max_speed_mps, **cfg.rotor_kwargs())
        self._gain = partial(channel_gain, **cfg.channel_kwargs())
        self._rate_bps = partial(uplink_rate_bps, **cfg.rate_kwargs())
        self._harvest_w = partial(harvested_power_w, **cfg.harvest_kwargs())
        self._p_hov_w = cfg.hover_power_w
        self._area_m = np.array([cfg.area_width_m, cfg.area_height_m])
        self._offdiag = ~np.eye(n, dtype=bool)
        self._num_mobile = cfg.mobile_devices

        self._flight = make_flight(cfg)  # level (the paper's) or 3-D: flight.py
        self._learned_channels = cfg.channel_choice == "learned"
        self.action_layout = action_layout(cfg)
        self._hovers = Hovers(cfg, self._flight, self._gain, self._rate_bps, self._harvest_w, self._p_hov_w,
                              self.action_layout.get("channels"))  # who hovers until when: hovers.py
        self._rule = make_target_rule(cfg, self.action_layout.get("targets"))  # association: how targets are chosen
        self._reward = make_reward(cfg)  # the objective: what a step pays (rewards.py)
        self._batteries = make_batteries(cfg)  # unlimited (the paper's) or batteries and bases: batteries.py
        self._ages = make_ages(cfg.ages)  # the devices' ages of information, or none: ages.py
        self._learned_targets = self._rule.learned
        self._action_dim = max(part.stop for part in self.action_layout.values())
        self.observation_layout = observation_layout(cfg)
        obs_low, obs_high = observation_bounds(cfg)
        self.observation_spaces = {a: spaces.Box(obs_low, obs_high, dtype=np.float32) for a in self.possible_agents}
        self._action_low, action_high = action_bounds(cfg)
        self.action_spaces = {
            a: spaces.Box(self._action_low.astype(np.float32), action_high.astype(np.float32), dtype=np.float32)
            for a in self.possible_agents
        }
        self.reward_spaces = {a: spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32) for a in self.possible_agents}
        self.state_space = spaces.Box(*state_bounds(cfg), dtype=np.float32)

        self._rng: np.random.Generator | None = None
        self._slot_arrivals: SlotArrivals | None = None
        self._slot_arrivals_rates = np.empty(0)
        self._fixed_layout = draw_device_map(cfg, np.random.default_rng(cfg.layout_seed)) if cfg.layout == "fixed" else None
        self.stats = EpisodeStats(n, j)
        self._cycles = 0
        self._has_reset = False  # a reset has completed (one that raised on a bad option has not)
        self._started_hovers: dict[str, HoverStart] = {}
        self._viewer = None  # render_mode="human": the Rerun viewer, opened on the first reset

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
        n = cfg.num_uavs
        self._has_reset = False
        if seed is not None:
            _check_seed(seed)
            self._rng = np.random.default_rng(seed)
        elif self._rng is None:
            self._rng = np.random.default_rng()
        layout_rng, init_rng, self._traffic_rng, self._mobility_rng = self._rng.spawn(4)
        positions, rates = self._fixed_layout or draw_device_map(cfg, layout_rng)
        self._dev_xy = positions.copy()
        self._lam_pps = rates.copy()
        self._backlog = init_rng.integers(0, max(cfg.initial_buffer_max_packets, 1), size=cfg.num_devices).astype(np.float64)
        lo, hi = cfg.start_box_m
        self._pos = init_rng.uniform(lo, hi, size=(n, 2)).tolist()
        self._alt = [cfg.altitude_m] * n
        if options:
            self._apply_scenario(options)
        np.minimum(self._backlog, cfg.buffer_capacity_packets, out=self._backlog)
        self._rule.reset(n, self._lam_pps)
        self._batteries.reset(n)
        self._ages.reset(self._backlog, n)
        self._age_integral_s2 = 0.0
        # Views that follow the devices' moves: the coordinates, and the positions as complex numbers x + iy.
        self._dev_x, self._dev_y = self._dev_xy[:, 0], self._dev_xy[:, 1]
        self._dev_z = self._dev_xy.view(np.complex128)[:, 0]
        if self._slot_arrivals is None or not np.array_equal(self._slot_arrivals_rates, self._lam_pps):
            self._slot_arrivals = SlotArrivals(self._lam_pps * cfg.slot_s)  # tables depend on the rates only
            self._slot_arrivals_rates = self._lam_pps.copy()
        self._arrivals = np.empty((0, cfg.num_devices))
        self._arrival_row = 0
        self._moves_m = np.empty((0, cfg.mobile_devices, 2))
        self._move_row = 0
        self._t = 0.0
        self._next_move_s = cfg.mobility_interval_s
        self._hovers.reset(n, self._gain_matrix)
        self._reward.reset(n)
        self._carry_s = [0.0] * n  # hover_release 'exact': time since the upload ended, flown by the next move
        self._n_rejected = [0] * n
        self._target = [-1] * n
        self._assign_targets(list(range(n)))
        self._n_full = self._count_full()
        self.stats = EpisodeStats(n, cfg.num_devices)
        self._cycles = 0
        self._started_hovers = {}
        self.agents = list(self.possible_agents)
        self._has_reset = True
        obs, _, vectors = self._observe([[0.0] * 4] * n)
        infos = {a: {"reward_vector": vectors[i], "target": self._target[i], "busy": False, **_NO_HOVER}
                 for i, a in enumerate(self.agents)}
        if self._batteries.on:
            self._battery_infos(infos, self._battery_part)
        if self.render_mode == "human":
            self._show(infos, reset=True)
        return obs, infos

    def step(self, actions: Mapping[str, Any]):
        if not self.agents:
            if not self._has_reset:
                raise ValueError("step() called before reset() (or after a reset that failed); call reset() first")
            raise ValueError("step() called after the episode ended (all agents truncated); call reset() first")
        cfg = self.config
        n = cfg.num_uavs
        dt = cfg.slot_s
        width, height = cfg.area_width_m, cfg.area_height_m
        stats, hovering = self.stats, self._hovers
        busy = list(hovering.busy)  # who was hovering at the start of the slot
        start = self._pos
        pos = list(start)
        n_rej = self._n_rejected
        power = [0.0] * n

        # 1. Free UAVs fly one slot (with hover_release 'exact', plus the time since their upload ended); a move
        #    that would leave the area is rejected and costs P_hov. In 3-D the climb is clipped to the bounds.
        parsed = self._parse_actions(actions)
        if self._learned_targets:
            self._rule.choose(self._target, self._target_pos, parsed, busy, self._where())
        carry, flight = self._carry_s, self._flight
        batteries, ages = self._batteries, self._ages
        grounded = batteries.grounded  # on a base or lost (batteries.py): busy, drawing nothing
        for i, action in enumerate(parsed):
            if busy[i]:
                if not grounded[i]:
                    stats.hovered(i, dt, self._p_hov_w)
                continue
            flown_s = dt + carry[i] if carry[i] else dt
            carry[i] = 0.0
            x0, y0 = start[i]
            speed_frac = action[0]
            step_m = speed_frac * cfg.max_speed_mps * flown_s
            yaw = action[1] * math.pi
            x, y = x0 + step_m * math.cos(yaw), y0 + step_m * math.sin(yaw)
            if -_EPS_M <= x <= width + _EPS_M and -_EPS_M <= y <= height + _EPS_M:
                pos[i] = [min(max(x, 0.0), width), min(max(y, 0.0), height)]
                n_rej[i] = 0
                power[i] = self._power.at_fraction(speed_frac) + flight.climb_power_w(self._alt, i, action, flown_s)
            else:
                n_rej[i] += 1
                power[i] = self._p_hov_w
                stats.rejected(i)
            stats.flew(i, flown_s, power[i])

        # 2. The clock runs one slot: traffic and mobility.
        self._advance_clock(dt)

        # 3. Arrival: a free UAV within D_dc of its target hovers (segment: anywhere on its path).
        #    rows[i] is UAV i's reward vector [r_dc, r_eh, r_ec, r_aux], completed below. With batteries, a free UAV
        #    that ends the slot at speed 0 on a base lands instead.
        radius2 = cfg.dc_radius_m ** 2
        segment = cfg.arrival_check == "segment"
        arrived = []
        landing = []
        rows = []
        for i in range(n):
            if busy[i]:
                rows.append([0.0, 0.0, 0.0, 0.0])
                continue
            (x, y), (tx, ty) = pos[i], self._target_pos[i]
            if segment:
                x0, y0 = start[i]
                px, py = x - x0, y - y0
                length2 = px * px + py * py
                frac = min(max(((tx - x0) * px + (ty - y0) * py) / length2, 0.0), 1.0) if length2 > 0 else 0.0
                cx, cy = x0 + frac * px, y0 + frac * py
                if (tx - cx) ** 2 + (ty - cy) ** 2 <= radius2:
                    pos[i] = [cx, cy]
                    x, y = cx, cy
            gx, gy = tx - x, ty - y
            if batteries.on and parsed[i][0] == 0.0 and batteries.on_base(pos[i]):
                landing.append(i)
            elif gx * gx + gy * gy <= radius2:
                arrived.append(i)
            aux = -cfg.aux_distance_coef * (abs(gx) / width + abs(gy) / height) - cfg.aux_rejected_coef * n_rej[i]
            rows.append([0.0, 0.0, -power[i], aux])
        self._pos = pos

        # 4. Near collisions at the end of the slot: counted for both UAVs of a pair (and once for the team),
        #    penalised only for the UAVs that acted in the slot (a hovering UAV cannot avoid one).
        close_counts = None
        if n > 1:
            xy = flight.points(pos, self._alt)
            diff = xy[:, None, :] - xy[None, :, :]
            close = ((diff * diff).sum(axis=2) < cfg.safety_distance_m ** 2) & self._offdiag
            if batteries.any_grounded:  # a UAV on the ground comes close to no one
                down = np.array(grounded)
                close[down, :] = close[:, down] = False
            close_counts = counts = close.sum(axis=1).tolist()
            stats.came_close(counts)
            for i, count in enumerate(counts):
                if count and not busy[i]:
                    rows[i][3] -= cfg.aux_collision_coef * count

        # 5. UAVs whose upload ended within the slot are free at its end; hovers start.
        hovers: list[HoverStart | None] = [None] * n
        ends = hovering.end_s
        released = [i for i in range(n) if busy[i] and ends[i] <= self._t + _EPS_S] if any(busy) else []
        for i in released:
            on_base = self._release(i)  # a UAV off a base flies from the slot's end: it waited on the ground
            idle_s = self._t - ends[i]
            if cfg.hover_release == "exact" and idle_s > _EPS_S and not on_base:  # its next move starts when its
                carry[i] = idle_s                                                 # upload ended
                stats.hovered(i, -idle_s, self._p_hov_w)
        lost: list[int] = []
        if batteries.on:  # landings, then the UAVs whose battery is empty at the slot's end are lost (not hovering)
            for i in landing:
                hovering.ground(i, self._t + batteries.landing(i, self._t, stats), self._t, stats)
            self._drop_targets(landing)
            lost = self._lose(batteries.emptied(stats, self._t))
            if lost:
                arrived = [i for i in arrived if i not in lost]
                released = [i for i in released if i not in lost]
        if arrived:
            targets_list = [self._target[i] for i in arrived]
            self._rule.hovers_started(targets_list, self._target)
            uav_xy = np.array([pos[i] for i in arrived])
            self._n_full -= hovering.start(self._t, arrived, targets_list, uav_xy, self._alt, self._dev_x, self._dev_y,
                                           self._backlog, parsed, rows, hovers, stats)
            if ages.on:
                ages.emptied(arrived, targets_list, self._t)
        if released:
            self._assign_targets(released)

        # 6. Every UAV busy: jump to the earliest hover end, which frees that UAV at once. With batteries a jump
        #    stops where a hovering UAV's battery empties (it is lost there, its hover cut short) and goes on; with
        #    every UAV grounded, to the end of the earliest charge, or of the mission.
        slot_full, jumped_full = self._n_full, 0.0
        while all(hovering.busy):
            first_end = min(ends)
            until = first_end if first_end != math.inf else cfg.mission_s
            if batteries.on:
                until = min(until, self._t + batteries.hover_left_s(stats, self._t, self._p_hov_w))
            jump = until - self._t
            for i in range(n):
                if not grounded[i]:
                    stats.hovered(i, jump, self._p_hov_w)
            self._advance_clock(jump)
            done = [i for i in range(n) if ends[i] <= self._t + _EPS_S]
            for i in done:
                self._release(i)
            self._assign_targets(done)
            jumped_full += self._n_full * jump / dt
            if not batteries.on:
                break
            lost += self._lose(batteries.emptied(stats, self._t))
            if self._t >= cfg.mission_s - _EPS_S:
                break
        # Overflow is N_d summed over slots of mission time: the slot, then a jump of t seconds as t / dt slots.
        stats.overflow += slot_full + jumped_full

        # 7. Truncation, rewards (the objective's: rewards.py), observations and infos.
        self._cycles += 1
        over = self._t >= cfg.mission_s - _EPS_S or (cfg.max_cycles is not None and self._cycles >= cfg.max_cycles)
        if over:
            for i, idle_s in enumerate(carry):  # 'exact' release: time left unflown at the end was spent hovering
                if idle_s:
                    stats.hovered(i, idle_s, self._p_hov_w)
                    carry[i] = 0.0
        extra = self._extra_r3(lost) if lost or cfg.age_price else None
        rows, scalars, own, team = self._reward.finish(rows, busy, self._n_full, close_counts, self._t, hovering,
                                                       stats, extra)
        stats.rewarded(own, team)
        agents = self.agents
        obs, vectors, info_vectors = self._observe(rows)
        rewards = dict(zip(agents, vectors if self.vector_reward else scalars))
        self._started_hovers = {a: h for a, h in zip(agents, hovers) if h is not None} if arrived else {}
        targets, busy_now = self._target, hovering.busy
        infos = {}
        for i, a in enumerate(agents):  # dict literals: the cheapest way to build them on every step
            hover = hovers[i]
            if hover is None:
                infos[a] = {"reward_vector": info_vectors[i], "target": targets[i], "busy": busy_now[i],
                            "hover_device": -1, "hover_rate_bps": 0.0, "hover_duration_s": 0.0,
                            "hover_charged_devices": 0}
            else:
                infos[a] = {"reward_vector": info_vectors[i], "target": targets[i], "busy": busy_now[i],
                            "hover_device": hover.device, "hover_rate_bps": hover.rate_bps,
                            "hover_duration_s": hover.duration_s, "hover_charged_devices": len(hover.charged)}
        if batteries.on:
            self._battery_infos(infos, self._battery_part)
        terminations = dict.fromkeys(agents, False)
        truncations = dict.fromkeys(agents, over)
        if over:
            self.agents = []
            if self.episode_info:
                summary = self.episode_summary()
                for info in infos.values():
                    info["episode"] = summary
        if self.render_mode == "human":
            self._show(infos, reset=False)
        return obs, rewards, terminations, truncations, infos

    def episode_summary(self) -> dict[str, dict]:
        """SPEC section 4 metrics of the episode so far: the whole episode once it has ended, until the next
        ``reset``. ``{"per_uav": {agent: {...}}, "team": {...}}``; see :mod:`marl_uav.metrics` for the keys."""
        if not self._has_reset:
            raise ValueError("episode_summary() called before reset()")
        lost_now = float(lost_packets(self._backlog, self.config.buffer_capacity_packets).sum())
        summary = self.stats.summary(self.possible_agents, self._t, lost_now)
        if self._batteries.on:
            per_uav, team = self._batteries.summary(self.stats, self._t)
            for agent, row in zip(self.possible_agents, per_uav):
                summary["per_uav"][agent].update(row)
            summary["team"].update(team)
        if self._ages.on:
            summary["team"].update(self._ages.summary(self._t))
        return summary

    def state(self) -> NDArray[np.float32]:
        cfg = self.config
        per_uav = np.concatenate(
            [
                np.array(self._pos) / self._area_m,
                np.array(self._target_pos) / self._area_m,
                np.array(self._hovers.busy, dtype=np.float64)[:, None],
                np.array(self._n_rejected, dtype=np.float64)[:, None] / REJECTED_MOVES_SCALE,
                *self._flight.height_columns(self._alt),
                *([self._battery_columns()] if self._batteries.on else []),
            ],
            axis=1,
        )
        return np.concatenate(
            [
                per_uav.ravel(),
                [self._n_full / cfg.num_devices],
                buffer_packets(self._backlog, cfg.buffer_capacity_packets) / cfg.buffer_capacity_packets,
                [min(self._t / cfg.mission_s, 1.0)],
            ]
        ).astype(np.float32)

    def render(self) -> NDArray[np.uint8] | None:
        """``rgb_array``: the map as an (H, W, 3) uint8 frame (see marl_uav.viz). ``human``: None, since every
        reset and step is already shown in the Rerun viewer."""
        if self.render_mode is None:
            warnings.warn("render() needs render_mode='rgb_array' or 'human' at construction; returning None",
                          stacklevel=2)
            return None
        if not self._has_reset:
            raise ValueError("render() called before reset()")
        if self.render_mode == "human":
            return None
        return draw_frame(self.scene(), self.render_size_px)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # ------------------------------------------------------------------ read-only views
    def scene(self) -> Scene:
        """A snapshot of the episode after ``reset`` or ``step``, as plain data for the views
        (:mod:`marl_uav.viz`): what the ``rgb_array`` frame and the Rerun logger draw."""
        cfg = self.config
        mobile = np.zeros(cfg.num_devices, dtype=bool)
        mobile[self.mobile_devices] = True
        return Scene(
            area_m=(cfg.area_width_m, cfg.area_height_m), mission_time_s=self._t,
            device_xy_m=self.device_positions_m, buffer_fill=self.buffers_packets / cfg.buffer_capacity_packets,
            rate_class=rate_classes(self._lam_pps, cfg.arrival_rates_pps), mobile=mobile,
            uav_xy_m=self.uav_positions_m, altitude_m=self.uav_altitudes_m, target=self.targets, busy=self.busy,
            hover_end_s=self.hover_end_s, channel=self.uplink_channels, started_hovers=self.started_hovers,
            uav_totals={k: np.array(v) for k, v in self.stats.per_uav.items()}, overflow=self.stats.overflow,
            ended=not self.agents, dc_radius_m=cfg.dc_radius_m, eh_radius_m=cfg.eh_radius_m,
            candidates=self.candidates if self._learned_targets else None,
            candidate_scores=self.candidate_scores if self._learned_targets else None,
            **(dict(bases_m=self.base_positions_m, battery_fraction=self.battery_fractions, landed=self.landed,
                    lost=self.lost, base_radius_m=cfg.base_radius_m) if self._batteries.on else {}),
            device_age_s=self._ages.per_device(self._t)["age_s"] if self._ages.on else None,
        )

    def chosen_targets(self, actions: Mapping[str, Any]) -> NDArray[np.int64]:
        """(N,) the target device each UAV flies this step's move to, were ``actions`` stepped now: under
        association 'learned' the candidate the scores choose (another UAV's target passed over), else its
        current target. It changes nothing; what shapes a move (a wrapper) reads it instead of guessing."""
        if not self.agents:
            raise ValueError("chosen_targets() needs an episode in progress: call reset() first")
        if not self._learned_targets:
            return self.targets
        parsed = self._parse_actions(actions)
        return np.array(self._rule.choice(self._target, parsed, self._hovers.busy, self._where()), dtype=np.int64)

    @property
    def reward_weights(self) -> tuple[float, float, float, float]:
        """The weights w of the scalar reward ``w . r``: ``weights`` (objective 'paper') or ``data_weights``."""
        return self._reward.weights

    @property
    def mission_time_s(self) -> float:
        """Mission clock t in seconds."""
        return self._t

    @property
    def uav_positions_m(self) -> NDArray[np.float64]:
        """(N, 2) horizontal UAV positions."""
        return np.array(self._pos)

    @property
    def uav_altitudes_m(self) -> NDArray[np.float64]:
        """(N,) UAV altitudes (all ``altitude_m`` in 2-D flight)."""
        return np.array(self._alt)

    @property
    def uplink_channels(self) -> NDArray[np.int64]:
        """(N,) channel of each UAV's current (or last) uplink."""
        return np.array(self._hovers.channel, dtype=np.int64)

    @property
    def candidates(self) -> NDArray[np.int64]:
        """(N, K) 'learned' association: the devices each UAV observed as candidates, nearest first."""
        if not self._learned_targets:
            raise AttributeError("candidates exist only with association 'learned'")
        return self._rule.candidates.copy()

    @property
    def candidate_scores(self) -> NDArray[np.float64]:
        """(N, K) 'learned' association: the scores each UAV last gave its candidates (when it was last free)."""
        if not self._learned_targets:
            raise AttributeError("candidate scores exist only with association 'learned'")
        return np.array(self._rule.scores)

    @property
    def battery_fractions(self) -> NDArray[np.float64]:
        """(N,) each UAV's battery level as a fraction of ``battery_j`` (all 1 without batteries)."""
        if not self._batteries.on:
            return np.ones(self.config.num_uavs)
        return np.array(self._batteries.levels_j(self.stats, self._t)) / self._batteries.capacity_j

    @property
    def base_positions_m(self) -> NDArray[np.float64]:
        """(B, 2) the charging bases (none without batteries)."""
        return self._batteries.bases_m.copy() if self._batteries.on else np.empty((0, 2))

    @property
    def landed(self) -> NDArray[np.bool_]:
        """(N,) whether each UAV is on a base, charging (False without batteries)."""
        return np.array(self._batteries.landed if self._batteries.on else [False] * self.config.num_uavs)

    @property
    def lost(self) -> NDArray[np.bool_]:
        """(N,) whether each UAV is lost (its battery emptied while not on a base; False without batteries)."""
        return np.array(self._batteries.lost if self._batteries.on else [False] * self.config.num_uavs)

    def device_ages(self) -> dict[str, NDArray[np.float64]]:
        """With ``ages``: per device (J,), its age of information now, its time-average and peak so far, and the
        same of its buffer age, in s (:mod:`marl_uav.envs.ages`)."""
        if not self._ages.on:
            raise AttributeError("device ages exist only with ages: true")
        return self._ages.per_device(self._t)

    @property
    def device_positions_m(self) -> NDArray[np.float64]:
        """(J, 2) device positions."""
        return self._dev_xy.copy()

    @property
    def buffers_packets(self) -> NDArray[np.float64]:
        """(J,) buffer contents L_j."""
        return buffer_packets(self._backlog, self.config.buffer_capacity_packets)

    @property
    def arrival_rates_pps(self) -> NDArray[np.float64]:
        """(J,) Poisson rates lambda_j."""
        return self._lam_pps.copy()

    @property
    def mobile_devices(self) -> NDArray[np.int64]:
        """Indices of the devices that move: the first ``mobile_devices`` of them (see draw_device_map)."""
        return np.arange(self._num_mobile)

    @property
    def targets(self) -> NDArray[np.int64]:
        """(N,) target device of each UAV."""
        return np.array(self._target, dtype=np.int64)

    @property
    def busy(self) -> NDArray[np.bool_]:
        """(N,) whether each UAV is hovering (and will ignore its next action)."""
        return np.array(self._hovers.busy, dtype=bool)

    @property
    def started_hovers(self) -> dict[str, HoverStart]:
        """The hovers that started on the last step, by agent (empty after ``reset``)."""
        return dict(self._started_hovers)

    @property
    def hover_end_s(self) -> NDArray[np.float64]:
        """(N,) mission time at which each busy UAV's upload ends (stale for free UAVs)."""
        return np.array(self._hovers.end_s)

    # ------------------------------------------------------------------ internals
    def _show(self, infos: dict[str, dict[str, Any]], *, reset: bool) -> None:
        """``render_mode="human"``: log this reset or step to the Rerun viewer, opened on the first reset."""
        if self._viewer is None:
            from marl_uav.viz.rerun_logger import HumanViewer  # rerun-sdk is imported only for this mode

            self._viewer = HumanViewer(self.config)
        if reset:
            self._viewer.reset(self, infos)
        else:
            self._viewer.step(self, infos)

    def _check_agent(self, agent: str) -> str:
        if agent not in self._agent_set:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return agent

    def _apply_scenario(self, options: Mapping[str, Any]) -> None:
        """Pin parts of the initial state from ``reset(options=...)``; see the module docstring."""
        cfg = self.config
        unknown = sorted(set(options) - set(_SCENARIO_SHAPES))
        if unknown:  # ignored as Gymnasium envs do, but a typo should not pass silently
            warnings.warn(f"reset ignores unknown option(s) {unknown}; known: {list(_SCENARIO_SHAPES)}", stacklevel=3)
        sizes = {"N": cfg.num_uavs, "J": cfg.num_devices, "2": 2}
        for key, value in options.items():
            if key not in _SCENARIO_SHAPES:
                continue
            shape = tuple(sizes[c] for c in _SCENARIO_SHAPES[key])
            arr = np.array(value, dtype=np.float64)
            if arr.shape != shape or not np.isfinite(arr).all() or (arr < 0).any():
                raise ValueError(f"reset option {key}: expected finite values >= 0 of shape {shape}, got {value!r}")
            if key.endswith("positions_m") and (arr > self._area_m).any():
                raise ValueError(f"reset option {key}: positions must lie in the area {self._area_m.tolist()} m")
            if key == "uav_altitudes_m":
                self._alt = self._flight.pinned(arr)
            elif key == "uav_positions_m":
                self._pos = arr.tolist()
            elif key == "device_positions_m":
                self._dev_xy = arr
            elif key == "buffers_packets":
                self._backlog = arr
            else:
                self._lam_pps = arr

    def _parse_actions(self, actions: Mapping[str, Any]) -> list[Sequence[float]]:
        """Validate the joint action; return each agent's action clipped to the box, as floats
        ([speed, yaw] fractions, then the parts of :attr:`action_layout`)."""
        if type(actions) is not dict and not isinstance(actions, Mapping):  # the ABC check is slow: dicts first
            raise ValueError(f"actions must be a dict of agent name -> action, one per agent in "
                             f"{self.possible_agents}, got {type(actions).__name__} {actions!r}")
        if actions.keys() != self._agent_set:
            missing = sorted(self._agent_set - set(actions))
            unknown = sorted(set(actions) - self._agent_set)
            raise ValueError(f"actions must name every agent once: missing {missing}, unknown {unknown}")
        dim = self._action_dim
        if dim > 2:
            try:  # the options' longer actions: checked and clipped for all agents at once
                joint = np.array([actions[a] for a in self.possible_agents], dtype=np.float64)
            except (TypeError, ValueError):
                joint = None
            if joint is not None and joint.shape == (len(self.possible_agents), dim) and np.isfinite(joint).all():
                return np.minimum(np.maximum(joint, self._action_low), 1.0).tolist()
        parsed = []
        for agent in self.possible_agents:  # the paper's two numbers, or naming the agent whose action is bad
            action = actions[agent]
            try:
                values = (action if isinstance(action, np.ndarray) else np.asarray(action, dtype=np.float64)).tolist()
                if len(values) != dim:
                    raise ValueError
                speed, yaw, *rest = map(float, values)
            except (TypeError, ValueError):
                raise ValueError(f"action of {agent} must be {dim} numbers of shape ({dim},) "
                                 f"(layout {list(self.action_layout)}), got {action!r}") from None
            if not (math.isfinite(speed) and math.isfinite(yaw) and all(map(math.isfinite, rest))):
                raise ValueError(f"action of {agent} is not finite: {action!r}")
            parsed.append((min(max(speed, 0.0), 1.0), min(max(yaw, -1.0), 1.0)))
        return parsed

    def _advance_clock(self, duration_s: float) -> None:
        """Run the device side for ``duration_s``: Poisson arrivals with loss, then mobility."""
        cfg = self.config
        if duration_s == cfg.slot_s:
            if self._arrival_row == len(self._arrivals):
                self._arrivals = self._slot_arrivals.draw(self._traffic_rng, _ARRIVAL_BLOCK)
                self._arrival_row = 0
            arrivals = self._arrivals[self._arrival_row]
            self._arrival_row += 1
        elif duration_s > 0:
            arrivals = self._traffic_rng.poisson(self._lam_pps * duration_s).astype(np.float64)
        else:
            return
        if self._ages.on and self._ages.awaiting:
            self._ages.arrived(self._t, arrivals)
        self._hovers.advance(self._t + duration_s, self.stats)
        np.add(self._backlog, arrivals, out=self._backlog)
        self._n_full = self._count_full()
        self._t += duration_s
        while self._next_move_s <= self._t + _EPS_S:
            if self._num_mobile:
                if self._move_row == len(self._moves_m):
                    self._moves_m = draw_steps_m(
                        self._mobility_rng, _MOVE_BLOCK, self._num_mobile,
                        step_x_m=cfg.mobility_step_x_m, step_y_m=cfg.mobility_step_y_m,
                    )
                    self._move_row = 0
                m = self._num_mobile
                self._dev_xy[:m] = walk_m(self._dev_xy[:m], self._moves_m[self._move_row], self._area_m)
                self._move_row += 1
                self._locate_targets()
            self._next_move_s += cfg.mobility_interval_s

    def _count_full(self) -> int:
        """N_d: devices whose buffer is full."""
        return int(np.count_nonzero(self._backlog >= self.config.buffer_capacity_packets))

    def _gain_matrix(self, uavs: list[int], devices: list[int]) -> NDArray[np.float64]:
        """[a, b]: gain from device ``devices[b]`` to UAV ``uavs[a]`` at the current positions (3-D distance)."""
        h2, h = self._flight.per_row(self._flight.heights(self._alt, uavs))
        gap = self._dev_xy[devices][None, :, :] - np.array([self._pos[i] for i in uavs])[:, None, :]
        return self._gain(np.sqrt((gap * gap).sum(axis=2) + h2), altitude_m=h)

    def _locate_targets(self) -> None:
        """Each UAV's target position; a grounded UAV (on a base, or lost) holds no target (-1) and sees its own
        position as its target's (an offset of 0)."""
        self._target_pos = self._dev_xy[self._target].tolist()
        if self._batteries.any_grounded:
            for i, down in enumerate(self._batteries.grounded):
                if down:
                    self._target_pos[i] = list(self._pos[i])

    def _drop_targets(self, uavs: list[int]) -> None:
        """``uavs`` are grounded: they give up their targets (other UAVs may take them). Nothing to do when none
        is: it runs on every step with batteries."""
        if not uavs:
            return
        for i in uavs:
            self._target[i] = -1
        self._locate_targets()

    def _release(self, i: int) -> bool:
        """UAV i's hover, or its stay on a base, is over: it is free. Returns whether it was on a base (its battery
        full again) rather than hovering (its device's upload completed, for the ages)."""
        self._hovers.busy[i] = False
        if self._batteries.on and self._batteries.landed[i]:
            self._batteries.takeoff(i, self.stats)
            return True
        if self._ages.on:
            self._ages.uploaded(i, self._hovers.end_s[i])
        return False

    def _lose(self, lost: list[int]) -> list[int]:
        """``lost`` UAVs (their batteries empty, not on a base) stop for good and give up their targets; a hover in
        progress is cut short: the bits and the charge it had not delivered yet are taken off what it collected
        (booked whole when it started), and its upload never completes. Returns them."""
        hovers, stats = self._hovers, self.stats
        for i in lost:
            if hovers.busy[i]:
                bits, uj = hovers.ahead(i, self._t)
                stats.cut_short(i, hovers.device[i], bits, uj)
                if self._ages.on:
                    self._ages.uploading[i] = -1
            hovers.ground(i, math.inf, self._t, stats)
        self._drop_targets(lost)
        return lost

    def _extra_r3(self, lost: list[int]) -> list[float]:
        """What this step adds to each UAV's r[3] beyond its objective's terms: ``-lost_uav_penalty`` for each UAV
        lost on it, and the age price's share."""
        cfg = self.config
        n = cfg.num_uavs
        extra = [0.0] * n
        for i in lost:
            extra[i] -= cfg.lost_uav_penalty
        if cfg.age_price:
            integral = self._ages.integral_s2(self._t)
            share = cfg.age_price * (integral - self._age_integral_s2) / cfg.num_devices / n
            self._age_integral_s2 = integral
            extra = [value - share for value in extra]
        return extra

    def _battery_columns(self) -> NDArray[np.float64]:
        """(N, 3) each UAV's battery level as a fraction of its capacity and its offset to the nearest base, as
        fractions of (X, Y): the observations' and the state's battery part (batteries.py)."""
        cfg = self.config
        return np.array(self._batteries.columns(self._pos, (cfg.area_width_m, cfg.area_height_m), self.stats, self._t))

    def _battery_infos(self, infos: dict[str, dict[str, Any]], columns: NDArray[np.float32]) -> None:
        """Add each UAV's battery fraction (``columns``: the observations' battery part) and whether it is landed or
        lost to its info."""
        batteries = self._batteries
        for agent, fraction, landed, lost in zip(self.possible_agents, columns[:, 0].tolist(), batteries.landed,
                                                 batteries.lost):
            info = infos[agent]
            info["battery_fraction"] = fraction
            info["landed"] = landed
            info["lost"] = lost

    def _where(self) -> Where:
        return Where(self._pos, self._dev_xy, self._backlog, self._lam_pps)

    def _assign_targets(self, uavs: list[int]) -> None:
        """Give each UAV in ``uavs`` a target by the association's rule (targets.py)."""
        self._rule.assign(self._target, uavs, self._where())
        self._locate_targets()

    def _observe(
        self, reward_rows: list[list[float]]
    ) -> tuple[dict[str, NDArray[np.float32]], NDArray[np.float32], NDArray[np.float32]]:
        """Each agent's observation, and ``reward_rows`` as float32 twice (for the rewards and for the infos: a
        client that edits a reward in place must not change the info), made in one array for speed."""
        cfg = self.config
        n = cfg.num_uavs
        sx, sy = 1.0 / cfg.area_width_m, 1.0 / cfg.area_height_m
        nd = self._n_full / cfg.num_devices
        own = [
            [(tx - x) * sx, (ty - y) * sy, x * sx, y * sy, nf / REJECTED_MOVES_SCALE, nd, *r, *r]
            for (x, y), (tx, ty), nf, r in zip(self._pos, self._target_pos, self._n_rejected, reward_rows)
        ]
        batteries = self._batteries.on
        if batteries:  # the battery part rides in the same array, after the reward copies
            for row, part in zip(own, self._batteries.columns(self._pos, (cfg.area_width_m, cfg.area_height_m),
                                                              self.stats, self._t)):
                row += part
        packed = np.array(own, dtype=np.float32)
        obs, vectors, copies = packed[:, :6], packed[:, 6:10], packed[:, 10:14]
        flight = self._flight
        parts = [obs, *flight.height_columns(self._alt)]
        if n > 1:
            xy = flight.points(self._pos, self._alt)
            others = (xy[None, :, :] - xy[:, None, :]) / flight.scale(self._area_m)  # [i, j]: j relative to i
            parts.append(others[self._offdiag].reshape(n, flight.other_dim * (n - 1)))
        if self._learned_targets:
            parts.append(self._rule.features(self._target, self._pos, self._dev_xy, self._dev_z, self._backlog,
                                             self._area_m))
        if self._learned_channels:
            hovering = self._hovers
            load = np.bincount([c for c, b in zip(hovering.channel, hovering.busy) if b], minlength=cfg.num_channels)
            parts.append(np.broadcast_to(load / n, (n, cfg.num_channels)))
        if batteries:
            self._battery_part = packed[:, 14:]
            parts.append(self._battery_part)
        if len(parts) > 1:
            obs = np.concatenate(parts, axis=1, dtype=np.float32)
        return dict(zip(self.possible_agents, obs)), vectors, copies


def parallel_env(config: EnvConfig | Mapping[str, Any] | str | None = None, **kwargs: Any) -> UAVNetworkEnv:
    """The env as a PettingZoo ``ParallelEnv`` (PettingZoo's constructor convention); arguments as
    :class:`UAVNetworkEnv`'s."""
    return UAVNetworkEnv(config, **kwargs)


def env(config: EnvConfig | Mapping[str, Any] | str | None = None, **kwargs: Any) -> AECEnv:
    """The env as a PettingZoo ``AECEnv``: agents act in turn, ``uav_0`` first, and a step of the
    parallel env runs once every agent has acted."""
    return parallel_to_aec(UAVNetworkEnv(config, **kwargs))
