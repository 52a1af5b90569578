"""The speed a discounting learner aims for: straight lines' discounted returns by speed and gamma.

    python benchmarks/discounted_lines.py --config configs/paper_static.yaml --speeds 10 11 12 12.5 13 14

A learner maximises the discounted return sum_k gamma^k r_{t+k} from each state it visits; the goal of
issue 15 is the undiscounted episode return. For each constant-speed straight line this prints the episode
return and, for each gamma, the mean over the states of the first half of each episode (where the end of
the mission is more than 250 steps away, past every horizon below) of the discounted return-to-go. If the
speeds that maximise the two differ, a learner that finds its own optimum still flies at another speed
than the best line. Runs on the trainer's validation episodes (seeds 20000+), never the evaluation ones.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from marl_uav.baselines import StraightLinePolicy
from marl_uav.config import resolve_env_config
from marl_uav.envs import UAVNetworkEnv
from marl_uav.train import VALIDATION_SEED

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
    args = parser.parse_args()
    env = UAVNetworkEnv(resolve_env_config(args.config))
    if env.config.num_uavs != 1:
        raise SystemExit(f"error: {args.config}: num_uavs = {env.config.num_uavs}; this table is for one UAV")
    table = []
    for speed in args.speeds:
        policy = StraightLinePolicy(speed, env.config)
        episode_returns, values = [], {g: [] for g in GAMMAS}
        for k in range(args.episodes):
            obs, _ = env.reset(seed=VALIDATION_SEED + k)
            rewards = []
            while env.agents:
                obs, reward, *_ = env.step(policy(obs))
                rewards.append(float(reward["uav_0"]))
            rewards = np.asarray(rewards)
            episode_returns.append(rewards.sum())
            for g in GAMMAS:
                values[g].append(returns_to_go(rewards, g)[: len(rewards) // 2].mean())
        table.append((speed, float(np.mean(episode_returns)), {g: float(np.mean(v)) for g, v in values.items()}))
        print(f"{speed:g} m/s done", flush=True)
    print(f"\n{args.episodes} validation episodes of {args.config}\n")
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
