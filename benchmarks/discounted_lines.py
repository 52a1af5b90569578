"""The speed a discounting learner aims for: straight lines' discounted returns by speed and gamma.

    python benchmarks/discounted_lines.py --config configs/paper_static.yaml --speeds 10 11 12 12.5 13 14
    python benchmarks/discounted_lines.py --slot-fitted --speeds 12 13 14 15
    python benchmarks/discounted_lines.py --weight-factors 1 1 0.6 1   # the discounted columns on w * factors

A learner maximises the discounted return sum_k gamma^k r_{t+k} from each state it visits; the goal of
issue 15 is the undiscounted episode return. For each constant-speed straight line this prints the episode
return and, for each gamma, the mean over the states of the first half of each episode (where the end of
the mission is more than 250 steps away, past every horizon below) of the discounted return-to-go. If the
speeds that maximise the two differ, a learner that finds its own optimum still flies at another speed
than the best line. Runs on the trainer's validation episodes (seeds 20000+), never the evaluation ones.

``--slot-fitted`` plays, in place of each line, a flight that a learner could find and a line cannot: each
slot it takes the fewest whole slots that reach the D_dc disc (0.5 m inside its edge) at no more than the
given speed, and flies the lowest speed that still takes that many. It wastes no part of a leg's last
slot, so it shows what flying better than a constant-speed straight line is worth.

``--weight-factors`` computes the discounted columns on the weights a learner with ``algo.weight_factors``
trains on, w * factors; the episode return stays the objective's, w . r.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from marl_uav.baselines import StraightLinePolicy
from marl_uav.config import EnvConfig, resolve_env_config
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment.train import VALIDATION_SEED
from study import SlotFittedPolicy

GAMMAS = (0.9, 0.95, 0.97, 0.99)


def returns_to_go(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """G_t = r_t + gamma G_{t+1}, G past the last step = 0."""
    out, acc = np.empty_like(rewards), 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = rewards[t] + gamma * acc
        out[t] = acc
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=Path("configs/paper_static.yaml"))
    parser.add_argument("--speeds", type=float, nargs="+", default=[10.0, 11.0, 12.0, 12.5, 13.0, 13.5, 14.0])
    parser.add_argument("--episodes", type=int, default=20, help="validation episodes (seeds 20000+)")
    parser.add_argument("--slot-fitted", action="store_true", help="slot-fitted flights in place of the lines")
    parser.add_argument("--weight-factors", type=float, nargs=4, metavar="F",
                        help="factors on w for the discounted columns (as algo.weight_factors)")
    args = parser.parse_args()
    env = UAVNetworkEnv(resolve_env_config(args.config), vector_reward=True)
    weights = np.asarray(env.config.weights)
    trained = weights * (np.asarray(args.weight_factors) if args.weight_factors else 1.0)
    if env.config.num_uavs != 1:
        raise SystemExit(f"error: {args.config}: num_uavs = {env.config.num_uavs}; this table is for one UAV")
    table = []
    for speed in args.speeds:
        policy = (SlotFittedPolicy if args.slot_fitted else StraightLinePolicy)(speed, env.config)
        episode_returns, values = [], {g: [] for g in GAMMAS}
        for k in range(args.episodes):
            obs, _ = env.reset(seed=VALIDATION_SEED + k)
            vectors = []
            while env.agents:
                obs, reward, *_ = env.step(policy(obs))
                vectors.append(reward["uav_0"])
            vectors = np.asarray(vectors, dtype=np.float64)
            episode_returns.append(float((vectors @ weights).sum()))
            for g in GAMMAS:
                values[g].append(returns_to_go(vectors @ trained, g)[: len(vectors) // 2].mean())
        table.append((speed, float(np.mean(episode_returns)), {g: float(np.mean(v)) for g, v in values.items()}))
        print(f"{speed:g} m/s done", flush=True)
    flights = "slot-fitted flights (speed: the most they fly)" if args.slot_fitted else "straight lines"
    on = f", discounted on w * {list(args.weight_factors)}" if args.weight_factors else ""
    print(f"\n{flights}, {args.episodes} validation episodes of {args.config}{on}\n")
    print("| speed (m/s) | episode return | " + " | ".join(f"discounted, gamma {g}" for g in GAMMAS) + " |")
    print("|---|---|" + "---|" * len(GAMMAS))
    best = {"return": max(table, key=lambda r: r[1])[0],
            **{g: max(table, key=lambda r, g=g: r[2][g])[0] for g in GAMMAS}}
    for speed, ret, disc in table:
        cells = [f"**{ret:.0f}**" if speed == best["return"] else f"{ret:.0f}"]
        cells += [f"**{disc[g]:.1f}**" if speed == best[g] else f"{disc[g]:.1f}" for g in GAMMAS]
        print(f"| {speed:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
