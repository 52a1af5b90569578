"""Env steps per second for N in {1, 4, 16} UAVs and J in {100, 1000} devices, and what each option costs.

    python benchmarks/env_throughput.py [--seeds 3] [--rounds 4]                     # the default env
    python benchmarks/env_throughput.py --options [--seeds 3] [--rounds 4] \
        [--uavs 1,4,16] [--devices 100,1000]                                      # each option vs the default
    python benchmarks/env_throughput.py --batched [--batches 1,64,1024,4096] \
        [--uavs 1,4,16] [--devices 100,1000] [--seconds 1.0]                      # the batched env vs the env

Each cell runs whole episodes of the paper config (with ``num_uavs`` and ``num_devices``
overridden), ``--seeds`` episodes ``--rounds`` times each, on one core, and the cells of a table take
turns (see :func:`interleaved_us_per_step`). Only
``env.step`` is timed. The default table drives the env with random actions drawn ahead from a
seeded generator, and compares each cell's cost per step with the N = 1, J = 100 cell measured in
the same process: the cost should grow no faster than N * J.

``--options`` times every option of issue 16 (docs/model.md) against the default env in the same
process, cell by cell, under two policies: random actions (few hovers) and the V_MR straight line
(a hover every few steps, which is where co-channel interference and association do their work).
The envs of a cell take turns, episode by episode, and each keeps its fastest run of every episode
(see :func:`interleaved_us_per_step`): this machine's speed drifts by 20 % over seconds, more than
some of the differences measured. Its last column is the option's cost per step as a multiple of
the default's; the issue asks for at most 2x at N = 4, J = 100.

``--batched`` times :class:`~marl_uav.envs.BatchedUAVNetwork` at B missions beside the PettingZoo env in the same
process, in UAV-steps per second (steps x missions x N; a mission's auto-reset step is not counted) on one core,
under random actions and the V_MR straight line (towards each UAV's target, from its observation). Each cell runs
``--seconds`` of steps after a warm-up, and at least 256 steps (the missions draw their blocks of arrivals on the
same step, once every 256); its last columns are the batched env's UAV-steps/s as a multiple of the
PettingZoo env's at the same N, J and policy (issue 51 asks for 30x at B = 1024, N = 4, J = 100, and no loss at
B = 1) and the memory of a mission's arrays. The PettingZoo env is timed before and after the batched cells of its
N, J and policy and keeps the faster: the machine's speed drifts over the seconds between them.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np

from marl_uav.baselines import baseline_speed_mps, make_baseline
from marl_uav.envs import BatchedUAVNetwork, UAVNetworkEnv
from marl_uav.envs.batched import ARRIVAL_BLOCK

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
    "batteries + ages": {"battery_j": 200_000.0, "ages": True},
}


def make_env(num_uavs: int, num_devices: int, option: dict[str, Any]) -> UAVNetworkEnv:
    fields = {k: (num_uavs if v == "N" else v) for k, v in option.items()}
    return UAVNetworkEnv(num_uavs=num_uavs, num_devices=num_devices, **fields)


def action_pool(env: UAVNetworkEnv) -> list[dict[str, np.ndarray]]:
    """Random joint actions drawn ahead from a seeded generator, so that drawing them is not timed."""
    rng = np.random.default_rng(0)
    space = env.action_space(env.possible_agents[0])
    n = len(env.possible_agents)
    return [dict(zip(env.possible_agents, rng.uniform(space.low, space.high, size=(n, space.shape[0]))))
            for _ in range(997)]


def time_episode(env: UAVNetworkEnv, seed: int, policy: str, pool: list, act: Any) -> tuple[float, int, int]:
    """Seconds spent in ``env.step`` over one episode, its steps and the hovers started in it."""
    steps, hovers, stepping = 0, 0, 0.0
    obs, _ = env.reset(seed=seed)
    while env.agents:
        actions = pool[steps % len(pool)] if policy == "random" else act(obs)
        began = time.perf_counter()
        obs = env.step(actions)[0]
        stepping += time.perf_counter() - began
        steps += 1
        hovers += len(env.started_hovers)
    return stepping, steps, hovers


def interleaved_us_per_step(envs: dict[Any, UAVNetworkEnv], policy: str, seeds: int, rounds: int
                            ) -> dict[Any, tuple[float, float]]:
    """Each env's cost per step (us) and hovers per step, timed in turns: every round runs episode ``seed`` of
    every env one after the other, for ``rounds`` rounds over ``seeds`` seeds. An env's cost is the mean over
    the seeds of its fastest episode of each seed. On a shared machine the speed drifts over seconds; taking
    turns exposes every env to the same drift, and the fastest repeat of an episode is the least disturbed."""
    pools = {name: action_pool(env) for name, env in envs.items()}
    acts = {name: make_baseline("vmr", env.config, 0, env) if policy == "vmr" else None for name, env in envs.items()}
    fastest: dict[Any, list[float]] = {name: [np.inf] * seeds for name in envs}
    hovers: dict[Any, list[float]] = {name: [0.0] * seeds for name in envs}
    for r in range(rounds * seeds):
        seed = r % seeds
        for name, env in envs.items():
            took, steps, n_hovers = time_episode(env, seed, policy, pools[name], acts[name])
            fastest[name][seed] = min(fastest[name][seed], 1e6 * took / steps)
            hovers[name][seed] = n_hovers / steps
    return {name: (float(np.mean(fastest[name])), float(np.mean(hovers[name]))) for name in envs}


def default_table(seeds: int, rounds: int) -> None:
    print(f"{'N':>3} {'J':>5} {'steps/s':>10} {'us/step':>9} {'cost x':>7} {'N*J x':>6}")
    cells = {(n, j): make_env(n, j, {}) for n in (1, 4, 16) for j in (100, 1000)}
    cost = interleaved_us_per_step(cells, "random", seeds, rounds)
    base_us = cost[(1, 100)][0]
    for (num_uavs, num_devices), (us, _) in cost.items():
        print(f"{num_uavs:>3} {num_devices:>5} {1e6 / us:>10,.0f} {us:>9.1f} {us / base_us:>7.2f} "
              f"{num_uavs * num_devices / 100:>6.0f}")


def options_table(uavs: list[int], devices: list[int], seeds: int, rounds: int) -> None:
    print("| option | policy | N | J | steps/s | us/step | hovers/step | x default |")
    print("|---|---|---|---|---|---|---|---|")
    for policy in ("random", "vmr"):
        for num_uavs in uavs:
            for num_devices in devices:
                envs = {name: make_env(num_uavs, num_devices, option) for name, option in OPTIONS.items()}
                cost = interleaved_us_per_step(envs, policy, seeds, rounds)
                base_us = cost["default"][0]
                for name, (us, hovers) in cost.items():
                    print(f"| {name} | {policy} | {num_uavs} | {num_devices} | {1e6 / us:,.0f} | {us:.1f} | "
                          f"{hovers:.2f} | {us / base_us:.2f} |", flush=True)


def heading(obs: np.ndarray, speed_fraction: float, area_m: tuple[float, float]) -> np.ndarray:
    """(..., 2) actions that fly at ``speed_fraction`` of V_max towards each UAV's target, from observations."""
    yaw = np.arctan2(obs[..., 1] * area_m[1], obs[..., 0] * area_m[0]) / np.pi
    return np.stack((np.full(yaw.shape, speed_fraction), yaw), axis=-1)


def uav_steps_per_s(step: Any, first_obs: np.ndarray, policy: str, pool: np.ndarray, speed: float,
                    area_m: tuple[float, float], seconds: float, count: Any) -> float:
    """UAV-steps per second of ``step`` (actions -> obs) over ``seconds`` of stepping after a warm-up, and over at
    least one block of arrivals (all missions draw theirs on the same step); only the steps are timed; ``count(k)``
    is how many UAV-steps the k-th step made."""
    obs, stepping, done, k = first_obs, 0.0, 0, 0
    while stepping < seconds or k < 5 + ARRIVAL_BLOCK:  # whole blocks of arrivals: one draw per 256 slots
        actions = pool[k % len(pool)] if policy == "random" else heading(obs, speed, area_m)
        began = time.perf_counter()
        obs = step(actions)
        took = time.perf_counter() - began
        if k >= 5:  # warm-up: first calls and first blocks of draws
            stepping += took
            done += count(k)
        k += 1
    return done / stepping


def batched_table(batches: list[int], uavs: list[int], devices: list[int], seconds: float) -> None:
    print("| policy | N | J | env UAV-steps/s | B | batched UAV-steps/s | x env | memory/mission |")
    print("|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for policy in ("random", "vmr"):
        for num_uavs in uavs:
            for num_devices in devices:
                env = make_env(num_uavs, num_devices, {})
                cfg = env.config
                speed = baseline_speed_mps("vmr", cfg) / cfg.max_speed_mps
                area = (cfg.area_width_m, cfg.area_height_m)
                agents = env.possible_agents
                pool = rng.uniform([0.0, -1.0], [1.0, 1.0], size=(97, num_uavs, 2))

                def single(actions: np.ndarray) -> np.ndarray:
                    if not env.agents:
                        env.reset()
                    obs = env.step(dict(zip(agents, actions)))[0]
                    return np.stack([obs[a] for a in agents]) if obs else np.zeros((num_uavs, 6 + 2 * (num_uavs - 1)))

                def pettingzoo() -> float:
                    obs, _ = env.reset(seed=0)
                    return uav_steps_per_s(single, np.stack([obs[a] for a in agents]), policy, pool, speed, area,
                                           seconds, lambda k: num_uavs)

                base = pettingzoo()
                rates = {}
                for b in batches:
                    batched = BatchedUAVNetwork(cfg, num_envs=b)
                    wide = rng.uniform([0.0, -1.0], [1.0, 1.0], size=(7, b, num_uavs, 2))
                    restarting = np.zeros(b, dtype=bool)
                    counts: list[int] = []

                    def many(actions: np.ndarray) -> np.ndarray:
                        obs, _, _, trunc, _ = batched.step(actions)
                        counts.append(int((~restarting).sum()) * num_uavs)
                        restarting[:] = trunc[:, 0]
                        return obs

                    first, _ = batched.reset(seed=0)
                    rates[b] = (uav_steps_per_s(many, first, policy, wide, speed, area, seconds, lambda k: counts[k]),
                                batched.memory_bytes() / b / 1024)
                base = max(base, pettingzoo())  # timed before and after the batched cells: the faster of the two
                for b, (rate, memory_kb) in rates.items():
                    print(f"| {policy} | {num_uavs} | {num_devices} | {base:,.0f} | {b} | {rate:,.0f} | "
                          f"{rate / base:.1f} | {memory_kb:,.0f} KB |", flush=True)


def sizes(text: str) -> list[int]:
    """A comma-separated list of positive integers (``--uavs 1,4,16``)."""
    try:
        values = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of integers") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: every size must be >= 1")
    return values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--options", action="store_true", help="time each option against the default")
    parser.add_argument("--seeds", type=int, default=3, help="episodes (seeds) per cell")
    parser.add_argument("--rounds", type=int, default=4, help="timed repeats of each episode; the fastest is kept")
    parser.add_argument("--batched", action="store_true", help="time the batched env beside the env")
    parser.add_argument("--uavs", type=sizes, default=[1, 4, 16], help="--options, --batched: the N of the cells")
    parser.add_argument("--devices", type=sizes, default=[100, 1000], help="--options, --batched: the J of the cells")
    parser.add_argument("--batches", type=sizes, default=[1, 64, 1024, 4096], help="--batched: the B of the cells")
    parser.add_argument("--seconds", type=float, default=1.0, help="--batched: seconds of stepping per cell")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    if args.batched:
        batched_table(args.batches, args.uavs, args.devices, args.seconds)
    elif args.options:
        options_table(args.uavs, args.devices, args.seeds, args.rounds)
    else:
        default_table(args.seeds, args.rounds)


if __name__ == "__main__":
    main()
