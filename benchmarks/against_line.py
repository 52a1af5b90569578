"""Where a trained policy gains and loses against a straight line: its return term by term, beside the line's.

    python benchmarks/against_line.py RUN_DIR [--speed 13] [--episodes 20] [--checkpoint latest|best]

Plays the run's policy without noise and the straight line at ``--speed`` m/s on the same episodes (by
default the trainer's 20 validation episodes, seeds 20000+: the search chooses on these, never on the
evaluation seeds) and prints, for each, the mean over episodes of the team's summed reward vector weighted
by the env's w (w_dc r_dc, w_eh r_eh, w_ec r_ec, w_aux r_aux; their sum is the return), the devices served,
the mean flight power, and the commanded speed on steps begun more than 20 m from the target (mean and
standard deviation), then the policy's difference in each.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from marl_uav.baselines import RewardTotals, StraightLinePolicy, evaluate
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.evaluate import FlightRecorder
from marl_uav.experiment.train import VALIDATION_SEED

TERMS = ("w_dc r_dc", "w_eh r_eh", "w_ec r_ec", "w_aux r_aux")


def measure(env: UAVNetworkEnv, policy, episodes: int, seed: int) -> dict[str, float]:
    totals, recorder = RewardTotals(), FlightRecorder(policy, env)
    team = evaluate(env, recorder, episodes, seed, observer=totals)["team"]
    weighted = np.mean(totals.episodes, axis=0) * np.asarray(env.config.weights)
    speeds = np.array(recorder.speeds_mps)
    return {**dict(zip(TERMS, weighted)), "return": team["return"][0], "served": team["served"][0],
            "flight power (W)": team["mean_flight_power_w"][0], "speed (m/s)": float(speeds.mean()),
            "speed spread (m/s)": float(speeds.std())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--speed", type=float, default=13.0, help="the straight line's speed (m/s)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=VALIDATION_SEED, help="first episode's seed")
    parser.add_argument("--checkpoint", choices=["latest", "best"], default="latest")
    args = parser.parse_args()
    experiment, learner, _ = load_trained(args.run_dir, args.checkpoint)
    env = experiment.make_env()
    policy = measure(env, lambda obs: learner.act(obs, explore=False), args.episodes, args.seed)
    line = measure(env, StraightLinePolicy(args.speed, env.config), args.episodes, args.seed)
    print(f"{args.episodes} episodes from seed {args.seed}; {args.run_dir.name}, {args.checkpoint} checkpoint")
    print(f"{'':<20}{'policy':>12}{f'line {args.speed:g} m/s':>16}{'difference':>12}")
    for key in policy:
        print(f"{key:<20}{policy[key]:>12.2f}{line[key]:>16.2f}{policy[key] - line[key]:>12.2f}")


if __name__ == "__main__":
    main()
