"""How precisely a set of episodes measures a learner's gap to a straight line (issue 15).

    python benchmarks/paired_gap.py RUN_DIR [RUN_DIR ...] --speed 13.5 --episodes 20

Each run's final policy and the straight line at ``--speed`` play the same episodes of the trainer's
validation seeds (20000+; never the evaluation ones). Per run this prints the gap of their mean returns,
and the standard deviation of the per-episode gap, 100 (G_learner - G_line) / |G_line|, with the standard
error it gives a mean over 20 and over 30 episodes. Every seed of a sweep is scored on the same 30
evaluation episodes, so that error is shared by all its seeds: the seeds' bootstrap interval does not hold
it, and a learner's gap on validation and on evaluation can differ by about twice its size.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from marl_uav.baselines import StraightLinePolicy, run_episode
from marl_uav.config import ConfigError
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.train import VALIDATION_SEED


def paired_returns(run_dir: Path, speed_mps: float, episodes: int) -> tuple[np.ndarray, np.ndarray]:
    """The team returns of the run's final policy and of the line at ``speed_mps`` on each validation episode."""
    experiment, learner, _ = load_trained(run_dir)
    env, moved = UAVNetworkEnv(experiment.env), experiment.make_env()
    line = StraightLinePolicy(speed_mps, env.config)
    learned = [run_episode(moved, lambda obs: learner.act(obs, explore=False), VALIDATION_SEED + k)["team"]["return"]
               for k in range(episodes)]
    lines = [run_episode(env, line, VALIDATION_SEED + k)["team"]["return"] for k in range(episodes)]
    return np.array(learned), np.array(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+", help="run directories of marl_uav.train")
    parser.add_argument("--speed", type=float, required=True, help="the straight line's speed (m/s)")
    parser.add_argument("--episodes", type=int, default=20, help="validation episodes (seeds 20000+)")
    args = parser.parse_args()
    if args.episodes < 2:
        print(f"error: --episodes = {args.episodes}: a standard deviation needs at least 2", file=sys.stderr)
        return 2
    print(f"{args.episodes} validation episodes, the line at {args.speed:g} m/s")
    print("| run | learner | line | gap of the means | per-episode gap, sd | SE over 20 | SE over 30 |")
    print("|---|---|---|---|---|---|---|")
    for run_dir in args.runs:
        try:
            learned, line = paired_returns(run_dir, args.speed, args.episodes)
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        sd = float(np.std(100 * (learned - line) / np.abs(line), ddof=1))
        print(f"| {run_dir.name} | {learned.mean():.0f} | {line.mean():.0f} | "
              f"{100 * (learned.mean() - line.mean()) / abs(line.mean()):+.2f} % | {sd:.2f} % | "
              f"{sd / np.sqrt(20):.2f} % | {sd / np.sqrt(30):.2f} % |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
