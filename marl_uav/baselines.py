"""Baseline policies of Yu et al.'s evaluation (SPEC section 5) and a small evaluator.

- :class:`StraightLinePolicy` flies straight at the target at a fixed speed and stops on it
  instead of overshooting: **P_Vmax** (V_max), **P_V_ME** (max-endurance speed) and **V_MR**
  (max-range speed). It reads only each agent's observation, so it works for any N.
  With the env's options it holds its altitude, scores its candidates by their upload priority
  ('learned' association: it flies at the best untargeted one) and uses channel i mod C.
- :class:`AssignmentPolicy` ('learned' association) is a centralised planner: on every step it assigns
  all free UAVs at once to candidate devices by a minimum-cost assignment
  (``scipy.optimize.linear_sum_assignment``) on the upload priority each earns per second, and flies each
  straight at its device. :class:`DataGreedyPolicy` is the same matching on the bits each can expect to upload
  per second of its time, flight included.
- :class:`ReturnHome` adds the return rule to any of them on an env with batteries: a UAV flies to its nearest
  base once the energy to reach it meets what its battery holds, lands, and resumes once recharged.
- :class:`RandomPolicy` samples uniformly from the action box.
- :func:`speed_sweep` runs the straight line at many cruise speeds and keeps each speed's summed
  reward vector, so its return under any weights follows without running it again.

``python -m marl_uav.evaluate --baseline vmax --episodes 3`` runs a baseline and prints the SPEC
section 4 metrics (mean and standard deviation over episodes) beside the reference figures.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Protocol, Sequence

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from marl_uav.config import ConfigError, EnvConfig
from marl_uav.envs import (
    BatchedMoves, BatchedUAVNetwork, UAVNetworkEnv, action_bounds, action_layout, observation_layout,
)
from marl_uav.envs.choices import bits_a_second, overhead_rate_bps
from marl_uav.metrics import mean_std
from marl_uav.envs.batteries import RETURN_MARGIN_S, WayHome
from marl_uav.physics import buffer_packets, max_endurance_speed_mps, max_range_speed_mps

Policy = Callable[[Mapping[str, NDArray[np.float32]]], dict[str, NDArray[np.float64]]]
BASELINES = ("vmax", "vme", "vmr", "random", "assign", "greedy")
_STOP_SHORT_M = 1e-3


class EpisodeObserver(Protocol):
    """Something that watches episodes without changing them (the Rerun logger is one)."""

    def reset(self, env: UAVNetworkEnv, infos: dict[str, dict[str, Any]], episode: int) -> None: ...

    def step(self, env: UAVNetworkEnv, infos: dict[str, dict[str, Any]]) -> None: ...


def baseline_speed_mps(name: str, config: EnvConfig) -> float:
    """Cruise speed of the straight-line baseline ``name`` ('vmax', 'vme' or 'vmr')."""
    if name == "vmax":
        return config.max_speed_mps
    if name == "vme":
        return max_endurance_speed_mps(config.max_speed_mps, **config.rotor_kwargs())
    if name == "vmr":
        return max_range_speed_mps(config.max_speed_mps, **config.rotor_kwargs())
    raise ValueError(f"unknown straight-line baseline {name!r}; choose from 'vmax', 'vme', 'vmr'")


class StraightLinePolicy:
    """Fly at ``speed_mps`` straight at the target; the last slot is shortened to stop on it.

    It reads only each agent's observation. With 'learned' association its target is the candidate of
    highest upload priority lambda L / L_max that no other UAV targets (the paper's rule among the K nearest),
    which it scores highest; in 3-D it holds its altitude; with learned channels it scores channel i mod C.
    Called with the PettingZoo env's observation dict it returns the action dict; :meth:`act` does the same for the
    arrays (B, N, D) of :class:`~marl_uav.envs.BatchedUAVNetwork`'s B missions, one speed for all or ``speed_mps``
    a sequence of one per mission (the speed sweep's), with the same numbers to the last bit.
    """

    def __init__(self, speed_mps: float | Sequence[float], config: EnvConfig) -> None:
        speeds = np.atleast_1d(np.asarray(speed_mps, dtype=np.float64))
        bad = speeds[~((speeds > 0) & (speeds <= config.max_speed_mps))]
        if speeds.ndim != 1 or not len(speeds) or len(bad):
            raise ValueError(f"speed_mps = {speed_mps}: each speed must be in (0, {config.max_speed_mps}]")
        self._speeds_mps = speeds
        self._config = config
        self._actions = action_layout(config)
        self._dim = max(part.stop for part in self._actions.values())
        self._candidates = observation_layout(config).get("candidates", slice(0, 0))

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        agents = list(observations)
        obs = np.stack([observations[a] for a in agents])[None]
        uavs = np.array([int(a.rsplit("_", 1)[1]) for a in agents])
        return dict(zip(agents, self.act(obs, uavs)[0]))

    def act(self, obs: NDArray[np.float32], uavs: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """Actions (B, N, A) for observations (B, N, D); ``uavs`` (N,) the UAVs' numbers (for the channel i mod C;
        default 0 .. N-1)."""
        cfg = self._config
        b, n = obs.shape[:2]
        speeds = self._speeds_mps
        if len(speeds) == 1 and b != 1:
            speeds = np.full(b, speeds[0])
        if len(speeds) != b:
            raise ValueError(f"{len(speeds)} speeds for {b} missions")
        uavs = np.arange(n) if uavs is None else uavs
        out = np.zeros((b, n, self._dim))
        offsets = np.empty((b, n, 2))
        near = np.zeros((b, n), dtype=np.bool_)
        targets = self._actions.get("targets", slice(0, 0))
        channels = self._actions.get("channels", slice(0, 0))
        _straight_lines(obs, speeds, cfg.area_width_m, cfg.area_height_m, cfg.slot_s, cfg.max_speed_mps,
                        self._candidates.start, cfg.candidates_k if targets.stop else 0, targets.start,
                        channels.start, cfg.num_channels if channels.stop else 0, uavs, _STOP_SHORT_M, out, offsets,
                        near)
        for k, i in zip(*np.nonzero(near)):  # within a slot of the target: Python's math.hypot, as _towards has it
            dx, dy = offsets[k, i].tolist()
            out[k, i, :2] = _towards(dx, dy, float(speeds[k]), cfg)
        return out


@numba.njit(cache=True)
def _straight_lines(obs, speeds_mps, width_m, height_m, slot_s, max_speed_mps, cand_start, k, targets_start,
                    channels_start, num_channels, uavs, stop_short_m, out, offsets, near):  # pragma: no cover
    """The straight line's actions into ``out`` (B, N, A) (zeros on entry), each UAV's target offset (m) into
    ``offsets`` (B, N, 2), and ``near`` (B, N) where the UAV is within about a slot's flight of its target, where
    :func:`_towards` must set the speed with Python's ``math.hypot`` (libm's differs from it in the last bit for
    about 0.6 % of arguments; ``atan2`` is libm's in both)."""
    for b in range(obs.shape[0]):
        v = speeds_mps[b]
        reach_m = (v * slot_s + stop_short_m) * (1.0 + 1e-9)
        for i in range(obs.shape[1]):
            dx, dy = np.float64(obs[b, i, 0]) * width_m, np.float64(obs[b, i, 1]) * height_m
            if k:
                best, top = 0, -np.inf
                for c in range(k):
                    at = cand_start + 5 * c
                    priority = -1.0 if obs[b, i, at + 4] > 0 else np.float64(obs[b, i, at + 2]) * np.float64(
                        obs[b, i, at + 3])
                    if priority > top:
                        best, top = c, priority
                    out[b, i, targets_start + c] = -1.0
                out[b, i, targets_start + best] = 1.0
                dx = np.float64(obs[b, i, cand_start + 5 * best]) * width_m
                dy = np.float64(obs[b, i, cand_start + 5 * best + 1]) * height_m
            offsets[b, i, 0], offsets[b, i, 1] = dx, dy
            distance_m = math.hypot(dx, dy)
            near[b, i] = distance_m < reach_m
            out[b, i, 0] = v / max_speed_mps
            out[b, i, 1] = math.atan2(dy, dx) / math.pi
            if num_channels:
                for c in range(num_channels):
                    out[b, i, channels_start + c] = -1.0
                out[b, i, channels_start + uavs[i] % num_channels] = 1.0


def _towards(dx_m: float, dy_m: float, speed_mps: float, config: EnvConfig) -> tuple[float, float]:
    """[speed, yaw] fractions that fly at ``speed_mps`` towards an offset, stopping on it."""
    # Stop a hair short of the target: the float32 observation puts it only to within
    # ~1e-5 m, and overshooting a target on the area's edge would be a rejected move.
    speed = min(speed_mps, max(math.hypot(dx_m, dy_m) - _STOP_SHORT_M, 0.0) / config.slot_s)
    return speed / config.max_speed_mps, math.atan2(dy_m, dx_m) / math.pi


class AssignmentPolicy:
    """Centralised assignment ('learned' association): all free UAVs matched to candidate devices at once.

    On every step the free UAVs and the devices in their candidate lists that no hovering UAV holds form a
    matrix of what each pair earns per second of UAV time (:meth:`earned_per_s`); ``scipy.optimize.
    linear_sum_assignment`` maximises its sum, a pair outside a UAV's candidates not allowed. Each UAV scores its
    assigned candidate highest and flies straight at it at ``speed_mps``. Here the earning is the upload priority
    q_j = lambda_j L_j / L_max over the time d_ij / V + Q_j / R_top + dt (flight at the cruise speed, upload at the
    best rate R_top, directly overhead, and the slot in which the hover starts). A planner with the whole picture:
    it reads the env's state, not the observations: ``env`` the PettingZoo env (called with its observation dict)
    or a :class:`~marl_uav.envs.BatchedUAVNetwork` (:meth:`act` on its arrays, one matching per mission).
    """

    def __init__(self, env: UAVNetworkEnv | BatchedUAVNetwork, speed_mps: float) -> None:
        cfg = env.config
        if cfg.association != "learned":
            raise ConfigError(f"association = {cfg.association!r}: the planners need association 'learned' (the env "
                              "takes targets from the action's scores)")
        if not 0 < speed_mps <= cfg.max_speed_mps:
            raise ValueError(f"speed_mps = {speed_mps}: must be in (0, {cfg.max_speed_mps}]")
        self.env, self.speed_mps = env, speed_mps
        self.core = env if isinstance(env, BatchedUAVNetwork) else env.core
        self._scores = action_layout(cfg)["targets"]
        self._top_rate_bps = overhead_rate_bps(cfg)
        self._straight = StraightLinePolicy(speed_mps, cfg)

    def earned_per_s(self, mission: int, distance_m: NDArray[np.float64], devices: NDArray[np.int64]
                     ) -> NDArray[np.float64]:
        """[free UAV, device]: what the pair earns per second of the UAV's time in ``mission`` (the upload priority
        here)."""
        cfg, core = self.core.config, self.core
        fill = buffer_packets(core.backlog[mission, devices], cfg.buffer_capacity_packets) / cfg.buffer_capacity_packets
        priority = core.lam_pps[mission, devices] * fill
        seconds = distance_m / self.speed_mps + fill * cfg.full_buffer_bits / self._top_rate_bps + cfg.slot_s
        return priority[None, :] / seconds

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        actions = self._straight(observations)  # channels and altitude as the straight line; targets below
        agents = self.core.possible_agents
        present = [i for i, a in enumerate(agents) if a in observations]
        for i, scores, move in self._matches(0, present):
            actions[agents[i]][self._scores] = scores
            actions[agents[i]][:2] = move
        return actions

    def act(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        """Actions (B, N, A) for the core's missions' observations (B, N, D)."""
        actions = self._straight.act(obs)
        every = list(range(obs.shape[1]))
        for mission in range(obs.shape[0]):
            for i, scores, move in self._matches(mission, every):
                actions[mission, i, self._scores] = scores
                actions[mission, i, :2] = move
        return actions

    def _matches(self, mission: int, present: list[int]
                 ) -> list[tuple[int, NDArray[np.float64], tuple[float, float]]]:
        """Each matched free UAV of ``present`` in ``mission``: its number, its candidates' scores (K,) and its
        [speed, yaw] towards its device."""
        core = self.core
        busy = core.busy[mission]
        free = [i for i in present if not busy[i]]
        if not free:
            return []
        candidates = core.candidates[mission]
        devices = np.setdiff1d(candidates[free], core.target[mission][busy])  # sorted, each once
        if not len(devices):
            return []
        uav_xy, dev_xy = core.pos[mission][free], core.dev_xy[mission][devices]
        distance_m = np.linalg.norm(dev_xy[None, :, :] - uav_xy[:, None, :], axis=2)
        allowed = (devices[None, :, None] == candidates[free][:, None, :]).any(axis=2)  # [free UAV, device]
        cost = np.where(allowed, -self.earned_per_s(mission, distance_m, devices), 1e9)
        rows, cols = linear_sum_assignment(cost)
        matches = []
        for r, c in zip(rows.tolist(), cols.tolist()):
            if not allowed[r, c]:
                continue
            i, device = free[r], devices[c]
            dx, dy = dev_xy[c] - uav_xy[r]
            matches.append((i, np.where(candidates[i] == device, 1.0, -1.0),
                            _towards(float(dx), float(dy), self.speed_mps, core.config)))
        return matches


class DataGreedyPolicy(AssignmentPolicy):
    """The data-greedy planner: :class:`AssignmentPolicy`'s joint matching on the bits each UAV can expect to upload
    per second of its time, flight included (:func:`~marl_uav.envs.choices.bits_a_second`): a UAV flying straight
    at a device hovers at the end of the first slot that ends within D_dc of it, its buffer grown meanwhile
    (capped at L_max), and uploads at the rate of that point; the hover's last slot is counted half (the UAV is
    freed at the slot's end). It maximises the data collected with the time spent, not the priority rule's
    urgency."""

    def earned_per_s(self, mission: int, distance_m: NDArray[np.float64], devices: NDArray[np.int64]
                     ) -> NDArray[np.float64]:
        cfg, core = self.core.config, self.core
        buffers = buffer_packets(core.backlog[mission, devices], cfg.buffer_capacity_packets)
        fill = np.minimum(buffers, cfg.buffer_capacity_packets) / cfg.buffer_capacity_packets
        earned, _ = bits_a_second(distance_m, fill[None, :], core.lam_pps[mission, devices][None, :], self.speed_mps,
                                  cfg)
        return earned


class ReturnHome:
    """The return rule around ``policy`` on an env with batteries (``battery_j``).

    From each UAV's observation (its battery part: the level and the offset to its nearest base) a UAV *returns*
    once the energy left meets the energy of its way home (:class:`~marl_uav.envs.batteries.WayHome`): it flies straight to the base at V_MR,
    stopping on it, and then stands still (speed 0) so that it lands; it follows ``policy`` again once its battery is
    full (after the recharge or swap). Every other part of the action is ``policy``'s. It reads the observations only,
    so it wraps the straight lines, the tour and the planners alike.
    """

    def __init__(self, policy: Policy, config: EnvConfig, margin_s: float = RETURN_MARGIN_S) -> None:
        if not config.batteries:
            raise ConfigError("battery_j = None: the return rule needs batteries (battery_j)", "battery_j")
        self.policy, self.config = policy, config
        self.way_home = WayHome(config, margin_s)
        self._battery = observation_layout(config)["battery"]
        self.returning: dict[str, bool] = {}
        self.triggers: list[float] = []  # the battery's fraction each time a UAV turned home

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        cfg = self.config
        actions = self.policy(observations)
        for agent, obs in observations.items():
            fraction, bx, by = obs[self._battery].astype(np.float64).tolist()
            dx, dy = bx * cfg.area_width_m, by * cfg.area_height_m
            if fraction >= 1.0:
                self.returning[agent] = False  # recharged (or never away)
            if not self.returning.get(agent, False):
                if fraction * cfg.battery_j > self.way_home.energy_j(math.hypot(dx, dy)):
                    continue
                self.returning[agent] = True
                self.triggers.append(fraction)
            on_base = math.hypot(dx, dy) <= cfg.base_radius_m / 2  # stand still there (exactly 0): it lands
            actions[agent][:2] = (0.0, 0.0) if on_base else _towards(dx, dy, self.way_home.speed_mps, cfg)
        return actions


class RandomPolicy:
    """Uniform actions in the box of ``config``'s env, from its own seeded generator."""

    def __init__(self, seed: int = 0, config: EnvConfig | None = None) -> None:
        self._rng = np.random.default_rng(seed)
        self._low = action_bounds(config or EnvConfig())[0]

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        return {agent: self._rng.uniform(self._low, 1.0) for agent in observations}


def make_baseline(name: str, config: EnvConfig, seed: int = 0,
                  env: UAVNetworkEnv | BatchedUAVNetwork | None = None) -> Policy:
    """The baseline policy called ``name`` (one of :data:`BASELINES`); the planners 'assign' (the centralised
    assignment) and 'greedy' (the data-greedy planner), at V_MR with 'learned' association, plan on ``env``'s
    state."""
    if name == "random":
        return RandomPolicy(seed, config)
    if name in ("assign", "greedy"):
        if env is None:
            raise ValueError(f"the {name!r} baseline plans on the env's state: pass env=")
        planner = AssignmentPolicy if name == "assign" else DataGreedyPolicy
        return planner(env, baseline_speed_mps("vmr", config))
    return StraightLinePolicy(baseline_speed_mps(name, config), config)


def run_episode(
    env: UAVNetworkEnv, policy: Policy, seed: int, observer: EpisodeObserver | None = None, episode: int = 0
) -> dict:
    """Run one episode (shown to ``observer`` as number ``episode``); return its metrics
    (``env.episode_summary()``)."""
    obs, infos = env.reset(seed=seed)
    if observer is not None:
        observer.reset(env, infos, episode)
    while env.agents:
        obs, _, _, _, infos = env.step(policy(obs))
        if observer is not None:
            observer.step(env, infos)
    return env.episode_summary()


def play(
    env: UAVNetworkEnv, policy: Policy, episodes: int, seed: int = 0, observer: EpisodeObserver | None = None
) -> list[dict]:
    """The summaries (``env.episode_summary()``) of ``episodes`` episodes, seeds seed, seed+1, ...; ``observer``
    sees every episode."""
    if episodes < 1:
        raise ValueError(f"episodes = {episodes}: must be >= 1")
    return [run_episode(env, policy, seed + k, observer, episode=k) for k in range(episodes)]


def evaluate(
    env: UAVNetworkEnv, policy: Policy, episodes: int, seed: int = 0, observer: EpisodeObserver | None = None
) -> dict:
    """Mean and std over ``episodes`` episodes (seeds seed, seed+1, ...) of the team metrics,
    the per-UAV metrics and the weighted team return; ``observer`` sees every episode."""
    return _mean_std(play(env, policy, episodes, seed, observer), env.possible_agents)


def evaluate_batched(env: BatchedUAVNetwork | BatchedMoves, policy: Callable[[NDArray[np.float32]], NDArray[np.float64]],
                     seed: int = 0) -> dict:
    """:func:`evaluate` of one episode of each of ``env``'s B missions (a :class:`~marl_uav.envs.BatchedUAVNetwork`
    or its :class:`~marl_uav.envs.BatchedMoves`; mission b on seed seed + b) under the batched ``policy``: the
    figures of :func:`evaluate` over B episodes, to the last bit, where the policy acts on each mission as on
    its own."""
    summaries = play_batched(env, policy, [seed + k for k in range(env.num_envs)])
    return _mean_std(summaries, env.possible_agents)


def _mean_std(summaries: list[dict], agents: Sequence[str]) -> dict:
    per_uav = {a: mean_std([s["per_uav"][a] for s in summaries]) for a in agents}
    return {"team": mean_std([s["team"] for s in summaries]), "per_uav": per_uav}


class RewardTotals:
    """An episode observer that keeps each episode's summed team reward vector (all UAVs, 4 components)."""

    def __init__(self) -> None:
        self.episodes: list[NDArray[np.float64]] = []

    def reset(self, env: UAVNetworkEnv, infos: dict[str, dict[str, Any]], episode: int) -> None:
        self.episodes.append(np.zeros(4))

    def step(self, env: UAVNetworkEnv, infos: dict[str, dict[str, Any]]) -> None:
        self.episodes[-1] += sum(info["reward_vector"] for info in infos.values())


def sweep_speeds_mps(config: EnvConfig, step_mps: float = 0.5) -> list[float]:
    """Cruise speeds step_mps, 2 step_mps, ... up to V_max, plus V_max itself, V_ME and V_MR."""
    if step_mps <= 0:
        raise ValueError(f"step_mps = {step_mps}: must be > 0")
    steps = int(math.floor(config.max_speed_mps / step_mps + 1e-9))
    grid = [round(k * step_mps, 9) for k in range(1, steps + 1)]
    named = [baseline_speed_mps(name, config) for name in ("vmax", "vme", "vmr")]
    return sorted({*grid, *named})


def play_batched(env: BatchedUAVNetwork | BatchedMoves, policy: Callable[[NDArray[np.float32]], NDArray[np.float64]],
                 seeds: Sequence[int], reward_totals: NDArray[np.float64] | None = None) -> list[dict]:
    """The summaries of one episode of each of ``env``'s B missions, mission b on ``seeds[b]``, under ``policy``
    (observations (B, N, D) -> actions (B, N, A)): :func:`play` on B PettingZoo envs, to the last bit, in one
    batched run. ``reward_totals`` (B, 4), if given, gets each mission's summed team reward vector added (as
    :class:`RewardTotals` keeps it)."""
    if len(seeds) != env.num_envs:
        raise ValueError(f"{len(seeds)} seeds for {env.num_envs} missions")
    obs, _ = env.reset(seed=list(seeds))
    summaries: dict[int, dict] = {}
    running = np.ones(env.num_envs, dtype=bool)
    while running.any():
        obs, _, _, _, infos = env.step(policy(obs))
        if reward_totals is not None:
            vectors = infos["reward_vector"]  # (B, N, 4) float32, summed over the UAVs in their order as float32
            team = vectors[:, 0].copy()
            for i in range(1, vectors.shape[1]):
                team += vectors[:, i]
            reward_totals[running] += team[running]
        for mission, summary in infos["episode"].items():
            if running[mission]:
                summaries[mission], running[mission] = summary, False
    return [summaries[k] for k in range(env.num_envs)]


def speed_sweep(config: EnvConfig, speeds_mps: list[float], episodes: int, seed: int = 0,
                max_missions: int = 4096) -> list[dict]:
    """The straight line at each speed over the same seeds: per speed, ``speed_mps``, ``team`` (mean and std of
    the team metrics, as :func:`evaluate`) and ``reward_vector`` (the mean summed reward vector, shape (4,)). Every
    (speed, episode) is a mission of one batched run (:func:`play_batched`), at most ``max_missions`` at once."""
    if episodes < 1:
        raise ValueError(f"episodes = {episodes}: must be >= 1")
    pairs = [(speed, seed + k) for speed in speeds_mps for k in range(episodes)]
    summaries: list[dict] = []
    totals = np.zeros((len(pairs), 4))
    for start in range(0, len(pairs), max_missions):
        chunk = pairs[start:start + max_missions]
        core = BatchedUAVNetwork(config, len(chunk))
        line = StraightLinePolicy([speed for speed, _ in chunk], config)
        summaries += play_batched(core, line.act, [s for _, s in chunk], totals[start:start + len(chunk)])
    points = []
    for j, speed in enumerate(speeds_mps):
        runs = slice(j * episodes, (j + 1) * episodes)
        points.append({"speed_mps": speed, "team": mean_std([s["team"] for s in summaries[runs]]),
                       "reward_vector": np.mean(totals[runs], axis=0)})
    return points
