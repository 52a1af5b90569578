"""Baseline policies of Yu et al.'s evaluation (SPEC section 5) and a small evaluator.

- :class:`StraightLinePolicy` flies straight at the target at a fixed speed and stops on it
  instead of overshooting: **P_Vmax** (V_max), **P_V_ME** (max-endurance speed) and **V_MR**
  (max-range speed). It reads only each agent's observation, so it works for any N.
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

from marl_uav.config import EnvConfig
from marl_uav.envs import UAVNetworkEnv
from marl_uav.metrics import mean_std
from marl_uav.physics import max_endurance_speed_mps, max_range_speed_mps

Policy = Callable[[Mapping[str, NDArray[np.float32]]], dict[str, NDArray[np.float64]]]
BASELINES = ("vmax", "vme", "vmr", "random")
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
    """Fly at ``speed_mps`` straight at the target; the last slot is shortened to stop on it."""

    def __init__(self, speed_mps: float, config: EnvConfig) -> None:
        if not 0 < speed_mps <= config.max_speed_mps:
            raise ValueError(f"speed_mps = {speed_mps}: must be in (0, {config.max_speed_mps}]")
        self.speed_mps = speed_mps
        self._config = config

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        cfg = self._config
        actions = {}
        for agent, obs in observations.items():
            dx = float(obs[0]) * cfg.area_width_m
            dy = float(obs[1]) * cfg.area_height_m
            # Stop a hair short of the target: the float32 observation puts it only to within
            # ~1e-5 m, and overshooting a target on the area's edge would be a rejected move.
            speed = min(self.speed_mps, max(math.hypot(dx, dy) - _STOP_SHORT_M, 0.0) / cfg.slot_s)
            actions[agent] = np.array([speed / cfg.max_speed_mps, math.atan2(dy, dx) / math.pi])
        return actions


class RandomPolicy:
    """Uniform actions in the box, from its own seeded generator."""

    def __init__(self, seed: int = 0) -> None:
        self._rng = np.random.default_rng(seed)

    def __call__(self, observations: Mapping[str, NDArray[np.float32]]) -> dict[str, NDArray[np.float64]]:
        return {agent: self._rng.uniform([0.0, -1.0], [1.0, 1.0]) for agent in observations}


def make_baseline(name: str, config: EnvConfig, seed: int = 0) -> Policy:
    """The baseline policy called ``name`` (one of :data:`BASELINES`)."""
    if name == "random":
        return RandomPolicy(seed)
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


def evaluate(
    env: UAVNetworkEnv, policy: Policy, episodes: int, seed: int = 0, observer: EpisodeObserver | None = None
) -> dict:
    """Mean and std over ``episodes`` episodes (seeds seed, seed+1, ...) of the team metrics,
    the per-UAV metrics and the weighted team return; ``observer`` sees every episode."""
    if episodes < 1:
        raise ValueError(f"episodes = {episodes}: must be >= 1")
    teams, per_uav = [], {a: [] for a in env.possible_agents}
    for k in range(episodes):
        summary = run_episode(env, policy, seed + k, observer, episode=k)
        teams.append(summary["team"])
        for agent, metrics in summary["per_uav"].items():
            per_uav[agent].append(metrics)
    return {"team": mean_std(teams), "per_uav": {a: mean_std(m) for a, m in per_uav.items()}}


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
