"""How trained learners pick the slot counts of their legs, beside slot-fitted straight lines (issue 15).

    python benchmarks/slot_choices.py --lines configs/multi_uav_static.yaml --speeds 12.5 13 13.5 14 14.5
    python benchmarks/slot_choices.py RUN_DIR [RUN_DIR ...] --speed 13.5 --episodes 5
    python benchmarks/slot_choices.py RUN_DIR [RUN_DIR ...] --critic-choice      # MODDPG runs

Under ``moves.fit_slots`` a commanded speed matters only through the number of whole slots k it takes to
the target's D_dc disc. A constant command with the fit (the slot-fitted line of
``benchmarks/discounted_lines.py``, here for any N) is what such a learner flies if it learns one speed.
On the trainer's validation episodes (seeds 20000+), never the evaluation ones, this prints

- ``--lines CONFIG``: the team return of the plain and of the slot-fitted straight line at each speed;
- for runs: on the steps begun more than 20 m from the target, the share of each run's commands (before
  the fit) that take fewer, as many and more slots than the slot-fitted line at ``--speed``;
- ``--critic-choice``: each run's return with its actor's commands and with, at each step, the slot count
  among the actor's k - 2 ... k + 2 that its critic values most, commanded at the middle of that count's
  speeds (what the replay keeps). For MODDPG runs, whose critics see the UAV's own observation and action.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from marl_uav.algos import Learner
from marl_uav.baselines import StraightLinePolicy, evaluate
from marl_uav.config import ConfigError, EnvConfig, resolve_env_config
from marl_uav.envs import UAVNetworkEnv
from marl_uav.envs.wrappers import disc_legs, slot_range_middle, target_distance_m
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.train import VALIDATION_SEED
from study import SlotFittedPolicy

FAR_M = 20.0  # nearer than this the leg is its last slot or two: every policy takes the same count
SPAN = 2  # --critic-choice weighs the actor's slot count and SPAN more and fewer


def _geometry(config: EnvConfig) -> tuple[tuple[float, float], float, float]:
    """The area (X, Y), a slot's reach at full speed and D_dc: what the moves' functions take."""
    return (config.area_width_m, config.area_height_m), config.max_speed_mps * config.slot_s, config.dc_radius_m


class SlotCounter:
    """The run's noiseless policy, counting on the steps begun far from the target how many of its commands
    take fewer, as many and more slots than a constant command of ``speed_mps``."""

    def __init__(self, learner: Learner, speed_mps: float, config: EnvConfig) -> None:
        self.learner, self.fraction = learner, speed_mps / config.max_speed_mps
        self.geometry = _geometry(config)
        self.counts = np.zeros(3, dtype=np.int64)  # fewer, as many, more

    def __call__(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        learner = self.learner
        obs = np.stack([observations[a] for a in learner.spec.agents])
        commands = learner.command(obs, explore=False)
        far = target_distance_m(obs, self.geometry[0]) > FAR_M
        legs = disc_legs(obs, *self.geometry)[far]
        taken = np.ceil(legs / np.maximum(commands[far, 0], 1e-9)) - np.ceil(legs / self.fraction)
        self.counts += [(taken < 0).sum(), (taken == 0).sum(), (taken > 0).sum()]
        return learner.actions(commands)


class CriticChoice:
    """The run's noiseless policy with each UAV's speed replaced by the slot count, among the actor's and
    ``SPAN`` either side, that its critic values most, commanded at the middle of that count's speeds."""

    def __init__(self, learner: Learner, config: EnvConfig) -> None:
        if learner.centralised or learner.shared:
            raise SystemExit(f"error: --critic-choice takes MODDPG runs; this one is {learner.name}")
        self.learner, self.geometry = learner, _geometry(config)

    @torch.inference_mode()
    def __call__(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        learner, spec = self.learner, self.learner.spec
        obs = np.stack([observations[a] for a in spec.agents])
        commands = learner.command(obs, explore=False)
        legs = disc_legs(obs, *self.geometry)
        for i, core in enumerate(learner.cores):
            if legs[i] <= 0 or commands[i, 0] <= 0:
                continue
            own = int(np.ceil(legs[i] / commands[i, 0]))
            counts = np.array([k for k in range(max(1, own - SPAN), own + SPAN + 1) if legs[i] / k <= 1.0])
            if len(counts) < 2:
                continue
            candidates = np.repeat(commands[i : i + 1], len(counts), axis=0)
            here = np.repeat(obs[i : i + 1], len(counts), axis=0)
            candidates[:, 0] = slot_range_middle(legs[i] / counts, here, *self.geometry)
            critic_input = torch.cat([torch.from_numpy(here), core.critic_action(torch.from_numpy(candidates).float())],
                                     dim=1)
            commands[i, 0] = candidates[int(torch.argmax(core.critics[0](critic_input).reshape(-1))), 0]
        return learner.actions(commands)


def lines_table(config: Path, speeds: list[float], episodes: int) -> None:
    env = UAVNetworkEnv(resolve_env_config(config))
    print(f"{config}, {env.config.num_uavs} UAV(s), {episodes} validation episodes: team return\n")
    print("| speed (m/s) | straight line | slot-fitted line |\n|---|---|---|")
    for speed in speeds:
        plain, fitted = (evaluate(env, policy(speed, env.config), episodes, seed=VALIDATION_SEED)["team"]["return"][0]
                         for policy in (StraightLinePolicy, SlotFittedPolicy))
        print(f"| {speed:g} | {plain:.0f} | {fitted:.0f} ({100 * (fitted - plain) / abs(plain):+.1f} %) |", flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="*", type=Path, help="run directories of marl_uav.train with moves.fit_slots")
    parser.add_argument("--lines", type=Path, metavar="CONFIG", help="the lines' table on this env config")
    parser.add_argument("--speeds", type=float, nargs="+", default=[12.5, 13.0, 13.5, 14.0, 14.5])
    parser.add_argument("--speed", type=float, default=13.5, help="the slot-fitted line the runs are counted against")
    parser.add_argument("--episodes", type=int, default=20, help="validation episodes (seeds 20000+)")
    parser.add_argument("--critic-choice", action="store_true", help="the return with the critic's slot counts")
    args = parser.parse_args()
    if args.lines is None and not args.runs:
        parser.error("give --lines CONFIG or run directories")
    if args.lines is not None:
        lines_table(args.lines, args.speeds, args.episodes)
    if args.runs:
        print(f"\n{args.episodes} validation episodes; steps begun more than {FAR_M:g} m from the target\n")
        head = "| run | fewer slots than the fitted line | as many | more |"
        print(head + (" return | critic's slot counts |" if args.critic_choice else "")
              + "\n|---|---|---|---|" + ("---|---|" if args.critic_choice else ""))
    for run in args.runs:
        try:
            experiment, learner, _ = load_trained(run)
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        if not experiment.moves.fit_slots:
            print(f"error: {run}: trained without moves.fit_slots", file=sys.stderr)
            return 2
        env = experiment.make_env()
        counter = SlotCounter(learner, args.speed, env.config)
        plain = evaluate(env, counter, args.episodes, seed=VALIDATION_SEED)["team"]["return"][0]
        shares = counter.counts / max(counter.counts.sum(), 1)
        row = f"| {run.name} | " + " | ".join(f"{100 * s:.0f} %" for s in shares) + " |"
        if args.critic_choice:
            chosen = evaluate(env, CriticChoice(learner, env.config), args.episodes, seed=VALIDATION_SEED)["team"]["return"][0]
            row += f" {plain:.0f} | {chosen:.0f} ({100 * (chosen - plain) / abs(plain):+.2f} %) |"
        print(row, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
