"""Where does a trained policy's move get rejected? The state and the action of each rejected move.

    python benchmarks/rejected_moves.py RUN_DIR [--episodes 3] [--checkpoint latest|best]

Plays the run's policy without noise on the trainer's validation episodes (seeds 20000+) and prints, for
each move the env rejects (the move would leave the area), the episode, the UAV's position, its distance
to its target, the commanded speed and the heading error against the target's bearing, then the number
of rejected moves an episode. Runs of rejected moves at one position are a deterministic policy repeating
a move that leaves its observation all but unchanged.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from marl_uav.envs import position_m, target_offset_m
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.train import VALIDATION_SEED


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--checkpoint", choices=["latest", "best"], default="latest")
    parser.add_argument("--show", type=int, default=40, help="rejected moves to print")
    args = parser.parse_args()
    experiment, learner, _ = load_trained(args.run_dir, args.checkpoint)
    env = experiment.make_env()
    cfg = env.config
    area_m = (cfg.area_width_m, cfg.area_height_m)
    rows, total = [], 0
    for episode in range(args.episodes):
        observations, _ = env.reset(seed=VALIDATION_SEED + episode)
        while env.agents:
            commands = learner.act(observations, explore=False)
            actions = env.env_actions(commands)  # as the env flies them: world-frame yaw
            before = list(env.stats.per_uav["rejected_moves"])
            current = observations
            observations, *_ = env.step(commands)
            for i, agent in enumerate(current):
                if env.stats.per_uav["rejected_moves"][i] > before[i]:
                    obs = current[agent]
                    (dx, dy), (x, y) = (f(obs.astype(np.float64), area_m).tolist() for f in (target_offset_m, position_m))
                    speed, yaw = actions[agent][:2]
                    error = (yaw * math.pi - math.atan2(dy, dx) + math.pi) % (2 * math.pi) - math.pi
                    rows.append((episode, agent, x, y,
                                 math.hypot(dx, dy), speed * cfg.max_speed_mps, math.degrees(error)))
        total += sum(env.stats.per_uav["rejected_moves"])
    print(f"{len(rows)} rejected moves in {args.episodes} validation episode(s), {total / args.episodes:.1f} an episode")
    print("episode  uav     x (m)   y (m)  to target (m)  speed (m/s)  heading error (deg)")
    for episode, agent, x, y, distance, speed, error in rows[: args.show]:
        print(f"{episode:>7}  {agent:<6}{x:>7.1f} {y:>7.1f} {distance:>14.1f} {speed:>12.1f} {error:>20.0f}")


if __name__ == "__main__":
    main()
