"""Env steps per second with random actions, for N in {1, 4, 16} UAVs and J in {100, 1000} devices.

    python benchmarks/env_throughput.py [--seconds 2] [--repeats 3]

Each cell runs whole episodes of the paper config (with ``num_uavs`` and ``num_devices``
overridden) for about ``--seconds`` and keeps the best of ``--repeats`` runs, on one core.
Actions are drawn ahead from a seeded generator so that only the env is timed. The last columns
compare each cell's cost per step with the N = 1, J = 100 cell measured in the same process: the
cost should grow no faster than N * J.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from marl_uav.envs import UAVNetworkEnv


def steps_per_second(num_uavs: int, num_devices: int, seconds: float, repeats: int) -> float:
    """Best-of-``repeats`` steps/s of random-action episodes, each run lasting about ``seconds``."""
    env = UAVNetworkEnv(num_uavs=num_uavs, num_devices=num_devices)
    rng = np.random.default_rng(0)
    pool = [
        {a: act for a, act in zip(env.possible_agents, rng.uniform([0.0, -1.0], [1.0, 1.0], size=(num_uavs, 2)))}
        for _ in range(997)
    ]
    best = 0.0
    for _ in range(repeats):
        steps, episode = 0, 0
        began = time.perf_counter()
        while time.perf_counter() - began < seconds:
            env.reset(seed=episode)
            episode += 1
            while env.agents:
                env.step(pool[steps % len(pool)])
                steps += 1
        best = max(best, steps / (time.perf_counter() - began))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="length of one timed run per cell")
    parser.add_argument("--repeats", type=int, default=3, help="runs per cell; the best is kept")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    print(f"{'N':>3} {'J':>5} {'steps/s':>10} {'us/step':>9} {'cost x':>7} {'N*J x':>6}")
    base_us = None
    for num_uavs in (1, 4, 16):
        for num_devices in (100, 1000):
            rate = steps_per_second(num_uavs, num_devices, args.seconds, args.repeats)
            us = 1e6 / rate
            base_us = base_us or us
            print(f"{num_uavs:>3} {num_devices:>5} {rate:>10,.0f} {us:>9.1f} {us / base_us:>7.2f} "
                  f"{num_uavs * num_devices / 100:>6.0f}")


if __name__ == "__main__":
    main()
