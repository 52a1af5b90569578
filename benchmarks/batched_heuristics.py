"""The multi-UAV report's heuristics one mission at a time and as batched missions: same figures, and the wall-clock.

    python benchmarks/batched_heuristics.py --out ~/b51/heuristics      # resumes; writes the doc at the end
    python benchmarks/batched_heuristics.py --out ~/b51/heuristics --cells 2   # the first two envs only

For every cell of the multi-UAV report (``benchmarks/multi_uav.py``'s main table and slices), what
``benchmarks/multi_uav.py`` plays as its heuristics, on the 30 evaluation episodes (seeds 10000+): the straight
line's speed sweep (:func:`~marl_uav.baselines.sweep_speeds_mps`), the best line by return, and the assignment
planner at that speed. Two ways, in the same process, each timed:

- *one at a time*: the PettingZoo env, an episode after another (``evaluate`` per speed with the straight line's
  dict policy, ``play`` for the best line and the planner): how the report's heuristics were played before the
  batched env;
- *batched*: every (speed, episode) of the sweep a mission of one :class:`~marl_uav.envs.BatchedUAVNetwork`
  (:func:`~marl_uav.baselines.speed_sweep`), then the 30 episodes of the best line and of the planner as 30
  missions each (:func:`~marl_uav.baselines.play_batched`), as ``benchmarks/multi_uav.py`` plays them now.

Each cell checks that the two ways give the same figures, to the last bit (every speed's mean team metrics and
summed reward vector, every episode's summary of the best line and the planner), and that they are the report's
own (``benchmarks/results/multi_uav/heuristics.json`` and ``baselines.json``, recorded before the batched env
existed). Each cell is recorded in ``--out`` as it ends, so that a stopped run resumes; the table goes to
docs/results/batched-heuristics.md (``--doc``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from marl_uav.baselines import (
    AssignmentPolicy, RewardTotals, StraightLinePolicy, evaluate, play, speed_sweep, sweep_speeds_mps,
)
from marl_uav.config import env_config_from_dict
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment.evaluate import EVALUATION_SEED
from marl_uav.experiment.sweep import load_sweep
from marl_uav.experiment.sweep_report import cache_key
from multi_uav import HEURISTICS, RECORDS, SWEEP_FILES, SWEEPS, main_cells, play_heuristics, reported, slice_cells

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "results" / "batched-heuristics.md"


def one_at_a_time(config: Any, speeds: list[float], episodes: int) -> dict[str, Any]:
    """The speed sweep, the best line and the planner on the PettingZoo env, one episode after another."""
    env = UAVNetworkEnv(config)
    sweep = []
    for speed in speeds:
        totals = RewardTotals()
        team = evaluate(env, StraightLinePolicy(speed, config), episodes, EVALUATION_SEED, totals)["team"]
        sweep.append({"speed_mps": speed, "team": team, "reward_vector": np.mean(totals.episodes, axis=0)})
    best = max(sweep, key=lambda point: point["team"]["return"][0])["speed_mps"]
    planned = UAVNetworkEnv(replace(config, association="learned"))
    return {"sweep": sweep, "best_mps": best,
            "straight line": play(env, StraightLinePolicy(best, config), episodes, EVALUATION_SEED),
            "assignment": play(planned, AssignmentPolicy(planned, best), episodes, EVALUATION_SEED)}


def batched(config: Any, speeds: list[float], episodes: int) -> dict[str, Any]:
    """The same as batched missions, as ``benchmarks/multi_uav.py`` plays them: the sweep in one run, the best
    line's and the planner's episodes in one each."""
    sweep = speed_sweep(config, speeds, episodes, EVALUATION_SEED)
    best = max(sweep, key=lambda point: point["team"]["return"][0])["speed_mps"]
    return {"sweep": sweep, "best_mps": best, **play_heuristics(config, best, episodes)}


def fingerprint(played: dict[str, Any]) -> str:
    """Every figure of a way's results, as exact JSON (floats written with all their digits)."""
    sweep = [{"speed_mps": p["speed_mps"], "team": p["team"], "reward_vector": p["reward_vector"].tolist()}
             for p in played["sweep"]]
    return json.dumps({**played, "sweep": sweep}, sort_keys=True, default=float)


def report_figures(played: dict[str, Any]) -> dict[str, Any]:
    """What ``benchmarks/multi_uav.py`` keeps of a cell's heuristics: the best speed and each episode's metrics."""
    return {"speed_mps": played["best_mps"], "straight line": reported(played["straight line"]),
            "assignment": reported(played["assignment"])}


def run_cell(cell: Any) -> dict[str, Any]:
    config = env_config_from_dict(cell.env, cell.label)
    speeds = sweep_speeds_mps(config)
    start = time.perf_counter()
    slow = one_at_a_time(config, speeds, cell.episodes)
    middle = time.perf_counter()
    fast = batched(config, speeds, cell.episodes)
    end = time.perf_counter()
    return {"label": cell.label, "num_uavs": config.num_uavs, "speeds": len(speeds), "episodes": cell.episodes,
            "one_at_a_time_s": middle - start, "batched_s": end - middle,
            "same": fingerprint(slow) == fingerprint(fast), "recorded_difference": from_records(cell, fast)}


def recorded_key(cell: Any) -> str | None:
    """The key of the cell's heuristics in the records: its env's, or, for a slice recorded before the env config
    gained fields (which changes the key), the entry of the same label."""
    cache = json.loads((RECORDS / HEURISTICS / "heuristics.json").read_text())
    key = cache_key(cell.env, cell.episodes)
    if key in cache:
        return key
    return next((k for k, v in cache.items() if v["label"].endswith(f", {cell.label}")), None)


def from_records(cell: Any, fast: dict[str, Any]) -> float | None:
    """The largest relative difference of the batched run's figures from the recorded ones (None: no record)."""
    key = recorded_key(cell)
    recorded = json.loads((RECORDS / HEURISTICS / "heuristics.json").read_text()).get(key)
    lines = json.loads((RECORDS / HEURISTICS / "baselines.json").read_text()).get(key)
    if recorded is None or lines is None:
        return None
    means = {p["speed_mps"]: {k: m for k, (m, _) in p["team"].items()} for p in fast["sweep"]}
    ours = report_figures(fast)
    named = {name: means[float(name.rsplit("(", 1)[1].removesuffix(" m/s)"))] for name in lines
             if not name.startswith(("vme", "vmr"))}  # V_ME and V_MR are named to 0.1 m/s there
    return max(relative_difference(ours, {k: recorded[k] for k in ours}),
               relative_difference(named, {name: lines[name] for name in named}))


def relative_difference(ours: Any, theirs: Any) -> float:
    """The largest |a - b| / |b| over the numbers of two like-shaped JSON values (NaN against NaN: 0)."""
    a, b = (np.array(_numbers(x), dtype=np.float64) for x in (ours, theirs))
    if a.shape != b.shape:
        return float("inf")
    both_nan = np.isnan(a) & np.isnan(b)
    gap = np.where(both_nan, 0.0, np.abs(a - b) / np.maximum(np.abs(b), 1e-300))
    return float(np.nan_to_num(gap, nan=np.inf).max(initial=0.0))


def _numbers(value: Any) -> list[float]:
    if isinstance(value, dict):
        return [x for k in sorted(value) for x in _numbers(value[k])]
    if isinstance(value, (list, tuple)):
        return [x for v in value for x in _numbers(v)]
    return [float(value)]


def write_doc(path: Path, cells: list[dict[str, Any]], command: str) -> None:
    rows = ["| env | N | missions (speeds x episodes) | one at a time (s) | batched (s) | speed-up | same figures | "
            "the report's figures |", "|---|---|---|---|---|---|---|---|"]
    for c in cells:
        gap = c["recorded_difference"]
        recorded = ("not recorded" if gap is None else "identical" if gap == 0 else
                    f"to rounding ({gap:.1e})" if gap < 1e-12 else f"DIFFER ({gap:.1e})")
        rows.append(f"| {c['label']} | {c['num_uavs']} | {c['speeds']} x {c['episodes']} + 2 x {c['episodes']} | "
                    f"{c['one_at_a_time_s']:.1f} | {c['batched_s']:.1f} | "
                    f"{c['one_at_a_time_s'] / c['batched_s']:.1f}x | {'yes' if c['same'] else 'NO'} | {recorded} |")
    slow, fast = sum(c["one_at_a_time_s"] for c in cells), sum(c["batched_s"] for c in cells)
    text = [
        "# The multi-UAV report's heuristics through the batched env", "",
        f"Written by `{command}` (one process, one core; the two ways timed one after the other in each cell). "
        "For each env of the multi-UAV sweeps ([multi-uav.md](multi-uav.md)): the straight line's speed sweep, "
        "the best line and the assignment planner on the 30 evaluation episodes, played on the PettingZoo env "
        "one episode at a time (as the report's heuristics were played before the batched env) and as missions "
        "of `BatchedUAVNetwork` (as `benchmarks/multi_uav.py` plays them now; docs/batched.md). *Same figures*: "
        "every speed's mean team metrics and summed reward vector and every episode's summary agree to the last "
        "bit; *the report's figures*: the batched run's best speed and per-episode metrics against those of "
        "`benchmarks/results/multi_uav/heuristics.json`, its sweep's means against those of `baselines.json`, "
        "both recorded before the batched env existed: identical, or the largest relative difference of any "
        "figure.", "", *rows, "",
        f"In all: {slow / 60:.1f} min one at a time, {fast / 60:.1f} min batched ({slow / fast:.1f}x).", ""]
    path.write_text("\n".join(text))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="where each cell's record is kept (resumes)")
    parser.add_argument("--cells", type=int, help="only the first CELLS envs")
    parser.add_argument("--doc", type=Path, default=DOC, help=f"the Markdown table (default {DOC.relative_to(ROOT)})")
    args = parser.parse_args()
    sweeps = {name: load_sweep(SWEEPS / name) for name in SWEEP_FILES}
    cells = [*main_cells(RECORDS).values(), *slice_cells(RECORDS, sweeps).values()][: args.cells]  # the report's
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "cells.json"
    done = json.loads(path.read_text()) if path.is_file() else {}
    for k, cell in enumerate(cells, 1):
        key = cache_key(cell.env, cell.episodes)
        if key not in done:
            print(f"[{k}/{len(cells)}] {cell.label}: one at a time, then batched", flush=True)
            done[key] = run_cell(cell)
        elif done[key]["recorded_difference"] is None and recorded_key(cell) is not None:  # a record found since
            config = env_config_from_dict(cell.env, cell.label)
            done[key]["recorded_difference"] = from_records(cell, batched(config, sweep_speeds_mps(config),
                                                                          cell.episodes))
        path.write_text(json.dumps(done, indent=1) + "\n")
        c = done[key]
        print(f"[{k}/{len(cells)}] {c['label']}: {c['one_at_a_time_s']:.1f} s -> {c['batched_s']:.1f} s, same "
              f"{c['same']}, largest relative difference from the records {c['recorded_difference']}", flush=True)
    command = "python benchmarks/batched_heuristics.py --out DIR" + (f" --cells {args.cells}" if args.cells else "")
    labels: dict[str, list[str]] = {}  # two slices may share an env: one row, both labels
    for cell in cells:
        labels.setdefault(cache_key(cell.env, cell.episodes), []).append(cell.label)
    write_doc(args.doc, [{**done[key], "label": " / ".join(names)} for key, names in labels.items()], command)
    print(f"wrote {args.doc}")
    return 0 if all(c["same"] for c in done.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
