"""Issue 49: where the offered data goes at N = 1, and what 1.10x the best heuristic would ask of a policy.

    python benchmarks/association_headroom.py            # writes benchmarks/results/association/headroom.json

On the two N = 1 cells of ``benchmarks/association.py`` (``configs/association.yaml``, the same 30 evaluation
episodes) it plays two planners that share nothing but the straight flight at V_max: the data-greedy planner (the
best heuristic of both cells) and a cyclic tour (each device once in the order of a 2-opt tour of the devices'
positions at reset, over and over: the shortest way to visit every device, blind to the buffers). For each it
splits the offered data into what was collected, what the buffers still hold at the end and what overflowed, and
counts the seconds a visit costs. ``benchmarks/association.py``'s report reads the record.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from association import CONFIG, RECORDS, cell_env, offered  # noqa: E402
from choice_study import EPISODES, write_json  # noqa: E402

from marl_uav.baselines import DataGreedyPolicy  # noqa: E402
from marl_uav.config import EnvConfig  # noqa: E402
from marl_uav.envs import UAVNetworkEnv  # noqa: E402
from marl_uav.envs.choices import Choices, ChoicesConfig  # noqa: E402
from marl_uav.experiment.choice_train import load_choice_experiment  # noqa: E402
from marl_uav.experiment.evaluate import EVALUATION_SEED  # noqa: E402
from marl_uav.physics import data_bits  # noqa: E402

LAYOUTS = ("uniform", "clustered")
POLICIES = ("data-greedy at V_max", "cyclic tour at V_max")


def tour_order(points_m: np.ndarray, start_m: np.ndarray) -> list[int]:
    """A closed tour of ``points_m`` (J, 2): nearest neighbour from the point nearest ``start_m``, then
    :func:`two_opt`."""
    left = list(range(len(points_m)))
    order = [left.pop(int(np.argmin(((points_m - start_m) ** 2).sum(axis=1))))]
    while left:
        gap = points_m[left] - points_m[order[-1]]
        order.append(left.pop(int(np.argmin((gap * gap).sum(axis=1)))))
    return two_opt(points_m, order)


def two_opt(points_m: np.ndarray, order: list[int]) -> list[int]:
    """The closed tour ``order`` of ``points_m`` with two of its edges exchanged (a stretch reversed) until no
    exchange shortens it; its first point stays first."""
    order = list(order)

    def length(a: int, b: int) -> float:
        return float(np.hypot(*(points_m[a] - points_m[b])))

    improved = True
    while improved:
        improved = False
        for i in range(1, len(order) - 1):
            for j in range(i + 1, len(order)):
                a, b, c, d = order[i - 1], order[i], order[j], order[(j + 1) % len(order)]
                if length(a, c) + length(b, d) < length(a, b) + length(c, d) - 1e-9:
                    order[i:j + 1] = order[i:j + 1][::-1]
                    improved = True
    return order


def play(policy: str, config: EnvConfig, seed: int) -> dict[str, float]:
    """One episode of ``policy`` at N = 1: the episode's team metrics and the data its buffers hold at the end."""
    if policy.startswith("data-greedy"):
        env = UAVNetworkEnv(config)
        planner = DataGreedyPolicy(env, config.max_speed_mps)
        obs, _ = env.reset(seed=seed)
        while env.agents:
            obs, *_ = env.step(planner(obs))
        raw = env
    else:
        env = Choices(UAVNetworkEnv(config), ChoicesConfig(speeds_mps=(config.max_speed_mps,)))
        raw = env.unwrapped
        env.reset(seed=seed)
        order = tour_order(raw.device_positions_m, raw.uav_positions_m[0])
        visit = 0
        while env.agents:
            row = raw.candidates[0].tolist()
            env.step({raw.possible_agents[0]: row.index(order[visit % len(order)])})
            visit += 1
    team = raw.episode_summary()["team"]
    cap, full = config.buffer_capacity_packets, config.full_buffer_bits
    return {"data_collected_mbit": team["data_collected_mbit"],
            "held_at_end_mbit": float(data_bits(raw.buffers_packets, cap, full).sum()) / 1e6,
            "overflow_mbit": float(data_bits(np.asarray(team["packets_lost"]), cap, full)) / 1e6,
            "visits": team["served"], "flight_time_s": team["flight_time_s"], "hover_time_s": team["hover_time_s"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--records", type=Path, default=RECORDS)
    parser.add_argument("--episodes", type=int, default=EPISODES)
    args = parser.parse_args(argv)
    experiment = load_choice_experiment(CONFIG)
    seeds = range(EVALUATION_SEED, EVALUATION_SEED + args.episodes)
    record: dict[str, Any] = {}
    for layout in LAYOUTS:
        config = cell_env(experiment, 1, layout)
        if config.candidates_k < config.num_devices:
            raise SystemExit(f"candidates_k = {config.candidates_k}: the tour flies to any of the "
                             f"{config.num_devices} devices, so every device must be a candidate")
        cell: dict[str, Any] = {"offered_mbit": offered(config, seeds)}
        for policy in POLICIES:
            start = time.perf_counter()
            cell[policy] = [play(policy, config, seed) for seed in seeds]
            data = np.mean([r["data_collected_mbit"] for r in cell[policy]])
            print(f"N1-{layout} {policy}: {data:.1f} Mbit ({time.perf_counter() - start:.0f} s)", flush=True)
        record[f"N1-{layout}"] = cell
    write_json(args.records / "headroom.json", record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
