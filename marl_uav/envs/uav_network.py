"""N-UAV wireless-powered IoT data collection as a PettingZoo ``ParallelEnv``.

UAVNetworkEnv
=============

``N`` rotary-wing UAVs fly over ``J`` IoT devices at a fixed altitude (or in 3-D, as an option). Each device fills a
buffer with Poisson traffic. Each UAV has a *target* device; when it ends a slot within ``D_dc``
of it, it hovers until the target's buffer is uploaded (hover time ``Q_j / R``), and during the
hover it charges every other device within ``D_eh`` with RF power (non-linear harvesting). The
UAVs trade collected data and harvested energy against their own propulsion energy. With
``num_uavs = 1`` and the default config this is exactly the MDP of the thesis (SPEC section 2);
SPEC section 3 says how it generalises. The physics lives in :mod:`marl_uav.physics`; the step runs in the array
core, :mod:`marl_uav.envs.batched`, of which this env is the one-mission face.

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

Reward (``objective``; ``_pay_mission`` in :mod:`marl_uav.envs.batched`)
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
from typing import Any, Mapping, Sequence

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from marl_uav.config import EnvConfig, resolve_env_config
from marl_uav.envs.batched import BatchedUAVNetwork, HoverStart, scenario_arrays
from marl_uav.envs.layouts import REJECTED_MOVES_SCALE, action_layout, observation_layout
from marl_uav.metrics import EpisodeStats
from marl_uav.physics import buffer_packets
from marl_uav.viz.raster import draw_frame
from marl_uav.viz.scene import Scene, rate_classes

#: The info of a UAV whose hover did not start on this step (every key is there on every step).
_NO_HOVER = {"hover_device": -1, "hover_rate_bps": 0.0, "hover_duration_s": 0.0, "hover_charged_devices": 0}


def _check_seed(seed: Any) -> None:
    """A reset's seed is an integer >= 0 (numpy's SeedSequence takes no other); anything else is refused here,
    naming the seed, instead of deep in numpy."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"reset(seed={seed!r}): the seed must be an integer >= 0 or None, not {type(seed).__name__}")
    if seed < 0:
        raise ValueError(f"reset(seed={seed!r}): the seed must be an integer >= 0 or None")


class UAVNetworkEnv(ParallelEnv):
    """N UAVs collecting data from and charging IoT devices; the module docstring is the manual.

    The mission runs in the array core, :class:`~marl_uav.envs.batched.BatchedUAVNetwork`, of which this env is the
    one-mission face: it checks the agents' actions, steps the core and hands its arrays out as PettingZoo's dicts,
    so the env and the batched env are the same code.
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
        self._core = core = BatchedUAVNetwork(cfg, 1)
        core.record_hovers = True
        self.possible_agents = list(core.possible_agents)
        self.agents: list[str] = []
        self._agent_set = frozenset(self.possible_agents)
        self.action_layout = action_layout(cfg)
        self.observation_layout = observation_layout(cfg)
        self._action_dim = max(part.stop for part in self.action_layout.values())
        self._action_low = core.single_action_space.low.astype(np.float64)
        self.observation_spaces = {a: core.single_observation_space for a in self.possible_agents}
        self.action_spaces = {a: core.single_action_space for a in self.possible_agents}
        self.reward_spaces = {a: spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32) for a in self.possible_agents}
        self.state_space = core.state_space
        self._learned_targets = cfg.association == "learned"
        self._has_reset = False  # a reset has completed (one that raised on a bad option has not)
        self._started_hovers: dict[str, HoverStart] = {}
        self._viewer = None  # render_mode="human": the Rerun viewer, opened on the first reset
        self._mission = np.array([0])

    # ------------------------------------------------------------------ PettingZoo API
    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[self._check_agent(agent)]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[self._check_agent(agent)]

    def reward_space(self, agent: str) -> spaces.Box:
        """Space of the reward vector ``[r_dc, r_eh, r_ec, r_aux]`` (MOMAland convention)."""
        return self.reward_spaces[self._check_agent(agent)]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        self._has_reset = False
        if seed is not None:
            _check_seed(seed)
        scenario = scenario_arrays(self.config, options) if options else None
        core = self._core
        core._restart(self._mission, [seed], scenario)
        self._started_hovers = {}
        self.agents = list(self.possible_agents)
        self._has_reset = True
        obs = dict(zip(self.agents, core._obs[0].copy()))
        vectors = core._vectors[0].copy()
        infos = {a: {"reward_vector": vectors[i], "target": t, "busy": False, **_NO_HOVER}
                 for i, (a, t) in enumerate(zip(self.agents, core.target[0].tolist()))}
        if core._with_batteries:
            self._battery_infos(infos)
        if self.render_mode == "human":
            self._show(infos, reset=True)
        return obs, infos

    def step(self, actions: Mapping[str, Any]):
        if not self.agents:
            if not self._has_reset:
                raise ValueError("step() called before reset() (or after a reset that failed); call reset() first")
            raise ValueError("step() called after the episode ended (all agents truncated); call reset() first")
        core = self._core
        core._action[0] = self._parse_actions(actions)
        over, episodes = core._step(core._action)
        agents = self.agents
        obs = dict(zip(agents, core._obs[0].copy()))
        vectors = core._vectors[0]
        rewards = dict(zip(agents, vectors.copy() if self.vector_reward else core._scalars[0].tolist()))
        copies = vectors.copy()
        hover = core._hover
        infos = {}
        for i, (a, target, busy, device, rate, duration, charged) in enumerate(zip(
                agents, core.target[0].tolist(), core.busy[0].tolist(), hover["hover_device"][0].tolist(),
                hover["hover_rate_bps"][0].tolist(), hover["hover_duration_s"][0].tolist(),
                hover["hover_charged_devices"][0].tolist())):
            infos[a] = {"reward_vector": copies[i], "target": target, "busy": busy, "hover_device": device,
                        "hover_rate_bps": rate, "hover_duration_s": duration, "hover_charged_devices": charged}
        if core._with_batteries:
            self._battery_infos(infos)
        log = core.hover_log
        self._started_hovers = {agents[i]: h for (_, i), h in log.items()} if log else {}
        ended = bool(over[0])
        terminations = dict.fromkeys(agents, False)
        truncations = dict.fromkeys(agents, ended)
        if ended:
            self.agents = []
            if self.episode_info:
                summary = episodes[0]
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
        return self._core.episode_summary(0)

    def state(self) -> NDArray[np.float32]:
        cfg, core = self.config, self._core
        area = np.array([cfg.area_width_m, cfg.area_height_m])
        per_uav = np.concatenate(
            [
                core.pos[0] / area,
                core.target_xy[0] / area,
                core.busy[0].astype(np.float64)[:, None],
                core.nrej[0].astype(np.float64)[:, None] / REJECTED_MOVES_SCALE,
                *([core.alt[0][:, None] / cfg.altitude_max_m] if cfg.flight == "3d" else []),
                *([np.array(self._battery_columns())] if core._with_batteries else []),
            ],
            axis=1,
        )
        return np.concatenate(
            [
                per_uav.ravel(),
                [int(core.n_full[0]) / cfg.num_devices],
                buffer_packets(core.backlog[0], cfg.buffer_capacity_packets) / cfg.buffer_capacity_packets,
                [min(float(core.t[0]) / cfg.mission_s, 1.0)],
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
        stats = self.stats
        batteries = self._core._with_batteries
        return Scene(
            area_m=(cfg.area_width_m, cfg.area_height_m), mission_time_s=self.mission_time_s,
            device_xy_m=self.device_positions_m, buffer_fill=self.buffers_packets / cfg.buffer_capacity_packets,
            rate_class=rate_classes(self.arrival_rates_pps, cfg.arrival_rates_pps), mobile=mobile,
            uav_xy_m=self.uav_positions_m, altitude_m=self.uav_altitudes_m, target=self.targets, busy=self.busy,
            hover_end_s=self.hover_end_s, channel=self.uplink_channels, started_hovers=self.started_hovers,
            uav_totals={k: np.array(v) for k, v in stats.per_uav.items()}, overflow=stats.overflow,
            ended=not self.agents, dc_radius_m=cfg.dc_radius_m, eh_radius_m=cfg.eh_radius_m,
            candidates=self.candidates if self._learned_targets else None,
            candidate_scores=self.candidate_scores if self._learned_targets else None,
            **(dict(bases_m=self.base_positions_m, battery_fraction=self.battery_fractions, landed=self.landed,
                    lost=self.lost, base_radius_m=cfg.base_radius_m) if batteries else {}),
            device_age_s=self.device_ages()["age_s"] if cfg.ages else None,
        )

    def chosen_targets(self, actions: Mapping[str, Any]) -> NDArray[np.int64]:
        """(N,) the target device each UAV flies this step's move to, were ``actions`` stepped now: under
        association 'learned' the candidate the scores choose (another UAV's target passed over), else its
        current target. It changes nothing; what shapes a move (a wrapper) reads it instead of guessing."""
        if not self.agents:
            raise ValueError("chosen_targets() needs an episode in progress: call reset() first")
        if not self._learned_targets:
            return self.targets
        return self._core.chosen_targets(np.array([self._parse_actions(actions)], dtype=np.float64))[0]

    @property
    def stats(self) -> EpisodeStats:
        """The episode's running totals (:class:`~marl_uav.metrics.EpisodeStats`, a copy)."""
        return self._core.stats(0)

    @property
    def reward_weights(self) -> tuple[float, float, float, float]:
        """The weights w of the scalar reward ``w . r``: ``weights`` (objective 'paper') or ``data_weights``."""
        return self._core.reward_weights

    @property
    def mission_time_s(self) -> float:
        """Mission clock t in seconds."""
        return float(self._core.t[0])

    @property
    def core(self) -> BatchedUAVNetwork:
        """The array core (one mission, B = 1) this env is the face of: what a planner that reads the state of
        many missions at once (:class:`~marl_uav.baselines.AssignmentPolicy`) reads here too."""
        return self._core

    @property
    def uav_positions_m(self) -> NDArray[np.float64]:
        """(N, 2) horizontal UAV positions."""
        return self._core.pos[0].copy()

    @property
    def uav_altitudes_m(self) -> NDArray[np.float64]:
        """(N,) UAV altitudes (all ``altitude_m`` in 2-D flight)."""
        return self._core.alt[0].copy()

    @property
    def uplink_channels(self) -> NDArray[np.int64]:
        """(N,) channel of each UAV's current (or last) uplink."""
        return self._core.channel[0].copy()

    @property
    def candidates(self) -> NDArray[np.int64]:
        """(N, K) 'learned' association: the devices each UAV observed as candidates, nearest first."""
        if not self._learned_targets:
            raise AttributeError("candidates exist only with association 'learned'")
        return self._core.candidates[0].copy()

    @property
    def candidate_scores(self) -> NDArray[np.float64]:
        """(N, K) 'learned' association: the scores each UAV last gave its candidates (when it was last free)."""
        if not self._learned_targets:
            raise AttributeError("candidate scores exist only with association 'learned'")
        return self._core.scores[0].copy()

    @property
    def battery_fractions(self) -> NDArray[np.float64]:
        """(N,) each UAV's battery level as a fraction of ``battery_j`` (all 1 without batteries)."""
        core = self._core
        if not core._with_batteries:
            return np.ones(self.config.num_uavs)
        batteries = core._batteries[0]
        return np.array(batteries.levels_j(core._views[0], self.mission_time_s)) / batteries.capacity_j

    @property
    def base_positions_m(self) -> NDArray[np.float64]:
        """(B, 2) the charging bases (none without batteries)."""
        return self._core._bases_m.copy()

    @property
    def landed(self) -> NDArray[np.bool_]:
        """(N,) whether each UAV is on a base, charging (False without batteries)."""
        core = self._core
        return np.array(core._batteries[0].landed if core._with_batteries else [False] * self.config.num_uavs)

    @property
    def lost(self) -> NDArray[np.bool_]:
        """(N,) whether each UAV is lost (its battery emptied while not on a base; False without batteries)."""
        core = self._core
        return np.array(core._batteries[0].lost if core._with_batteries else [False] * self.config.num_uavs)

    def device_ages(self) -> dict[str, NDArray[np.float64]]:
        """With ``ages``: per device (J,), its age of information now, its time-average and peak so far, and the
        same of its buffer age, in s (:mod:`marl_uav.envs.ages`)."""
        if not self.config.ages:
            raise AttributeError("device ages exist only with ages: true")
        return self._core._ages[0].per_device(self.mission_time_s)

    @property
    def device_positions_m(self) -> NDArray[np.float64]:
        """(J, 2) device positions."""
        return self._core.dev_xy[0].copy()

    @property
    def buffers_packets(self) -> NDArray[np.float64]:
        """(J,) buffer contents L_j."""
        return buffer_packets(self._core.backlog[0], self.config.buffer_capacity_packets)

    @property
    def arrival_rates_pps(self) -> NDArray[np.float64]:
        """(J,) Poisson rates lambda_j."""
        return self._core.lam_pps[0].copy()

    @property
    def mobile_devices(self) -> NDArray[np.int64]:
        """Indices of the devices that move: the first ``mobile_devices`` of them (see draw_device_map)."""
        return np.arange(self.config.mobile_devices)

    @property
    def targets(self) -> NDArray[np.int64]:
        """(N,) target device of each UAV."""
        return self._core.target[0].copy()

    @property
    def busy(self) -> NDArray[np.bool_]:
        """(N,) whether each UAV is hovering (and will ignore its next action)."""
        return self._core.busy[0].copy()

    @property
    def started_hovers(self) -> dict[str, HoverStart]:
        """The hovers that started on the last step, by agent (empty after ``reset``)."""
        return dict(self._started_hovers)

    @property
    def hover_end_s(self) -> NDArray[np.float64]:
        """(N,) mission time at which each busy UAV's upload ends (stale for free UAVs)."""
        return self._core.end_s[0].copy()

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

    def _battery_columns(self) -> list[list[float]]:
        """Each UAV's battery level as a fraction of its capacity and its offset to the nearest base, as fractions
        of (X, Y): the state's battery part (batteries.py)."""
        cfg, core = self.config, self._core
        return core._batteries[0].columns(core.pos[0].tolist(), (cfg.area_width_m, cfg.area_height_m), core._views[0],
                                          self.mission_time_s)

    def _battery_infos(self, infos: dict[str, dict[str, Any]]) -> None:
        """Add each UAV's battery fraction (the observations' battery part, float32) and whether it is landed or
        lost to its info."""
        core = self._core
        batteries = core._batteries[0]
        fractions = core._obs[0, :, core._battery_part.start].tolist()
        for agent, fraction, landed, lost in zip(self.possible_agents, fractions, batteries.landed, batteries.lost):
            info = infos[agent]
            info["battery_fraction"] = fraction
            info["landed"] = landed
            info["lost"] = lost


def parallel_env(config: EnvConfig | Mapping[str, Any] | str | None = None, **kwargs: Any) -> UAVNetworkEnv:
    """The env as a PettingZoo ``ParallelEnv`` (PettingZoo's constructor convention); arguments as
    :class:`UAVNetworkEnv`'s."""
    return UAVNetworkEnv(config, **kwargs)


def env(config: EnvConfig | Mapping[str, Any] | str | None = None, **kwargs: Any) -> AECEnv:
    """The env as a PettingZoo ``AECEnv``: agents act in turn, ``uav_0`` first, and a step of the
    parallel env runs once every agent has acted."""
    return parallel_to_aec(UAVNetworkEnv(config, **kwargs))
