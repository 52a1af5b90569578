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
from typing import Any, Callable, Mapping, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from marl_uav.config import ConfigError, EnvConfig
from marl_uav.envs import UAVNetworkEnv, action_bounds, action_layout, candidate_features, target_offset_m
from marl_uav.envs.choices import bits_a_second, overhead_rate_bps
from marl_uav.metrics import mean_std
from marl_uav.envs import observation_layout
from marl_uav.envs.batteries import RETURN_MARGIN_S, WayHome
from marl_uav.physics import max_endurance_speed_mps, max_range_speed_mps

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
    """

    def __init__(self, speed_mps: float, config: EnvConfig) -> None:
        if not 0 < speed_mps <= config.max_speed_mps:
            raise ValueError(f"speed_mps = {speed_mps}: must be in (0, {config.max_speed_mps}]")
        self.speed_mps = speed_mps
        self._config = config
        self._actions = action_layout(config)
        self._learned = config.association == "learned"
        self._dim = max(part.stop for part in self._actions.values())
        self._area_m = (config.area_width_m, config.area_height_m)

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        cfg = self._config
        actions = {}
        for agent, obs in observations.items():
            dx, dy = target_offset_m(obs.astype(np.float64), self._area_m).tolist()
            action = np.zeros(self._dim)
            if self._learned:
                features = candidate_features(obs, cfg).astype(np.float64)
                priority = np.where(features[:, 4] > 0, -1.0, features[:, 2] * features[:, 3])
                best = int(np.argmax(priority))
                dx, dy = features[best, 0] * cfg.area_width_m, features[best, 1] * cfg.area_height_m
                scores = np.full(len(features), -1.0)
                scores[best] = 1.0
                action[self._actions["targets"]] = scores
            action[:2] = _towards(dx, dy, self.speed_mps, cfg)
            if "channels" in self._actions:
                channels = np.full(cfg.num_channels, -1.0)
                channels[int(agent.rsplit("_", 1)[1]) % cfg.num_channels] = 1.0
                action[self._actions["channels"]] = channels
            actions[agent] = action
        return actions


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
    it reads the env's state, not the observations.
    """

    def __init__(self, env: UAVNetworkEnv, speed_mps: float) -> None:
        cfg = env.config
        if cfg.association != "learned":
            raise ConfigError(f"association = {cfg.association!r}: the planners need association 'learned' (the env "
                              "takes targets from the action's scores)")
        if not 0 < speed_mps <= cfg.max_speed_mps:
            raise ValueError(f"speed_mps = {speed_mps}: must be in (0, {cfg.max_speed_mps}]")
        self.env, self.speed_mps = env, speed_mps
        self._scores = action_layout(cfg)["targets"]
        self._top_rate_bps = overhead_rate_bps(cfg)
        self._straight = StraightLinePolicy(speed_mps, cfg)

    def earned_per_s(self, distance_m: NDArray[np.float64], devices: NDArray[np.int64]) -> NDArray[np.float64]:
        """[free UAV, device]: what the pair earns per second of the UAV's time (the upload priority here)."""
        cfg, env = self.env.config, self.env
        fill = env.buffers_packets[devices] / cfg.buffer_capacity_packets
        priority = env.arrival_rates_pps[devices] * fill
        seconds = distance_m / self.speed_mps + fill * cfg.full_buffer_bits / self._top_rate_bps + cfg.slot_s
        return priority[None, :] / seconds

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        env, cfg = self.env, self.env.config
        actions = self._straight(observations)  # channels and altitude as the straight line; targets below
        busy = env.busy
        free = [i for i, a in enumerate(env.possible_agents) if a in observations and not busy[i]]
        if not free:
            return actions
        candidates = env.candidates
        devices = np.setdiff1d(candidates[free], env.targets[busy])  # sorted, each once
        if not len(devices):
            return actions
        uav_xy, dev_xy = env.uav_positions_m[free], env.device_positions_m[devices]
        distance_m = np.linalg.norm(dev_xy[None, :, :] - uav_xy[:, None, :], axis=2)
        allowed = (devices[None, :, None] == candidates[free][:, None, :]).any(axis=2)  # [free UAV, device]
        cost = np.where(allowed, -self.earned_per_s(distance_m, devices), 1e9)
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows.tolist(), cols.tolist()):
            if not allowed[r, c]:
                continue
            i, device = free[r], devices[c]
            agent = env.possible_agents[i]
            scores = np.where(candidates[i] == device, 1.0, -1.0)
            action = actions[agent]
            action[self._scores] = scores
            dx, dy = dev_xy[c] - uav_xy[r]
            action[:2] = _towards(float(dx), float(dy), self.speed_mps, cfg)
        return actions


class DataGreedyPolicy(AssignmentPolicy):
    """The data-greedy planner: :class:`AssignmentPolicy`'s joint matching on the bits each UAV can expect to upload
    per second of its time, flight included (:func:`~marl_uav.envs.choices.bits_a_second`): a UAV flying straight
    at a device hovers at the end of the first slot that ends within D_dc of it, its buffer grown meanwhile
    (capped at L_max), and uploads at the rate of that point; the hover's last slot is counted half (the UAV is
    freed at the slot's end). It maximises the data collected with the time spent, not the priority rule's
    urgency."""

    def earned_per_s(self, distance_m: NDArray[np.float64], devices: NDArray[np.int64]) -> NDArray[np.float64]:
        cfg, env = self.env.config, self.env
        fill = np.minimum(env.buffers_packets[devices], cfg.buffer_capacity_packets) / cfg.buffer_capacity_packets
        earned, _ = bits_a_second(distance_m, fill[None, :], env.arrival_rates_pps[devices][None, :], self.speed_mps,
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


def make_baseline(name: str, config: EnvConfig, seed: int = 0, env: UAVNetworkEnv | None = None) -> Policy:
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
    summaries = play(env, policy, episodes, seed, observer)
    per_uav = {a: mean_std([s["per_uav"][a] for s in summaries]) for a in env.possible_agents}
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


def speed_sweep(env: UAVNetworkEnv, speeds_mps: list[float], episodes: int, seed: int = 0) -> list[dict]:
    """The straight line at each speed over the same seeds: per speed, ``speed_mps``, ``team`` (mean and std of
    the team metrics, as :func:`evaluate`) and ``reward_vector`` (the mean summed reward vector, shape (4,))."""
    points = []
    for speed in speeds_mps:
        totals = RewardTotals()
        result = evaluate(env, StraightLinePolicy(speed, env.config), episodes, seed, totals)
        points.append({"speed_mps": speed, "team": result["team"], "reward_vector": np.mean(totals.episodes, axis=0)})
    return points
