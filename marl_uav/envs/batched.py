"""B missions of the UAV network stepped at once: the array core of the env, and its numpy vector face.

BatchedUAVNetwork
=================

``BatchedUAVNetwork(config, num_envs=B)`` runs B independent missions of :class:`~marl_uav.envs.UAVNetworkEnv`'s
MDP (its docstring is the manual: spaces, dynamics, rewards, metrics) as arrays with a leading mission axis:
UAVs (B, N), devices (B, J). The PettingZoo env is this core with B = 1 and a dict face, so every rule of a step
exists once, here. Mission b given seed s and the action stream a_0, a_1, ... is the mission the PettingZoo env
runs after ``reset(seed=s)`` and ``step`` with the same actions, bit for bit (tests/test_batched.py), because each
mission keeps its own numpy Generators, spawned and drawn in one order, and its numbers do not depend on B.

How it is written, for speed at B = 1 and at B in the thousands: the slot (flight, traffic, mobile devices,
arrival checks, near collisions, rewards, observations) is one fused numba kernel over missions and UAVs
(:mod:`.kernels`, cached beside it); the events (a hover starts, an upload ends, a target is chosen, the clock jumps) are kernels
over the missions that have them, and the channel, rate and harvesting formulas run as numpy calls through
:mod:`marl_uav.physics` on the links the kernels list (so each formula exists once, with numpy's rounding). The
state is a few packed arrays, each part named by a view (``pos``, ``busy``, ``t``, ...), so that a kernel call
passes few arguments.

API (Gymnasium's vector-env conventions, numpy arrays, agents in ``uav_0 ... uav_{N-1}`` order)
    ``reset(seed=None)`` -> ``obs (B, N, D) float32, infos``: ``seed`` an int (mission b gets ``seed + b``), a
    sequence of B ints, or None (fresh entropy the first time, then each mission's next episode).
    ``step(actions (B, N, A))`` -> ``obs, rewards (B, N) float64 (or (B, N, 4) float32 with vector_reward),
    terminations (B, N), truncations (B, N), infos``. ``infos`` is a dict of (B, N) arrays under the PettingZoo
    env's info keys (``reward_vector`` (B, N, 4)), plus ``"episode"``: {b: summary} for the missions that ended
    on this step, their ``episode_summary()``. Auto-reset is Gymnasium's *next step*: the step after a mission
    ends resets it (seed None: its next episode) and returns its reset observation, zero rewards, no
    truncation; its actions on that step are ignored.

Options
    Every option of the env: 3-D flight, each association ('priority', 'nearest', 'learned'), channels (fixed or
    learned) with or without co-channel interference, each layout, mobile devices, both objectives, both arrival
    checks and hover releases, batteries and bases, ages and the age price. Batteries, ages and co-channel uplinks
    are each mission's own objects (:mod:`.batteries`, :mod:`.ages`, :mod:`.uplinks`), stepped mission by mission:
    their rules exist once, at a cost per mission that the throughput benchmark shows.
"""

from __future__ import annotations

from functools import partial
from typing import Any, Mapping, Sequence

import warnings
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from marl_uav.config import EnvConfig, resolve_env_config
from marl_uav.envs.layouts import (
    action_bounds, action_layout, observation_bounds, observation_layout, state_bounds,
)
from marl_uav.envs.ages import Ages
from marl_uav.envs.batteries import Batteries, base_positions_m
from marl_uav.envs.kernels import (  # the kernels, the packed state's columns and the stages of a step
    _ALT, _ARRIVED, _BLOCK_ROW, _BUSY, _BUSY0, _CARRY, _CHANNEL, _CHARGE, _CYCLES, _DEVICE, _END, _EPS_S, _EVENTS,
    _F, _FINISHED, _FLOWN, _FRESH, _GROUNDED, _HCHARGED, _HDEV, _HDUR, _HOVER_J, _HOVER_S, _HRATE, _LANDING, _LOST,
    _NEAR, _NEXT_MOVE, _NFULL, _NREJ, _OVER, _OVERFLOW, _PAIRS, _RATE, _STAGE, _Slot, _T, _TARGET, _TEAM_RETURN,
    _TO_MOVE, _TO_REFILL, _TX, _TY, _X, _Y, _add_arrivals, _clip_actions, _assign, _choose_targets, _finish,
    _hover_book, _hover_links, _jump_begin, _jump_traffic, _locate, _move, _observe, _releases, _slot,
    _write_candidates,
)
from marl_uav.envs.uplinks import Uplink, Uplinks
from marl_uav.metrics import PER_UAV_FIELDS, EpisodeStats
from marl_uav.physics import (
    clustered_positions_m, uniform_positions_m, PowerCurve, SlotArrivals, buffer_packets, channel_gain, data_bits, draw_steps_m, harvested_power_w,
    lost_packets, received_power_w, uplink_rate_bps,
)

#: Slots of arrivals and moves of the mobile devices drawn at once: the PettingZoo env's blocks, so that each
#: mission draws its Generators in the same order.
ARRIVAL_BLOCK = 256
MOVE_BLOCK = 16


SCENARIO_SHAPES = {"uav_positions_m": "N2", "device_positions_m": "J2", "buffers_packets": "J", "arrival_rates_pps": "J",
                    "uav_altitudes_m": "N"}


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


def scenario_arrays(cfg: EnvConfig, options: Mapping[str, Any]) -> dict[str, NDArray[np.float64]]:
    """The parts of an initial state that ``reset(options=...)`` pins (see the module docstring), checked: each a
    float64 array of its shape, finite, >= 0, positions in the area and altitudes (3-D only) in their bounds. An
    unknown key is ignored with a warning, as Gymnasium envs ignore them, since a typo should not pass silently."""
    unknown = sorted(set(options) - set(SCENARIO_SHAPES))
    if unknown:
        warnings.warn(f"reset ignores unknown option(s) {unknown}; known: {list(SCENARIO_SHAPES)}", stacklevel=4)
    sizes = {"N": cfg.num_uavs, "J": cfg.num_devices, "2": 2}
    area = np.array([cfg.area_width_m, cfg.area_height_m])
    pinned = {}
    for key, value in options.items():
        if key not in SCENARIO_SHAPES:
            continue
        shape = tuple(sizes[c] for c in SCENARIO_SHAPES[key])
        arr = np.array(value, dtype=np.float64)
        if arr.shape != shape or not np.isfinite(arr).all() or (arr < 0).any():
            raise ValueError(f"reset option {key}: expected finite values >= 0 of shape {shape}, got {value!r}")
        if key.endswith("positions_m") and (arr > area).any():
            raise ValueError(f"reset option {key}: positions must lie in the area {area.tolist()} m")
        if key == "uav_altitudes_m" and cfg.flight != "3d":
            raise ValueError("reset option uav_altitudes_m needs flight '3d' (in 2-D every UAV flies at altitude_m)")
        if key == "uav_altitudes_m" and ((arr < cfg.altitude_min_m).any() or (arr > cfg.altitude_max_m).any()):
            raise ValueError(f"reset option uav_altitudes_m: {arr.tolist()!r} must lie in "
                             f"[{cfg.altitude_min_m}, {cfg.altitude_max_m}] m")
        pinned[key] = arr
    return pinned


@dataclass(frozen=True, eq=False)  # eq=False: it holds an array, whose == is elementwise
class HoverStart:
    """A hover that started on the last step: the device uploading, its rate, how long, whom it charges."""

    device: int
    rate_bps: float
    duration_s: float
    charged: NDArray[np.int64]  # indices of the devices this hover charges (the target excluded)
    channel: int = 0  # the uplink's channel


class _Totals:
    """One mission's totals as :class:`~marl_uav.metrics.EpisodeStats` shows them (``per_uav[name][i]``): what the
    batteries read (views into the mission's rows of the core's array)."""

    def __init__(self, totals: NDArray[np.float64]) -> None:
        self.per_uav = {name: totals[:, k] for name, k in _F.items()}


class BatchedUAVNetwork:
    """B missions of the UAV network at once; the module docstring is the manual."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, config: EnvConfig | Mapping[str, Any] | str | None = None, num_envs: int = 1, *,
                 vector_reward: bool = False, **overrides: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs={num_envs!r}: the number of missions must be an integer >= 1")
        self.config = cfg = resolve_env_config(config, **overrides)
        self.num_envs = b = int(num_envs)
        self.vector_reward = vector_reward
        self.possible_agents = [f"uav_{i}" for i in range(cfg.num_uavs)]
        self.single_observation_space = spaces.Box(*observation_bounds(cfg), dtype=np.float32)
        low, high = action_bounds(cfg)
        self.single_action_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        self.state_space = spaces.Box(*state_bounds(cfg), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, b)  # (B, N, D)
        self.action_space = batch_space(self.single_action_space, b)  # (B, N, A)
        #: The weights w of the scalar reward w . r: ``weights`` (objective 'paper') or ``data_weights``.
        self.reward_weights = cfg.data_weights if cfg.objective == "data" else cfg.weights
        n, j = cfg.num_uavs, cfg.num_devices
        self._table_w = np.array(PowerCurve(cfg.max_speed_mps, **cfg.rotor_kwargs())._table_w)
        self._gain = partial(channel_gain, **cfg.channel_kwargs())
        self._rate_bps = partial(uplink_rate_bps, **cfg.rate_kwargs())
        self._harvest_w = partial(harvested_power_w, **cfg.harvest_kwargs())
        self._p_hov_w = cfg.hover_power_w
        self._fixed_map = draw_device_map(cfg, np.random.default_rng(cfg.layout_seed)) if cfg.layout == "fixed" else None
        self._area_m = np.array([cfg.area_width_m, cfg.area_height_m])
        self._nearest = cfg.association == "nearest"
        self._learned = cfg.association == "learned"
        self._rule = {"priority": 0, "nearest": 1, "learned": 2}[cfg.association]  # the kernel's _assign_mission
        layout = action_layout(cfg)
        self._target_scores = layout.get("targets")
        self._k = cfg.candidates_k
        self._max_rate_pps = max(max(cfg.arrival_rates_pps), 1e-12)
        obs_layout = observation_layout(cfg)
        self._candidates_part = obs_layout.get("candidates")
        self._load_at = obs_layout["channel_load"].start if "channel_load" in obs_layout else 0
        self._three_d = cfg.flight == "3d"
        self._exact = cfg.hover_release == "exact"
        self._data = cfg.objective == "data"
        self._co_channel = cfg.interference == "co_channel"
        self._with_batteries = cfg.batteries
        self._with_ages = cfg.ages
        self._bases_m = base_positions_m(cfg) if cfg.batteries else np.empty((0, 2))
        # Batteries and ages are each mission's own objects (batteries.py, ages.py), reading the totals through
        # _Totals: their rules exist once.
        self._batteries: list[Batteries | None] = [None] * b
        self._ages: list[Ages | None] = [None] * b
        self._age_integral_s2 = np.zeros(b)
        self._battery_part = obs_layout.get("battery")
        self._uplinks: list[Uplinks | None] = [None] * b  # co-channel: each mission's uplinks in progress (uplinks.py)
        self._climb = layout.get("climb")
        self._channel_scores = layout.get("channels")
        m = cfg.mobile_devices
        # Each mission's state: the PettingZoo env's, with a leading mission axis.
        self._rngs: list[np.random.Generator | None] = [None] * b
        self._traffic: list[np.random.Generator | None] = [None] * b
        self._mobility: list[np.random.Generator | None] = [None] * b
        # One sampler for a fixed map (the same rates in every mission), else each mission's own.
        self._shared_sampler = SlotArrivals(self._fixed_map[1] * cfg.slot_s) if self._fixed_map is not None else None
        self._sampler: list[SlotArrivals | None] = [self._shared_sampler] * b
        self._sampler_lam: list[NDArray[np.float64]] = [
            self._fixed_map[1].copy() if self._fixed_map is not None else np.empty(0)] * b
        self.dev_xy = np.zeros((b, j, 2))
        self.lam_pps = np.zeros((b, j))
        self.backlog = np.zeros((b, j))
        self.served = np.zeros((b, j), dtype=bool)
        top = int(max(cfg.arrival_rates_pps) * cfg.slot_s + 12 * np.sqrt(max(cfg.arrival_rates_pps) * cfg.slot_s) + 40)
        self._block_dtype = np.uint8 if top < 256 else np.uint16 if top < 65536 else np.float64
        self._blocks = np.zeros((b, ARRIVAL_BLOCK, j), dtype=self._block_dtype)
        self._moves = np.zeros((b, MOVE_BLOCK, m, 2))
        self._move_row = np.full(b, MOVE_BLOCK, dtype=np.int64)
        # The UAVs' and the missions' state, packed for the kernels; each part is named by a view.
        self._uf = np.zeros((b, n, 14))
        self._ui = np.zeros((b, n, 7), dtype=np.int64)
        self._ub = np.zeros((b, n, 6), dtype=bool)
        self._mf = np.zeros((b, 4))
        self._mi = np.zeros((b, 6), dtype=np.int64)
        self._bind_views()
        self._block_row[:] = ARRIVAL_BLOCK
        self.target[:] = -1
        self.paid = np.zeros((b, n, 3))  # objective 'data': each UAV's [bits, uJ, J] paid so far
        k = cfg.candidates_k
        self.candidates = np.zeros((b, n, k), dtype=np.int64)  # 'learned': each UAV's K nearest devices, observed
        self.scores = np.zeros((b, n, k))  # 'learned': the scores each UAV last gave its candidates
        self.totals = np.zeros((b, n, len(PER_UAV_FIELDS)))
        self.device_bits = np.zeros((b, j))
        self.active = np.zeros(b, dtype=bool)  # the mission's episode is running
        self._ended = np.zeros(b, dtype=bool)  # it ended on the last step: reset on this one
        self._has_reset = False
        # Per-step outputs and scratch.
        self._rows = np.zeros((b, n, 4))
        self._scalars = np.zeros((b, n))
        self._vectors = np.zeros((b, n, 4), dtype=np.float32)
        self._obs = np.zeros((b, n) + self.single_observation_space.shape, dtype=np.float32)
        self._no_extra = np.zeros((b, n))
        self._no_over = np.zeros(b, dtype=bool)
        self._all = np.arange(b)
        self._spent = np.zeros(b, dtype=bool)
        self._drawn_j = np.zeros((b, n))  # batteries: each UAV's energy total at its last full battery, kept by Batteries
        self._released = np.zeros((b, n), dtype=bool)
        self._to_restart = 0  # missions that ended on the last step, to reset on this one
        self.record_hovers = False  # keep each step's started hovers in hover_log (the PettingZoo face does)
        self.hover_log: dict[tuple[int, int], HoverStart] = {}
        self._action = np.zeros((b, n) + self.single_action_space.shape)  # the step's checked actions
        self._action_low = self.single_action_space.low.astype(np.float64)
        self._action_high = self.single_action_space.high.astype(np.float64)
        self._slot_consts = _Slot(
            dt=cfg.slot_s, max_speed=cfg.max_speed_mps, width=cfg.area_width_m, height=cfg.area_height_m,
            p_hov=cfg.hover_power_w, three_d=self._three_d, climb_mps=cfg.max_climb_mps, low_m=cfg.altitude_min_m,
            high_m=cfg.altitude_max_m, weight_n=cfg.weight_n, segment=cfg.arrival_check == "segment",
            dc_r2=cfg.dc_radius_m ** 2, base_r2=cfg.base_radius_m ** 2, dist_coef=cfg.aux_distance_coef,
            rej_coef=cfg.aux_rejected_coef, safety2=cfg.safety_distance_m ** 2,
            collision_coef=cfg.aux_collision_coef, capacity=cfg.buffer_capacity_packets,
            interval_s=cfg.mobility_interval_s, mission_s=cfg.mission_s, max_cycles=cfg.max_cycles or 0,
            overflow_coef=cfg.aux_overflow_coef, team_reward=cfg.team_reward, data=self._data,
            w0=float(self.reward_weights[0]), w1=float(self.reward_weights[1]), w2=float(self.reward_weights[2]),
            w3=float(self.reward_weights[3]), num_devices=cfg.num_devices,
            channel_load=self._channel_scores is not None, load_at=self._load_at, num_channels=cfg.num_channels,
            co_channel=self._co_channel, ages=self._with_ages, batteries=self._with_batteries,
            capacity_j=float(cfg.battery_j or 0.0),
            finishable=not (cfg.age_price or (self._co_channel and self._data)))
        self._bind_args()

    # ------------------------------------------------------------------ copies
    _VIEWS = ("pos", "target_xy", "alt", "end_s", "carry_s", "rate_bps", "charge_uw", "nrej", "target", "channel",
              "device", "_close", "busy", "_busy0", "grounded", "_arrived", "_landing", "_lost_now", "t", "next_move_s",
              "overflow", "team_return", "n_full", "cycles", "pairs", "_block_row", "_stage", "_over", "_hover",
              "_views", "_args")

    def _bind_views(self) -> None:
        """Name the parts of the packed state (views, so that the kernels and the numpy code share them)."""
        uf, ui, ub, mf, mi = self._uf, self._ui, self._ub, self._mf, self._mi
        self.pos, self.target_xy = uf[:, :, _X:_Y + 1], uf[:, :, _TX:_TY + 1]
        self.alt = uf[:, :, _ALT]
        self.end_s = uf[:, :, _END]  # when each busy UAV's upload (or stay on a base) ends
        self.carry_s = uf[:, :, _CARRY]  # 'exact' release: time since the upload ended, flown by the next move
        self.rate_bps = uf[:, :, _RATE]  # of each UAV's (last) hover, at its start
        self.charge_uw = uf[:, :, _CHARGE]  # harvested power of each UAV's hover, summed over the devices it charges
        self.nrej, self.target, self.channel = ui[:, :, _NREJ], ui[:, :, _TARGET], ui[:, :, _CHANNEL]
        self.device = ui[:, :, _DEVICE]  # the device of each UAV's (last) hover
        self._close = ui[:, :, _NEAR]
        self.busy, self._busy0 = ub[:, :, _BUSY], ub[:, :, _BUSY0]
        self.grounded = ub[:, :, _GROUNDED]  # on a base or lost (batteries): busy, drawing nothing
        self._arrived, self._landing, self._lost_now = ub[:, :, _ARRIVED], ub[:, :, _LANDING], ub[:, :, _LOST]
        self.t, self.next_move_s = mf[:, _T], mf[:, _NEXT_MOVE]
        self.overflow, self.team_return = mf[:, _OVERFLOW], mf[:, _TEAM_RETURN]
        self.n_full, self.cycles, self.pairs = mi[:, _NFULL], mi[:, _CYCLES], mi[:, _PAIRS]
        self._block_row, self._stage, self._over = mi[:, _BLOCK_ROW], mi[:, _STAGE], mi[:, _OVER]
        self._hover = {"hover_device": ui[:, :, _HDEV], "hover_rate_bps": uf[:, :, _HRATE],
                       "hover_duration_s": uf[:, :, _HDUR], "hover_charged_devices": ui[:, :, _HCHARGED]}

    def _bind_args(self) -> None:
        """The per-mission views of the totals the batteries read, and the slot kernel's arguments."""
        self._views = [_Totals(self.totals[k]) for k in range(self.num_envs)]
        self._args = (self._uf, self._ui, self._ub, self._mf, self._mi, self.totals, self._action, self._table_w,
                      self._blocks, self.backlog, self._rows, self._scalars, self._vectors, self._obs, self.paid,
                      self._bases_m, self.active, self._ended, self.dev_xy, self._moves, self._move_row,
                      self._drawn_j, self._slot_consts)

    def __getstate__(self) -> dict[str, Any]:
        """A copy (deepcopy, pickle: SuperSuit's vector envs copy the env) holds the packed arrays, not their
        views, which a copy would turn into arrays of their own."""
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_views()
        self._bind_args()
        for b, batteries in enumerate(self._batteries):  # a copy held their take-off totals apart from the core's
            if batteries is not None:
                batteries.drawn_at_takeoff_j = self._drawn_j[b]

    # ------------------------------------------------------------------ API
    def reset(self, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start the missions' episodes: all of them, or those of ``options["reset_mask"]`` ((B,) bool, Gymnasium's
        partial reset; the others go on). See the module docstring for ``seed``. Returns every mission's
        observation (the others' as their last step left them) and infos."""
        b = self.num_envs
        mask = np.ones(b, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (b,) or mask.dtype != np.bool_:
                raise ValueError(f"reset(options={{'reset_mask': ...}}): a ({b},) bool array, got {options['reset_mask']!r}")
        if not self._has_reset and not mask.all():
            raise ValueError("the first reset() starts every mission: reset_mask must be all True")
        if seed is None:
            seeds: Sequence[int | None] = [None] * b
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + k for k in range(b)]
        else:
            seeds = list(seed)
            if len(seeds) != b:
                raise ValueError(f"reset(seed=...): {len(seeds)} seeds for {b} missions")
        for k, s in enumerate(seeds):
            if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0):
                raise ValueError(f"reset(seed=...): mission {k}'s seed {s!r} must be an integer >= 0 or None")
        missions = np.flatnonzero(mask)
        self._restart(missions, [seeds[k] for k in missions])
        return self._obs.copy(), self._infos({})

    def _restart(self, missions: NDArray[np.int64], seeds: Sequence[int | None],
                 scenario: Mapping[str, NDArray[np.float64]] | None = None) -> None:
        """Start the episodes of ``missions`` (their seeds; ``scenario`` pins parts of their initial states) and
        observe them; the others go on."""
        for k, seed in zip(missions, seeds):
            self._reset_mission(int(k), seed, scenario)
        self._ended[missions] = False
        self._to_restart = int(self._ended.sum())
        self._has_reset = True
        self.hover_log = {}
        self._observe(missions)

    def step(self, actions: NDArray[np.floating]) -> tuple[Any, ...]:
        """One step of every mission; see the module docstring."""
        if not self._has_reset:
            raise ValueError("step() called before reset(); call reset() first")
        over, episodes = self._step(self._parse(actions))
        n = self.config.num_uavs
        truncations = np.repeat(over[:, None], n, axis=1)
        rewards = self._vectors.copy() if self.vector_reward else self._scalars.copy()
        return (self._obs.copy(), rewards, np.zeros(truncations.shape, dtype=bool), truncations,
                self._infos(episodes, self._vectors.copy()))

    def _step(self, action: NDArray[np.float64]) -> tuple[NDArray[np.bool_], dict[int, dict]]:
        """One step of every mission on checked actions (B, N, A), leaving its outputs in the step's buffers
        (``_obs``, ``_scalars``, ``_vectors``, the hover infos). Returns which missions ended and their summaries."""
        if self.hover_log:
            self.hover_log = {}
        if self._to_restart:  # next-step auto-reset: these start their next episode (and step on the next step)
            restarting = np.flatnonzero(self._ended)
            self._restart(restarting, [None] * len(restarting))
            self._stage[restarting] = _FRESH
            self._scalars[restarting] = 0.0
        stepping = self.active & (self._stage != _FRESH) if self._learned or self._with_batteries else None
        if self._learned:
            self._choice(stepping[:, None] & ~self.busy, action, apply=True)
        if action is not self._action:
            np.copyto(self._action, action)
        args = self._args
        stopped, ended = _slot(self._all, *args)
        if stopped:
            stage = self._stage
            flown = np.flatnonzero(stage == _FLOWN)
            self._before_traffic(flown)
            spent = np.flatnonzero(stage == _TO_REFILL)
            for k in spent:
                self._refill(int(k))
            again = np.concatenate((flown, spent))
            if len(again):
                ended += _slot(again, *args)[1]
            moving = np.flatnonzero(stage == _TO_MOVE)
            while len(moving):  # a block of the mobile devices' steps ran out
                self._draw_moves(moving)
                ended += _slot(moving, *args)[1]
                moving = moving[stage[moving] == _TO_MOVE]
            rest = stage == _EVENTS
            if rest.any():
                ended += self._events(rest, action)
        if self._learned or self._with_batteries:
            self._observe_apart(np.flatnonzero(stepping))
        self._to_restart = ended
        if not ended:
            return self._no_over, {}
        over = self._ended.copy()
        return over, {int(k): self.episode_summary(int(k)) for k in np.flatnonzero(over)}

    def _events(self, rest: NDArray[np.bool_], action: NDArray[np.float64]) -> int:
        """Steps 5 to 7 of the ``rest`` (B,) missions, which the slot kernel stopped at their events: releases, landings
        and losses, hovers, targets, jumps; then their overflow, truncation, reward and observations."""
        cfg = self.config
        b = self.num_envs
        # 5. Uploads that ended within the slot free their UAVs at its end; hovers start; freed UAVs get targets.
        missions = np.flatnonzero(rest)
        self._released[:] = False
        released = self._release(missions)
        arrived = self._arrived & rest[:, None]
        self._lost_now[:] = False
        if self._with_batteries:  # landings, then the UAVs whose battery is empty at the slot's end are lost
            for k in np.flatnonzero(rest):
                self._land_and_lose(int(k))
            arrived &= ~self._lost_now
            released &= ~self._lost_now
        if arrived.any():
            self._start_hovers(arrived, action)
        if released.any():
            self._assign(released)
        # 6. Every UAV busy: jump to the earliest hover end, which frees that UAV at once (with batteries, on
        #    until one is free, a battery empties or the mission ends).
        slot_full = self.n_full.astype(np.float64)
        jumped_full = np.zeros(b)
        jumping = np.flatnonzero(rest & self.busy.all(axis=1))
        if len(jumping) and self._with_batteries:
            for k in jumping:
                jumped_full[k] = self._jump(int(k))
        elif len(jumping):
            jumped_full[jumping] = self._jump_once(jumping)
        # 7. Overflow, truncation, rewards and observations (the kernel's), with what this step adds to r[3].
        extra, has_extra = self._extra_r3(rest)
        ahead, own_ahead = self._no_extra, True
        if self._co_channel and self._data:  # the bits a hover still has to send, at the rate of the moment
            ahead, own_ahead = np.zeros(self.busy.shape), False
            for k in missions:
                for i in range(cfg.num_uavs):
                    ahead[k, i] = self._ahead(int(k), i, float(self.t[k]))[0]
        ended = _finish(missions, self._uf, self._ui, self._ub, self._mf, self._mi, self._rows, self._scalars,
                        self._vectors, self._obs, self.totals, self.paid, extra, has_extra, ahead, own_ahead, slot_full,
                        jumped_full, self.active, self._ended, self._slot_consts)
        return ended

    def chosen_targets(self, actions: NDArray[np.floating]) -> NDArray[np.int64]:
        """(B, N) the target device each UAV flies this step's move to, were ``actions`` (B, N, A) stepped now:
        under association 'learned' the candidate the scores choose (another UAV's target passed over), else its
        current target. It changes nothing; what shapes a move (:class:`~marl_uav.envs.wrappers.BatchedMoves`)
        reads it."""
        if not self._has_reset:
            raise ValueError("chosen_targets() called before reset(); call reset() first")
        if not self._learned:
            return self.target.copy()
        return self._choice(~self.busy, self._parse(actions, out=np.empty_like(self._action)), apply=False)

    def stats(self, mission: int) -> EpisodeStats:
        """Mission ``mission``'s running totals as an :class:`~marl_uav.metrics.EpisodeStats` (a copy)."""
        cfg = self.config
        stats = EpisodeStats(cfg.num_uavs, cfg.num_devices)
        stats.per_uav = {name: self.totals[mission, :, k].tolist() for name, k in _F.items()}
        stats.device_bits = self.device_bits[mission].copy()
        stats.overflow = float(self.overflow[mission])
        stats.near_collision_pairs = float(self.pairs[mission])
        stats.team_return = float(self.team_return[mission])
        return stats

    def episode_summary(self, mission: int) -> dict[str, dict]:
        """Mission ``mission``'s SPEC section 4 metrics so far (``UAVNetworkEnv.episode_summary``'s keys)."""
        cfg = self.config
        stats = self.stats(mission)
        lost_now = float(lost_packets(self.backlog[mission], cfg.buffer_capacity_packets).sum())
        t = float(self.t[mission])
        summary = stats.summary(self.possible_agents, t, lost_now)
        if self._with_batteries:
            per_uav, team = self._batteries[mission].summary(self._views[mission], t)
            for agent, row in zip(self.possible_agents, per_uav):
                summary["per_uav"][agent].update(row)
            summary["team"].update(team)
        if self._with_ages:
            summary["team"].update(self._ages[mission].summary(t))
        return summary

    def memory_bytes(self) -> int:
        """Bytes held by the missions' arrays (the state, the blocks of draws ahead and the step's scratch), without
        what all missions share (the power table, a fixed map)."""
        arrays = [v for k, v in vars(self).items() if isinstance(v, np.ndarray) and k not in self._VIEWS]
        return sum(v.nbytes for v in arrays if v.shape[:1] == (self.num_envs,))

    def close(self) -> None:
        """Nothing to release (the PettingZoo env's signature)."""

    # ------------------------------------------------------------------ internals
    def _parse(self, actions: Any, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """The joint actions (B, N, A) as float64, checked and clipped to the box, in ``out`` (default the step's
        action buffer)."""
        want = (self.num_envs, len(self.possible_agents)) + self.single_action_space.shape
        try:
            joint = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be an array of shape {want}, got {type(actions).__name__}") from None
        if joint.shape != want:
            raise ValueError(f"actions must have shape {want} (missions, UAVs, action), got {joint.shape}")
        out = self._action if out is None else out
        bad = _clip_actions(joint, self._action_low, self._action_high, out)
        if bad >= 0:
            b, i = divmod(bad, want[1])
            raise ValueError(f"action of mission {b}, {self.possible_agents[i]} is not finite: {joint[b, i]!r}")
        return out

    def _reset_mission(self, b: int, seed: int | None, scenario: Mapping[str, NDArray[np.float64]] | None = None) -> None:
        """Mission b's new episode, drawn from its Generator (the PettingZoo env's order of draws), with the parts ``scenario`` pins
        (:func:`~marl_uav.envs.uav_network.scenario_arrays`)."""
        cfg = self.config
        n = cfg.num_uavs
        if seed is not None:
            self._rngs[b] = np.random.default_rng(seed)
        elif self._rngs[b] is None:
            self._rngs[b] = np.random.default_rng()
        layout_rng, init_rng, self._traffic[b], self._mobility[b] = self._rngs[b].spawn(4)
        positions, rates = self._fixed_map or draw_device_map(cfg, layout_rng)
        self.dev_xy[b] = positions
        self.lam_pps[b] = rates
        self.backlog[b] = init_rng.integers(0, max(cfg.initial_buffer_max_packets, 1), size=cfg.num_devices)
        lo, hi = cfg.start_box_m
        self.pos[b] = init_rng.uniform(lo, hi, size=(n, 2))
        self.alt[b] = cfg.altitude_m
        pinned = {"uav_positions_m": self.pos, "device_positions_m": self.dev_xy, "buffers_packets": self.backlog,
                  "arrival_rates_pps": self.lam_pps, "uav_altitudes_m": self.alt}
        for key, value in (scenario or {}).items():
            pinned[key][b] = value
        np.minimum(self.backlog[b], cfg.buffer_capacity_packets, out=self.backlog[b])
        self.served[b] = False
        rates = self.lam_pps[b]
        if not np.array_equal(self._sampler_lam[b], rates):  # the sampler's tables depend on the rates only
            fixed = self._fixed_map is not None and np.array_equal(rates, self._fixed_map[1])
            self._sampler[b] = self._shared_sampler if fixed else SlotArrivals(rates * cfg.slot_s)
            self._sampler_lam[b] = rates.copy()
        self._block_row[b] = ARRIVAL_BLOCK
        self._move_row[b] = MOVE_BLOCK
        self.t[b] = 0.0
        self.next_move_s[b] = cfg.mobility_interval_s
        self.busy[b] = False
        for key, value in self._hover.items():  # no hover started (UAVNetworkEnv's _NO_HOVER)
            value[b] = -1 if key == "hover_device" else 0
        self.end_s[b] = 0.0
        self.carry_s[b] = 0.0
        self.channel[b] = np.arange(n) % cfg.num_channels
        self.rate_bps[b] = self.charge_uw[b] = 0.0
        self.paid[b] = 0.0
        self.scores[b] = 0.0
        if self._co_channel:
            self._uplinks[b] = Uplinks(partial(self._gain_matrix, b), self._rate_bps, cfg.uplink_power_w)
        self.grounded[b] = False
        self.device[b] = -1
        if self._with_batteries:
            self._batteries[b] = Batteries(cfg) if self._batteries[b] is None else self._batteries[b]
            self._batteries[b].reset(n, self._drawn_j[b])  # they keep each UAV's take-off total in the core's row
        if self._with_ages:
            self._ages[b] = Ages()
            self._ages[b].reset(self.backlog[b], n)
            self._age_integral_s2[b] = 0.0
        self.nrej[b] = 0
        self.target[b] = -1
        self.totals[b] = 0.0
        self.device_bits[b] = 0.0
        self.overflow[b] = 0.0
        self.pairs[b] = 0
        self.team_return[b] = 0.0
        self.cycles[b] = 0
        mask = np.zeros((self.num_envs, n), dtype=bool)
        mask[b] = True
        self._assign(mask)
        self.n_full[b] = np.count_nonzero(self.backlog[b] >= cfg.buffer_capacity_packets)
        self.active[b] = True
        self._stage[b] = _FINISHED  # it starts a step on the next step()
        self._over[b] = 0

    def _before_traffic(self, missions: NDArray[np.int64]) -> None:
        """Before a slot's traffic in ``missions``: a spent block of arrivals is drawn anew, co-channel uplinks run to
        the slot's end, and ages stamp an empty buffer's first packet with the slot's start."""
        cfg = self.config
        for k in missions[self._block_row[missions] == ARRIVAL_BLOCK]:
            self._refill(int(k))
        if self._co_channel:
            for k in missions:
                self._revise(int(k), self._uplinks[k].advance(self.t[k] + cfg.slot_s))
        if self._with_ages:
            for k in missions:
                if self._ages[k].awaiting:
                    self._ages[k].arrived(float(self.t[k]), self._blocks[k, self._block_row[k]])

    def _advance_slot(self, missions: NDArray[np.int64]) -> None:
        """One slot of traffic for ``missions`` (a jump of exactly one slot), then the mobile devices' steps due."""
        cfg = self.config
        self._before_traffic(missions)
        _add_arrivals(missions, self._mf, self._mi, self._blocks, self.backlog, cfg.slot_s, cfg.buffer_capacity_packets)
        self._move_devices(missions)

    def _run_clock(self, missions: NDArray[np.int64], spans: NDArray[np.float64]) -> None:
        """The clocks of ``missions`` run ``spans`` (s, a jump over hovers): a slot's length as a slot of traffic, any
        other by each mission's Poisson draws for it; then the mobile devices' steps due."""
        cfg = self.config
        slot = spans == cfg.slot_s
        if slot.any():
            self._advance_slot(missions[slot])
        drawn = ~slot & (spans > 0)
        if drawn.any():
            some, spans = missions[drawn], spans[drawn]
            means = self.lam_pps[some] * spans[:, None]
            arrivals = np.empty(means.shape)
            for r, k in enumerate(some):
                arrivals[r] = self._traffic[k].poisson(means[r])
                if self._with_ages and self._ages[k].awaiting:
                    self._ages[k].arrived(float(self.t[k]), arrivals[r])
                if self._co_channel:
                    self._revise(int(k), self._uplinks[k].advance(self.t[k] + spans[r]))
            _jump_traffic(some, arrivals, spans, self.backlog, self._mf, self._mi, cfg.buffer_capacity_packets)
            self._move_devices(some)

    def _refill(self, b: int) -> None:
        self._sampler[b].draw(self._traffic[b], ARRIVAL_BLOCK, out=self._blocks[b])
        self._block_row[b] = 0

    def _move_devices(self, missions: NDArray[np.int64]) -> None:
        """The mobile devices of ``missions`` take the steps due by their clocks; targets follow their devices."""
        while _move(missions, self._uf, self._ui, self._ub, self._mf, self.dev_xy, self._moves, self._move_row,
                    self._spent, self._slot_consts):
            self._draw_moves(np.flatnonzero(self._spent))

    def _draw_moves(self, missions: NDArray[np.int64]) -> None:
        """The next block of the mobile devices' steps of each of ``missions``."""
        cfg = self.config
        for k in missions:
            self._moves[k] = draw_steps_m(self._mobility[k], MOVE_BLOCK, cfg.mobile_devices,
                                          step_x_m=cfg.mobility_step_x_m, step_y_m=cfg.mobility_step_y_m)
            self._move_row[k] = 0

    def _locate(self, missions: NDArray[np.int64]) -> None:
        """Each UAV's target position; a grounded UAV sees its own as its target's."""
        _locate(missions, self._uf, self._ui, self._ub, self.dev_xy)

    def _start_hovers(self, arrived: NDArray[np.bool_], action: NDArray[np.float64]) -> None:
        """The hovers of every arrived UAV of every mission start at once: each uploads its target's buffer, charges the
        devices within D_eh, completes its reward row, its info and the totals. The kernels find the links and book
        the hovers; the channel, rate and harvesting formulas run here, through marl_uav.physics."""
        cfg = self.config
        hb, hi = np.nonzero(arrived)  # mission by mission, UAVs in agent order (as the env lists them)
        if self._nearest:
            self._tour_served(hb, hi)
        k = len(hi)
        targets = self.target[hb, hi]
        cap = cfg.buffer_capacity_packets
        bits = data_bits(buffer_packets(self.backlog[hb, targets], cap), cap, cfg.full_buffer_bits)
        dist = np.empty(k * (cfg.num_devices + 1))
        link_hover = np.empty(k * cfg.num_devices, dtype=np.int64)
        link_device = np.empty(k * cfg.num_devices, dtype=np.int64)
        m = _hover_links(hb, hi, self._uf, self._ui, self.dev_xy, cfg.eh_radius_m ** 2, cfg.altitude_m ** 2,
                         self._three_d, dist, link_hover, link_device)
        # The altitude in each link's elevation: each UAV's own in 3-D, else the config's constant.
        h = self.alt[hb, hi][np.concatenate((np.arange(k), link_hover[:m]))] if self._three_d else cfg.altitude_m
        if self._channel_scores is not None:
            self.channel[hb, hi] = np.argmax(action[hb, hi, self._channel_scores], axis=1)
        gain = self._gain(dist[:k + m], altitude_m=h)
        if self._co_channel:  # rated against the uplinks in progress on the same channel, mission by mission
            rate = np.empty(k)
            for b in np.unique(hb):
                mine = np.flatnonzero(hb == b)
                who = hi[mine].tolist()
                moves = self._uplinks[b].start(float(self.t[b]), who, targets[mine].tolist(),
                                               self.channel[b, who].tolist(), bits[mine].tolist())
                self._revise(int(b), {u: v for u, v in moves.items() if u not in who})
                rate[mine] = [self._uplinks[b].active[i].rate_bps for i in who]
        else:
            rate = self._rate_bps(gain[:k])
        p_h_uw = 1e6 * self._harvest_w(received_power_w(gain[k:], cfg.downlink_power_w))
        _hover_book(hb, hi, self._uf, self._ui, self._ub, self._mf, self._mi, self.backlog, self.device_bits,
                    self.totals, self._rows, bits, rate, p_h_uw, link_hover, m, cfg.bandwidth_hz, self._p_hov_w,
                    cfg.slot_s, cfg.include_hover_energy, cfg.aux_hover_bonus, cap)
        if self._with_ages:
            for b in np.unique(hb):
                mine = hb == b
                self._ages[b].emptied(hi[mine].tolist(), targets[mine].tolist(), float(self.t[b]))
        if self.record_hovers:  # what started, for the PettingZoo face's started_hovers
            ends = np.searchsorted(link_hover[:m], np.arange(1, k + 1))  # the links are listed hover by hover
            charged = [link_device[start:end] for start, end in zip([0, *ends[:-1].tolist()], ends.tolist())]
            for a, (b, i) in enumerate(zip(hb.tolist(), hi.tolist())):
                self.hover_log[b, i] = HoverStart(int(targets[a]), float(rate[a]), float(self._uf[b, i, _HDUR]),
                                                  charged[a], int(self.channel[b, i]))

    def _gain_matrix(self, b: int, uavs: list[int], devices: list[int]) -> NDArray[np.float64]:
        """Mission b's [a, c]: gain from device ``devices[c]`` to UAV ``uavs[a]`` at the current positions (3-D
        distance)."""
        cfg = self.config
        if self._three_d:
            h = self.alt[b, uavs]
            h2, h = (h * h)[:, None], h[:, None]
        else:
            h2, h = cfg.altitude_m ** 2, cfg.altitude_m
        gap = self.dev_xy[b, devices][None, :, :] - self.pos[b, uavs][:, None, :]
        return self._gain(np.sqrt((gap * gap).sum(axis=2) + h2), altitude_m=h)

    def _revise(self, b: int, moves: Mapping[int, tuple[Uplink, float]]) -> None:
        """Co-channel: mission b's hovers whose end moved as other uplinks on their channel started or ended: their
        charging lasts the new duration; their mean rate is Q / duration."""
        cfg = self.config
        for i, (uplink, old) in moves.items():
            new, q, began = uplink.end_s, uplink.bits, uplink.start_s
            self.end_s[b, i] = new
            self.totals[b, i, _F["harvested_energy_uj"]] += self.charge_uw[b, i] * (new - old)
            if q != 0.0:  # an empty buffer's hover has no rate to revise
                change = q / (new - began) - q / (old - began)
                self.totals[b, i, _F["rate_sum_bps"]] += change
                self.totals[b, i, _F["sum_rate"]] += change / cfg.bandwidth_hz

    def _tour_served(self, missions: NDArray[np.int64], uavs: NDArray[np.int64]) -> None:
        """'nearest': the devices whose hovers start are served in the round; a round complete starts the next one
        with the devices the UAVs target."""
        self.served[missions, self.target[missions, uavs]] = True
        for b in np.unique(missions):
            if self.served[b].all():
                self.served[b] = False
                held = self.target[b][self.target[b] >= 0]
                self.served[b, held] = True

    def _assign(self, freed: NDArray[np.bool_], missions: NDArray[np.int64] | None = None) -> None:
        """Give the ``freed`` (B, N) UAVs (of ``missions``, or of all) untargeted devices by the association's rule, in
        agent order within each mission (the kernel's ``_assign_mission``: 'priority', 'nearest', 'learned' before its first
        choice)."""
        if missions is None:
            missions = np.flatnonzero(freed.any(axis=1))
        if len(missions):
            _assign(missions, freed, self._uf, self._ui, self._ub, self.backlog, self.lam_pps, self.dev_xy,
                    self.served, self._rule, self.config.buffer_capacity_packets)

    def _release(self, missions: NDArray[np.int64], *, jump: bool = False) -> NDArray[np.bool_]:
        """The releases of ``missions`` in step 5 (with the carry of 'exact' release), or after a ``jump``; a UAV on a
        base takes off full, and an upload that ended updates its device's age. Returns
        who was freed (the step's buffer, valid in ``missions``' rows)."""
        released = self._released
        exact = -1 if jump else int(self._exact)
        _releases(missions, self._uf, self._ub, self._mf, released, exact, self._p_hov_w, self.totals)
        if self._with_batteries or self._with_ages:
            for b, i in ((b, i) for b in missions for i in np.flatnonzero(released[b])):
                batteries = self._batteries[b]
                if batteries is not None and batteries.landed[i]:
                    batteries.takeoff(int(i), self._views[b])
                    self.grounded[b, i] = False
                elif self._ages[b] is not None:
                    self._ages[b].uploaded(int(i), float(self.end_s[b, i]))
        return released

    def _land_and_lose(self, b: int) -> None:
        """Batteries, step 5 of mission b: its landing UAVs go down on their bases, then those whose battery is empty
        at the slot's end are lost (kept in ``_lost_now``)."""
        batteries, t = self._batteries[b], float(self.t[b])
        landing = np.flatnonzero(self._landing[b]).tolist()
        for i in landing:
            self._ground(b, i, t + batteries.landing(i, t, self._views[b]))
            self.grounded[b, i] = True
        self._drop_targets(b, landing)
        self._lose(b, batteries.emptied(self._views[b], t))

    def _ground(self, b: int, i: int, until_s: float) -> None:
        """Mission b's UAV i is on the ground until ``until_s`` (inf: lost): busy, uploading and
        charging nothing; an uplink it had in progress stops (co-channel: its channel is re-rated)."""
        self.busy[b, i] = True
        self.end_s[b, i] = until_s
        self.rate_bps[b, i] = self.charge_uw[b, i] = 0.0
        if self._co_channel:
            self._revise(b, self._uplinks[b].drop(i, float(self.t[b])))

    def _drop_targets(self, b: int, uavs: list[int]) -> None:
        """Mission b's ``uavs`` are grounded: they give up their targets."""
        if uavs:
            self.target[b, uavs] = -1
            self._locate(np.array([b]))

    def _lose(self, b: int, lost: list[int]) -> None:
        """Mission b's ``lost`` UAVs stop for good and give up their targets; a hover in progress is cut short: what
        it had not sent or charged yet is taken off what it collected."""
        t = float(self.t[b])
        for i in lost:
            if self.busy[b, i]:
                bits, uj = self._ahead(b, i, t)
                self.totals[b, i, _F["data_bits"]] -= bits
                self.device_bits[b, self.device[b, i]] -= bits
                self.totals[b, i, _F["harvested_energy_uj"]] -= uj
                if self._ages[b] is not None:
                    self._ages[b].uploading[i] = -1
            self._ground(b, i, np.inf)
            self.grounded[b, i] = True
            self._lost_now[b, i] = True
        self._drop_targets(b, lost)

    def _ahead(self, b: int, i: int, t_s: float) -> tuple[float, float]:
        """Of mission b's UAV i's hover, the bits still to upload and the uJ still to harvest after ``t_s``."""
        left_s = float(self.end_s[b, i]) - t_s
        if left_s <= 0.0 or left_s == np.inf:
            return 0.0, 0.0
        if self._co_channel:
            uplink = self._uplinks[b].active.get(i)
            bits = 0.0 if uplink is None else max(uplink.bits_left - uplink.rate_bps * (t_s - uplink.since_s), 0.0)
        else:
            bits = self.rate_bps[b, i] * left_s
        return bits, self.charge_uw[b, i] * left_s

    def _jump_once(self, missions: NDArray[np.int64]) -> NDArray[np.float64]:
        """Step 6 without batteries for ``missions``, whose UAVs are all busy: the clock jumps to each one's earliest
        hover end, which frees that UAV at once (one jump each: :meth:`_jump`'s first round, over the missions at
        once). Returns each jump's N_d in slots (N_d t / dt)."""
        cfg = self.config
        jump = np.empty(len(missions))
        _jump_begin(missions, self._uf, self._mf, self.totals, jump, self._p_hov_w)
        self._run_clock(missions, jump)
        self._assign(self._release(missions, jump=True), missions)
        return self.n_full[missions] * jump / cfg.slot_s

    def _jump(self, b: int) -> float:
        """Step 6 with batteries for mission b, whose UAVs are all busy: the clock jumps to the earliest hover end, which
        frees that UAV at once; it stops where a hovering UAV's battery empties (lost there) and goes on, and with
        every UAV grounded it runs to the end of the earliest charge or of the mission. Returns the jumps' N_d in
        slots (N_d t / dt)."""
        cfg = self.config
        batteries = self._batteries[b]
        one = np.array([b])
        jumped_full = 0.0
        while self.busy[b].all():
            first_end = float(self.end_s[b].min())
            until = first_end if first_end != np.inf else cfg.mission_s
            t = float(self.t[b])
            until = min(until, t + batteries.hover_left_s(self._views[b], t, self._p_hov_w))
            jump = until - t
            for i in range(cfg.num_uavs):
                if not self.grounded[b, i]:
                    self.totals[b, i, _HOVER_S] += jump
                    self.totals[b, i, _HOVER_J] += self._p_hov_w * jump
            self._run_clock(one, np.array([jump]))
            self._assign(self._release(one, jump=True), one)
            jumped_full += self.n_full[b] * jump / cfg.slot_s
            self._lose(b, batteries.emptied(self._views[b], float(self.t[b])))
            if self.t[b] >= cfg.mission_s - _EPS_S:
                break
        return jumped_full

    def _extra_r3(self, rest: NDArray[np.bool_]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """What this step adds to each UAV's r[3] beyond its objective's terms:
        ``-lost_uav_penalty`` for each UAV lost on it, and the age price's share; and the missions it is added in
        (those with a loss, or all with an age price)."""
        cfg = self.config
        lost = self._lost_now & rest[:, None]
        where = lost.any(axis=1)
        if not (where.any() or cfg.age_price):
            return self._no_extra, where
        extra = np.zeros(self.busy.shape)
        extra[lost] -= cfg.lost_uav_penalty
        if cfg.age_price:
            where = rest.copy()
            for k in np.flatnonzero(rest):
                integral = self._ages[k].integral_s2(float(self.t[k]))
                share = cfg.age_price * (integral - self._age_integral_s2[k]) / cfg.num_devices / cfg.num_uavs
                self._age_integral_s2[k] = integral
                extra[k] = extra[k] - share
        return extra, where

    def _observe(self, missions: NDArray[np.int64]) -> None:
        """The observations of freshly reset ``missions`` (zero reward rows)."""
        self._rows[missions] = 0.0
        _observe(missions, self._uf, self._ui, self._ub, self._mi, self._obs, self._vectors, self._rows,
                 self._slot_consts)
        self._observe_apart(missions)

    def _observe_apart(self, missions: NDArray[np.int64]) -> None:
        """The observations' parts the kernels leave out: the candidates ('learned' association) and the batteries."""
        cfg = self.config
        if self._learned and len(missions):
            self._candidates(missions)
        if self._with_batteries:  # [level / capacity, offset to the nearest base / (X, Y)] (batteries.py)
            area = (cfg.area_width_m, cfg.area_height_m)
            for k in missions:
                self._obs[k, :, self._battery_part] = self._batteries[k].columns(
                    self.pos[k].tolist(), area, self._views[k], float(self.t[k]))

    def _candidates(self, missions: NDArray[np.int64]) -> None:
        """'learned': each UAV's K nearest devices (horizontally, nearest first; numpy's distances and sort, whose
        order the scalar rule's ties followed), kept for the next step's choice, and their features in its
        observation (the kernel's ``_write_candidates``)."""
        cfg, k = self.config, self._k
        xy = self.pos[missions]
        device_z = self.dev_xy[missions].view(np.complex128)[..., 0]  # (M, J): x + iy
        distance_m = np.abs(device_z[:, None, :] - xy.view(np.complex128))  # (M, N, J)
        if cfg.num_devices <= 512:
            near = distance_m.argsort(axis=2)[..., :k]
        else:  # a partial sort, then the K in order
            near = np.argpartition(distance_m, k - 1, axis=2)[..., :k]
            near = np.take_along_axis(near, np.take_along_axis(distance_m, near, 2).argsort(axis=2), 2)
        _write_candidates(missions, np.ascontiguousarray(near), self._uf, self._ui, self.dev_xy, self.backlog,
                          self.lam_pps, self._max_rate_pps, cfg.buffer_capacity_packets, cfg.area_width_m,
                          cfg.area_height_m, self._obs, self._candidates_part.start, self.candidates)

    def _choice(self, free: NDArray[np.bool_], action: NDArray[np.float64], *, apply: bool) -> NDArray[np.int64]:
        """'learned': the targets the actions' scores choose for the ``free`` (B, N) UAVs (the kernel's
        ``_choose_targets``); with ``apply`` they are taken, so that a target is only committed to when the UAV
        arrives and hovers. Returns the (B, N) targets chosen (the others' as they are)."""
        chosen = np.empty(self.target.shape, dtype=np.int64)
        part = self._target_scores
        _choose_targets(np.flatnonzero(free.any(axis=1)), free, action, part.start, part.stop, self.candidates,
                        self.scores, self._uf, self._ui, self.dev_xy, chosen, np.zeros(self.config.num_devices, bool),
                        apply)
        return chosen

    def _infos(self, episodes: dict[int, dict], vectors: NDArray[np.float32] | None = None) -> dict[str, Any]:
        n = self.config.num_uavs
        persistent = {}
        if self._with_batteries:
            persistent = {"battery_fraction": self._obs[:, :, self._battery_part.start].astype(np.float64),
                          "landed": np.array([m.landed for m in self._batteries]),
                          "lost": np.array([m.lost for m in self._batteries])}
        return {
            **persistent,
            "reward_vector": np.zeros((self.num_envs, n, 4), np.float32) if vectors is None else vectors,
            "target": self.target.copy(), "busy": self.busy.copy(),
            **{key: value.copy() for key, value in self._hover.items()},
            "episode": episodes,
        }
