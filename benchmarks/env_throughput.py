"""Env steps per second for N in {1, 4, 16} UAVs and J in {100, 1000} devices, and what each option costs.

    python benchmarks/env_throughput.py [--seconds 2] [--repeats 3]            # the default env
    python benchmarks/env_throughput.py --options [--seconds 1] [--repeats 2]  # each option vs the default

Each cell runs whole episodes of the paper config (with ``num_uavs`` and ``num_devices``
overridden) for about ``--seconds`` and keeps the best of ``--repeats`` runs, on one core. Only
``env.step`` is timed. The default table drives the env with random actions drawn ahead from a
seeded generator, and compares each cell's cost per step with the N = 1, J = 100 cell measured in
the same process: the cost should grow no faster than N * J.

``--options`` times every option of issue 16 (docs/model.md) against the default env in the same
process, cell by cell, under two policies: random actions (few hovers) and the V_MR straight line
(a hover every few steps, which is where co-channel interference and association do their work).
Its last column is the option's cost per step as a multiple of the default's; the issue asks for at
most 2x at N = 4, J = 100.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np

from marl_uav.baselines import make_baseline
from marl_uav.envs import UAVNetworkEnv

#: Each option as the config fields it sets; "channels" uses C = N channels.
OPTIONS: dict[str, dict[str, Any]] = {
    "default": {},
    "3d": {"flight": "3d"},
    "nearest": {"association": "nearest"},
    "learned association": {"association": "learned"},
    "co_channel C=1": {"interference": "co_channel"},
    "co_channel C=N learned": {"interference": "co_channel", "channel_choice": "learned", "num_channels": "N"},
    "clustered": {"device_layout": "clustered"},
    "exact release": {"hover_release": "exact"},
}


def make_env(num_uavs: int, num_devices: int, option: dict[str, Any]) -> UAVNetworkEnv:
    fields = {k: (num_uavs if v == "N" else v) for k, v in option.items()}
    return UAVNetworkEnv(num_uavs=num_uavs, num_devices=num_devices, **fields)


def steps_per_second(env: UAVNetworkEnv, policy: str, seconds: float, repeats: int) -> tuple[float, float]:
    """Best-of-``repeats`` env steps/s over whole episodes, each run lasting about ``seconds`` of stepping, and
    the hovers started per step (a hover is the costliest thing a step does)."""
    rng = np.random.default_rng(0)
    space = env.action_space(env.possible_agents[0])
    n = len(env.possible_agents)
    pool = [dict(zip(env.possible_agents, rng.uniform(space.low, space.high, size=(n, space.shape[0]))))
            for _ in range(997)]
    act = make_baseline("vmr", env.config, 0, env) if policy == "vmr" else None
    best, hovers, total = 0.0, 0, 0
    for _ in range(repeats):
        steps, episode, stepping = 0, 0, 0.0
        while stepping < seconds:
            obs, _ = env.reset(seed=episode)
            episode += 1
            while env.agents:
                actions = pool[steps % len(pool)] if act is None else act(obs)
                began = time.perf_counter()
                obs = env.step(actions)[0]
                stepping += time.perf_counter() - began
                steps += 1
                hovers += len(env.started_hovers)
        best = max(best, steps / stepping)
        total += steps
    return best, hovers / total


def default_table(seconds: float, repeats: int) -> None:
    print(f"{'N':>3} {'J':>5} {'steps/s':>10} {'us/step':>9} {'cost x':>7} {'N*J x':>6}")
    base_us = None
    for num_uavs in (1, 4, 16):
        for num_devices in (100, 1000):
            rate, _ = steps_per_second(make_env(num_uavs, num_devices, {}), "random", seconds, repeats)
            us = 1e6 / rate
            base_us = base_us or us
            print(f"{num_uavs:>3} {num_devices:>5} {rate:>10,.0f} {us:>9.1f} {us / base_us:>7.2f} "
                  f"{num_uavs * num_devices / 100:>6.0f}")


def options_table(seconds: float, repeats: int) -> None:
    print("| option | policy | N | J | steps/s | us/step | hovers/step | x default |")
    print("|---|---|---|---|---|---|---|---|")
    for policy in ("random", "vmr"):
        for num_uavs in (1, 4, 16):
            for num_devices in (100, 1000):
                base_us = None
                for name, option in OPTIONS.items():
                    rate, hovers = steps_per_second(make_env(num_uavs, num_devices, option), policy, seconds, repeats)
                    us = 1e6 / rate
                    base_us = base_us or us
                    print(f"| {name} | {policy} | {num_uavs} | {num_devices} | {rate:,.0f} | {us:.1f} | {hovers:.2f} | "
                          f"{us / base_us:.2f} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=None, help="stepping time of one timed run per cell")
    parser.add_argument("--repeats", type=int, default=None, help="runs per cell; the best is kept")
    parser.add_argument("--options", action="store_true", help="time each option against the default")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    if args.options:
        options_table(args.seconds or 1.0, args.repeats or 2)
    else:
        default_table(args.seconds or 2.0, args.repeats or 3)


if __name__ == "__main__":
    main()
