"""What the env options of issue 16 change, measured with the baselines: writes docs/results/options.md.

    python benchmarks/env_options.py [--episodes 10] [--out docs/results/options.md]

Two studies on Yu et al.'s static setting (``configs/paper_static.yaml``), every figure the mean over
the same evaluation episodes (seeds 10000, 10001, ...) with a 95 % t-interval:

1. **Slot padding.** A UAV whose upload ends inside a slot idles to the slot's end under
   ``hover_release: slot``. For N in {1, 2, 4, 8, 16} the V_MR straight line is run with both rules, and
   with ``slot`` at smaller slots; the table gives the hover time booked over the upload time.
2. **Association and interference.** For N in {1, 2, 4, 8}, uniform and clustered layouts and
   C in {1, N} channels with ``interference: co_channel``: the V_MR straight line under the paper's
   priority rule, the nearest-device tour and 'learned' association (it scores the candidate of highest
   priority among its K = 8 nearest), and the centralised assignment (``linear_sum_assignment``) over
   the same candidates. Team metrics of SPEC section 4 and their N > 1 additions.
3. **Where interference bites.** Eight UAVs over a single hotspot (``clusters: 1``, 25 m spread), the
   V_MR straight line under the priority rule, at 10 m and (3-D, holding its altitude) at 40 m, where
   the interferers are in line of sight: C = 1 against C = 8 channels.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from marl_uav.baselines import make_baseline
from marl_uav.envs import UAVNetworkEnv

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "paper_static.yaml"
SEED = 10_000
POLICIES = {  # name: (association, baseline)
    "V_MR, priority (paper)": ("priority", "vmr"),
    "V_MR, nearest": ("nearest", "vmr"),
    "V_MR, learned: best of K": ("learned", "vmr"),
    "assignment (centralised)": ("learned", "assign"),
}
METRICS = {"return": "return", "data_collected_mbit": "data (Mbit)", "served": "served",
           "packets_lost": "packets lost", "energy_per_mbit_j": "J/Mbit", "fairness": "Jain",
           "near_collisions": "NC pairs"}


def mean_ci(values: list[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % t-interval."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) < 2:
        return float(x.mean()), float("nan")
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def run(env: UAVNetworkEnv, baseline: str, episodes: int) -> tuple[list[dict[str, float]], list[float]]:
    """Team summaries of ``episodes`` episodes, and each one's hover time booked over its upload time."""
    policy = make_baseline(baseline, env.config, 0, env)
    teams, padding = [], []
    mission_s = env.config.mission_s
    for k in range(episodes):
        obs, _ = env.reset(seed=SEED + k)
        upload_s = 0.0
        while env.agents:
            began = env.mission_time_s
            obs = env.step(policy(obs))[0]
            # A hover starts at the end of the step's slot (the clock may then jump), and only its part
            # inside the mission can be booked.
            start = began + env.config.slot_s
            upload_s += sum(min(h.duration_s, max(mission_s - start, 0.0)) for h in env.started_hovers.values())
        team = env.episode_summary()["team"]
        teams.append(team)
        padding.append(team["hover_time_s"] / upload_s if upload_s else float("nan"))
    return teams, padding


def padding_table(episodes: int) -> list[str]:
    lines = ["| N | hover_release | slot_s | hover time booked / upload time | served |", "|---|---|---|---|---|"]
    for n in (1, 2, 4, 8, 16):
        for release, slot_s in (("slot", 1.0), ("exact", 1.0), ("slot", 0.5), ("slot", 0.25), ("slot", 0.1)):
            env = UAVNetworkEnv(CONFIG, num_uavs=n, hover_release=release, slot_s=slot_s)
            teams, padding = run(env, "vmr", episodes)
            ratio, ci = mean_ci(padding)
            served, served_ci = mean_ci([t["served"] for t in teams])
            lines.append(f"| {n} | {release} | {slot_s:g} | {ratio:.3f} ± {ci:.3f} | {served:.1f} ± {served_ci:.1f} |")
            print(lines[-1], flush=True)
    return lines


def options_table(episodes: int) -> list[str]:
    header = "| N | layout | C | policy | " + " | ".join(METRICS.values()) + " |"
    lines = [header, "|" + "---|" * (4 + len(METRICS))]
    for n in (1, 2, 4, 8):
        for layout in ("uniform", "clustered"):
            for channels in sorted({1, n}):
                for name, (association, baseline) in POLICIES.items():
                    fields: dict[str, Any] = {"num_uavs": n, "device_layout": layout, "association": association}
                    if n > 1:
                        fields |= {"interference": "co_channel", "num_channels": channels}
                    teams, _ = run(UAVNetworkEnv(CONFIG, **fields), baseline, episodes)
                    cells = []
                    for key in METRICS:
                        mean, ci = mean_ci([t[key] for t in teams])
                        cells.append(f"{mean:.4g} ± {ci:.2g}")
                    lines.append(f"| {n} | {layout} | {channels} | {name} | " + " | ".join(cells) + " |")
                    print(lines[-1], flush=True)
    return lines


def hotspot_table(episodes: int) -> list[str]:
    lines = ["| altitude | C | mean hover rate (Mbit/s) | data (Mbit) | served | return |", "|---|---|---|---|---|---|"]
    for altitude_m in (10.0, 40.0):
        for channels in (1, 8):
            env = UAVNetworkEnv(CONFIG, num_uavs=8, device_layout="clustered", clusters=1, cluster_spread_m=25.0,
                                interference="co_channel", num_channels=channels, flight="3d", altitude_m=altitude_m)
            teams, _ = run(env, "vmr", episodes)
            cells = [f"{m:.4g} ± {ci:.2g}" for m, ci in (mean_ci([t[k] for t in teams]) for k in
                                                          ("mean_hover_rate_mbps", "data_collected_mbit", "served", "return"))]
            lines.append(f"| {altitude_m:g} m | {channels} | " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10, help="evaluation episodes per cell")
    parser.add_argument("--out", type=Path, default=Path("docs/results/options.md"))
    args = parser.parse_args()
    if args.episodes < 2:
        parser.error(f"--episodes {args.episodes}: need at least 2 for an interval")
    began = time.perf_counter()
    padding = padding_table(args.episodes)
    options = options_table(args.episodes)
    hotspot = hotspot_table(args.episodes)
    minutes = (time.perf_counter() - began) / 60
    text = f"""# What the env options change, seen through the baselines

Made by `python benchmarks/env_options.py --episodes {args.episodes}` ({minutes:.0f} min on one core) on
`configs/paper_static.yaml` (Yu et al.'s static setting, 100 devices, 600 s missions). Every figure
is the mean over the same {args.episodes} evaluation episodes (seeds {SEED}-{SEED + args.episodes - 1}) ±
the half-width of its 95 % t-interval. No learner is involved: these are the straight-line and
assignment baselines of `marl_uav.baselines`, so the figures say what the options do to the problem,
not what a learner makes of them. docs/model.md describes each option.

## 1. Slot padding: hover time booked over upload time (V_MR straight line)

{chr(10).join(padding)}

## 2. Association and interference (team metrics)

With N > 1 every row uses `interference: co_channel` over C channels (C = 1: all uplinks share one; C = N:
each UAV has its own with `channel_choice: fixed`). "nearest" flies the team's nearest-neighbour tour (the
nearest device not yet served in the round); "learned: best of K" is the straight line that scores
the candidate of highest priority among its K = 8 nearest devices; "assignment" matches all free UAVs to
candidates at once with `scipy.optimize.linear_sum_assignment` (docs/model.md gives its cost).
Return: the team's w . r with w = [100, 100, 5, 1]; J/Mbit: flight and hover energy per Mbit collected;
Jain: Jain's fairness index over the data collected from each device; NC pairs: near-collision pairs.

{chr(10).join(options)}

## 3. Where interference bites: eight UAVs over one hotspot (V_MR, priority rule)

`device_layout: clustered` with `clusters: 1`, `cluster_spread_m: 25`, N = 8, `interference: co_channel`;
at 40 m the UAVs fly in 3-D and hold their altitude (`altitude_m: 40`).

{chr(10).join(hotspot)}
"""
    args.out.write_text(text)
    print(f"wrote {args.out} in {minutes:.1f} min")


if __name__ == "__main__":
    main()
