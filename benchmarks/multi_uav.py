"""Issue 17's multi-UAV experiments: runs their sweeps, plays the heuristics and writes docs/results/multi-uav.md.

    python benchmarks/multi_uav.py --out ~/sweeps                # run what is not recorded yet, then write the report
    python benchmarks/multi_uav.py --report-only                 # the report from the records alone
    python benchmarks/multi_uav.py --report-only --recordings ~/recordings/multi_uav   # and the Rerun recordings
    python benchmarks/multi_uav.py --heuristics-only             # play every cell's heuristics, trained or not

The sweeps (configs/sweeps/, each resumable with the same command) are

- ``multi_uav_n1.yaml``: issue 15's N = 1 preset over clustered devices (the N = 1 uniform cell is the paper_tuned
  group of ``learners_n1.yaml``, the same env, seeds and evaluation episodes);
- ``multi_uav_main.yaml``: issue 15's N > 1 preset (MADDPG) at N = 2, 4 and 8 over uniform and clustered devices;
- ``multi_uav_slices.yaml``: at N = 4 over clustered devices, one thing changed at a time: the association rule,
  interference and the channel choice, the learner, 3-D flight.

As in ``benchmarks/learners.py``, each finished trial is kept as a record in ``benchmarks/results/<sweep>/`` (in
git), so that the sweeps may span machines; the report is written from the records alone. The heuristics of
every cell, played on the same 30 evaluation episodes (seeds 10000+), are kept beside them in
``benchmarks/results/multi_uav/heuristics.json``: the straight line at the best constant speed of a sweep (0.5-m/s
steps, V_ME, V_MR and V_max; picked on those episodes, which favours it) and the centralised assignment baseline
(:class:`~marl_uav.baselines.AssignmentPolicy`) at that speed, on the cell's env with association 'learned' (the
planner sets the targets through the candidates' scores). They need no learner: ``--heuristics-only`` plays them
for every env the sweep files train on, so that they may run beside the trials rather than after the last one.

Learners are given as the IQM over seeds of each seed's mean over the evaluation episodes, with rliable's 95 %
stratified-bootstrap interval over seeds; heuristics, deterministic policies, as the mean over the episodes with
the percentile-bootstrap interval over episodes (scipy's, vectorised: the report holds hundreds of them).
``--recordings DIR`` writes, for each N over clustered devices (the slices' layout), a Rerun recording of one
evaluation episode of the learner (its lowest seed whose run directory the machine still holds) and of the
heuristic with the higher return, and a PNG of the learner's map half-way through the mission into docs/img.
Needs the ``sweep`` extra (rliable, matplotlib).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from marl_uav.baselines import AssignmentPolicy, Policy, StraightLinePolicy, play, play_batched
from marl_uav.config import ConfigError, EnvConfig, env_config_from_dict
from marl_uav.envs import BatchedUAVNetwork, UAVNetworkEnv
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.evaluate import EVALUATION_SEED
from marl_uav.experiment.sweep import Sweep, load_sweep
from marl_uav.experiment.sweep_report import (
    baselines_for, best_line, cache_key, format_estimate, format_number, group_key, group_trials,
    interval_estimates, mean_interval, trial_axes,
)
from marl_uav.physics import data_bits, offered_bits
from marl_uav.viz.raster import draw_frame
from study import IMAGES, benchmark_parser, deadlines, read_records, run_and_record, validation_curve

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = ROOT / "configs" / "sweeps"
RECORDS = ROOT / "benchmarks" / "results"
SLICES_FILE = "multi_uav_slices.yaml"
SWEEP_FILES = ("multi_uav_n1.yaml", "multi_uav_main.yaml", SLICES_FILE)
N1_UNIFORM = ("learners_n1", "config=paper_tuned")  # records folder and group of the N = 1 uniform cell
HEURISTICS = "multi_uav"  # the records folder of the heuristics (and of their speed sweeps' baselines.json)
UAV_COUNTS = (1, 2, 4, 8)
LAYOUTS = ("uniform", "clustered")
METHODS = ("learner", "straight line", "assignment")
METRICS = {"return": "team return", "data_collected_mbit": "data collected (Mbit)", "packets_lost": "packets lost",
           "energy_per_mbit_j": "energy per Mbit (J)", "fairness": "fairness (Jain)",
           "near_collisions": "near-collision pairs"}
SCALING_GOAL = 0.85  # point 3: team data at N >= this times N times the N = 1 figure, until the network saturates
#: The network is saturated where the team loses less than this share of the data the devices offer to full
#: buffers: every buffer is emptied before it fills, so another UAV finds emptier buffers, not more data.
SATURATED_LOSS = 0.05
SEEDS = 5
FRAME_AT_S = 300.0  # the map of the PNGs: half-way through the 600-s mission
RECORDED_LAYOUT = "clustered"  # the layout of the recordings and PNGs: the slices' layout
RECORDED_RUNS = "recorded_runs.json"  # in the HEURISTICS folder: the run each N's learner recording and PNG are of
#: In the HEURISTICS folder, kept by hand: runs trained for this study that no record counts (dropped, or trained
#: again), each with its run directory's minutes (records.run_minutes) and why.
UNCOUNTED_RUNS = "uncounted_runs.json"


@dataclass(frozen=True)
class Cell:
    """One env and the learner's records on it: a cell of the main table (``n``, ``layout``) or a slice."""

    label: str
    env: dict[str, Any]
    records: tuple[dict[str, Any], ...]
    episodes: int


def offered_mbit(config: EnvConfig, episodes: int) -> float:
    """The data the devices offer over a mission (:func:`~marl_uav.physics.offered_bits`), mean over the evaluation
    episodes: the ceiling of what any number of UAVs can collect."""
    env = UAVNetworkEnv(config)
    bits = []
    for k in range(episodes):
        env.reset(seed=EVALUATION_SEED + k)
        bits.append(offered_bits(env.buffers_packets, env.arrival_rates_pps, config.mission_s,
                                 config.buffer_capacity_packets, config.full_buffer_bits))
    return float(np.mean(bits)) / 1e6


def play_heuristics(config: EnvConfig, speed_mps: float, episodes: int) -> dict[str, list[dict]]:
    """The straight line at ``speed_mps`` and the assignment baseline at that speed (on ``config`` with association
    'learned'), each over the evaluation episodes as the missions of one batched run: their episode summaries."""
    seeds = [EVALUATION_SEED + k for k in range(episodes)]
    planned = BatchedUAVNetwork(replace(config, association="learned"), episodes)
    runs = {"straight line": play_batched(BatchedUAVNetwork(config, episodes), StraightLinePolicy(speed_mps, config).act,
                                          seeds),
            "assignment": play_batched(planned, AssignmentPolicy(planned, speed_mps).act, seeds)}
    return runs


def reported(summaries: list[dict]) -> list[dict[str, float]]:
    """The team metrics the report keeps of each episode's summary."""
    return [{m: s["team"][m] for m in METRICS} for s in summaries]


def heuristics(folder: Path, cell: Cell) -> dict[str, Any]:
    """The straight line at the best speed of the cell's speed sweep and the assignment baseline at that speed, each
    over the cell's evaluation episodes (per episode, the reported metrics), the data the devices offer, and the
    minutes it took; cached in ``folder/heuristics.json`` by env and episodes."""
    path = folder / "heuristics.json"
    cache = json.loads(path.read_text()) if path.is_file() else {}
    key = cache_key(cell.env, cell.episodes)
    if key not in cache:
        start = time.perf_counter()
        print(f"heuristics of {cell.label}: a speed sweep, then the best line and the assignment", flush=True)
        folder.mkdir(parents=True, exist_ok=True)
        speed = best_line(baselines_for(folder, cell.env, cell.episodes))[0]
        config = env_config_from_dict(cell.env, f"the records of {cell.label}")
        cache[key] = {"label": cell.label, "speed_mps": speed,
                      "offered_mbit": offered_mbit(config, cell.episodes),
                      **{name: reported(runs) for name, runs in play_heuristics(config, speed, cell.episodes).items()},
                      "minutes": (time.perf_counter() - start) / 60}
        path.write_text(json.dumps(cache, indent=1) + "\n")
    return cache[key]


_FIGURES: dict[tuple[str, str], dict[str, tuple[float, float, float] | None]] = {}


def estimates(cell: Cell, played: dict[str, Any], metric: str) -> dict[str, tuple[float, float, float] | None]:
    """Each method's figure of ``metric`` in ``cell``: the learner's IQM over seeds, a heuristic's mean over
    episodes, each with its 95 % interval (None: no record yet). Bootstrapped once per cell and metric."""
    key = (cell.label, metric)
    if key not in _FIGURES:
        learner = np.array([r["results"]["latest"][metric] for r in cell.records])
        figures: dict[str, tuple[float, float, float] | None] = {
            "learner": interval_estimates(learner)["iqm"] if len(learner) else None}
        for name in METHODS[1:]:
            figures[name] = mean_interval(np.array([e[metric] for e in played[name]]))
        _FIGURES[key] = figures
    return _FIGURES[key]


def _cell_text(estimate: tuple[float, float, float] | None, seeds: int | None = None) -> str:
    if estimate is None:
        return "-"
    if seeds is None or seeds >= SEEDS:
        return format_estimate(estimate)
    return format_estimate(estimate) + (" (1 seed)" if seeds == 1 else f" ({seeds} seeds)")


def metrics_table(rows: list[tuple[str, Cell, dict[str, Any], tuple[str, ...]]]) -> list[str]:
    """A table of every metric: a row per (row label, method) for the methods each row names."""
    lines = ["| cell | method | " + " | ".join(METRICS.values()) + " |", "|---|---|" + "---|" * len(METRICS)]
    for label, cell, played, methods in rows:
        figures = {metric: estimates(cell, played, metric) for metric in METRICS}
        for method in methods:
            seeds = len(cell.records) if method == "learner" else None
            lines.append(f"| {label} | {method} | "
                         + " | ".join(_cell_text(figures[m][method], seeds) for m in METRICS) + " |")
    return lines + [""]


#: The metrics the learner is weighed against each heuristic on, each with the sign of "better" and a short name: the
#: return it is trained on, the data it is for, and the energy that data costs.
VERDICT_METRICS = {"return": (1, "return"), "data_collected_mbit": (1, "data"), "energy_per_mbit_j": (-1, "J/Mbit")}
VERDICT_MARKS = {"better": "**better**", "worse": "*worse*", "level": "level", "undefined": "undefined"}


def side(metric: str, ours: tuple[float, float], theirs: tuple[float, float]) -> str:
    """"better", "worse" or "level": the interval ``ours`` lies wholly on the better side of ``theirs`` (a point is
    an interval of one value) on ``metric``, wholly on the worse side, or they overlap; "undefined" where either is
    (the energy per Mbit of a policy that collected nothing)."""
    if np.isnan([*ours, *theirs]).any():
        return "undefined"
    sign = VERDICT_METRICS[metric][0]
    (our_low, our_high), (their_low, their_high) = sorted(sign * v for v in ours), sorted(sign * v for v in theirs)
    return "better" if our_low > their_high else "worse" if our_high < their_low else "level"


def difference(point: float, base: float) -> str:
    """``point - base``, and in % of ``base`` where it is positive; "-" where either is undefined."""
    if np.isnan([point, base]).any():
        return "-"
    share = f" ({100 * (point - base) / base:+.1f} %)" if base > 0 else ""
    return f"{format_number(point - base)}{share}"


def verdict(cell: Cell, played: dict[str, Any], metric: str, heuristic: str) -> tuple[str, str]:
    """The learner against ``heuristic`` on ``metric``: "better", "worse" or "level" (the learner's 95 % interval
    over seeds lies on the better side of the heuristic's mean, on the worse side, or spans it) and the difference
    of the learner's IQM and that mean; the cell has learner records."""
    figures = estimates(cell, played, metric)
    point, low, high = figures["learner"]
    other = figures[heuristic][0]
    return side(metric, (low, high), (other, other)), difference(point, other)


def verdict_section(cells: list[Cell], played: dict[str, dict]) -> list[str]:
    """A table of the learner against each heuristic in every cell with learner records on VERDICT_METRICS, and a
    count per metric."""
    pairs = [(metric, heuristic) for metric in VERDICT_METRICS for heuristic in METHODS[1:]]
    lines = ["In each cell, the learner's IQM over seeds less the heuristic's mean over the same episodes (in % of it "
             "where that mean is positive), marked **better** or *worse* where the learner's 95 % interval over seeds "
             "lies wholly on one side of that mean, and level where it spans it (the heuristic's own interval over "
             "episodes is in the tables above). Higher is better for the return and the data, lower for the energy "
             "per Mbit.", "",
             "| cell | " + " | ".join(f"{VERDICT_METRICS[m][1]} vs {h}" for m, h in pairs) + " |",
             "|---|" + "---|" * len(pairs)]
    counts = {pair: dict.fromkeys(VERDICT_MARKS, 0) for pair in pairs}
    for cell in (cell for cell in cells if cell.records):
        texts = []
        for metric, heuristic in pairs:
            word, difference = verdict(cell, played[cell.label], metric, heuristic)
            counts[metric, heuristic][word] += 1
            texts.append(f"{VERDICT_MARKS[word]}, {difference}")
        lines.append(f"| {cell.label} | " + " | ".join(texts) + " |")
    lines.append("")
    for metric, heuristic in pairs:
        tally = counts[metric, heuristic]
        undefined = f", undefined in {tally['undefined']}" if tally["undefined"] else ""
        lines.append(f"- {METRICS[metric]} against the {heuristic}: better in {tally['better']}, level in "
                     f"{tally['level']}, worse in {tally['worse']}{undefined} of {sum(tally.values())} cells")
    return lines + [""]


def hovers_of(cell: Cell) -> tuple[float, float]:
    """The learner's hovers a mission and the data a hover brings (Mbit), each the mean over the cell's seeds."""
    hovers = float(np.mean([r["results"]["latest"]["served"] for r in cell.records]))
    mbit = float(np.mean([r["results"]["latest"]["data_collected_mbit"] for r in cell.records]))
    return hovers, mbit / hovers if hovers else float("nan")


def slice_effect_section(main: Cell, slices: list[Cell], played: dict[str, dict]) -> list[str]:
    """What each slice's one change does: its learner against the main cell's learner (the IQMs' difference, marked
    where the two 95 % intervals over seeds are disjoint), and the straight line's data against the main cell's line
    (the change's effect on a policy that does not learn). A learner whose return rose while its data fell farms the
    per-hover rewards where it also hovers more: flagged, with its hovers and the data a hover brings."""
    def learner(cell: Cell, metric: str) -> tuple[float, float, float]:
        return estimates(cell, played[cell.label], metric)["learner"]

    def change(cell: Cell, metric: str) -> tuple[str, str]:
        (point, low, high), (base, base_low, base_high) = learner(cell, metric), learner(main, metric)
        word = side(metric, (low, high), (base_low, base_high))
        return word, f"{VERDICT_MARKS[word]}, {difference(point, base)}"

    line_base = estimates(main, played[main.label], "data_collected_mbit")["straight line"][0]
    lines = ["Each slice against the main cell: its learner's IQM less the main cell learner's (in % of it where that "
             "is positive), marked **better** or *worse* where their 95 % intervals over seeds are disjoint, level "
             "where they overlap; and the straight line's data less the main cell line's, the change's effect on a "
             "policy that does not learn (none where the slice changes only the learner).", "",
             "| slice | seeds | return | data | J/Mbit | line's data | hovers (Mbit a hover) |",
             "|---|---|---|---|---|---|---|"]
    main_hovers, main_per_hover = hovers_of(main)
    farms = []
    for cell in (cell for cell in slices if cell.records):
        (ret_word, ret), (data_word, data), (_, energy) = (change(cell, m) for m in VERDICT_METRICS)
        line = estimates(cell, played[cell.label], "data_collected_mbit")["straight line"][0] - line_base
        line_text = "-" if cell.env == main.env else f"{line:+.1f} ({100 * line / line_base:+.1f} %)"
        hovers, mbit = hovers_of(cell)
        lines.append(f"| {cell.label} | {len(cell.records)} | {ret} | {data} | {energy} | {line_text} | "
                     f"{hovers:.0f} ({mbit:.3g}) |")
        if ret_word == "better" and data_word == "worse" and hovers > main_hovers:
            farms.append(f"- {cell.label}: the learner's return rose while its data fell, over more hovers: "
                         f"{hovers:.0f} a mission of {mbit:.3g} Mbit each, where the main cell's learner makes "
                         f"{main_hovers:.0f} of {main_per_hover:.3g}. It farms the per-hover rewards (r_aux pays +500 "
                         "a hover whatever the data) rather than collect.")
    return lines + [""] + (farms + [""] if farms else [])


def n1_uniform_trials(records: Path) -> list[dict[str, Any]]:
    """The records of the N = 1 uniform cell: issue 15's runs of the N = 1 preset (N1_UNIFORM)."""
    folder, group = N1_UNIFORM
    return group_trials(list(read_records(records / folder).values())).get(group, [])


def main_cells(records: Path) -> dict[tuple[int, str], Cell]:
    """The main table's cells by (N, layout), from the records of the three sweeps that make it."""
    trials = [*read_records(records / "multi_uav_n1").values(), *read_records(records / "multi_uav_main").values(),
              *n1_uniform_trials(records)]
    by_cell: dict[tuple[int, str], list[dict[str, Any]]] = {}
    for trial in trials:
        by_cell.setdefault((trial["env"]["num_uavs"], trial["env"]["device_layout"]), []).append(trial)
    return {key: Cell(f"N = {key[0]}, {key[1]}", members[0]["env"], tuple(members), members[0]["episodes"])
            for key, members in sorted(by_cell.items())}


def slice_cells(records: Path, sweeps: dict[str, Sweep]) -> dict[str, Cell]:
    """The slices by the axes that set them apart from the main cell at N = 4 over clustered devices, in the sweep
    file's order, each with the records it has so far (none yet: its heuristics alone)."""
    name = SWEEP_FILES[-1]
    sweep = sweeps[name]
    recorded = group_trials(list(read_records(records / Path(name).stem).values()))
    cells: dict[str, Cell] = {}
    for trial in sweep.trials:
        axes = trial_axes(trial.name)  # as the records spell them (a YAML true is "true" there, not "True")
        label = ", ".join(f"{k}={v}" for k, v in axes.items() if k not in ("seed", "num_uavs", "device_layout"))
        if label not in cells:
            env = json.loads(json.dumps(trial.experiment.to_dict()["env"]))
            members = recorded.get(group_key(axes.items()), [])
            cells[label] = Cell(label, env, tuple(members), sweep.eval_episodes)
    return cells


def sweep_cells(sweeps: dict[str, Sweep]) -> list[Cell]:
    """Every env the sweep files train on, once, as a cell without records: what the heuristics are played on
    (the records' env sections are these trials' env configs)."""
    cells: dict[str, Cell] = {}
    for sweep in sweeps.values():
        for trial in sweep.trials:
            env = json.loads(json.dumps(trial.experiment.to_dict()["env"]))
            label = group_key(trial_axes(trial.name).items())
            cells.setdefault(cache_key(env, sweep.eval_episodes), Cell(label, env, (), sweep.eval_episodes))
    return list(cells.values())


def plot_against_n(path: Path, cells: dict[tuple[int, str], Cell], played: dict[str, dict], layout: str) -> None:
    """Each metric against N over ``layout``: one line per method, its interval shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, (metric, title) in zip(axes.ravel(), METRICS.items()):
        for method, colour in zip(METHODS, ("tab:blue", "tab:orange", "tab:green")):
            points = [(n, estimates(cells[(n, layout)], played[cells[(n, layout)].label], metric)[method])
                      for n in UAV_COUNTS if (n, layout) in cells]
            points = [(n, e) for n, e in points if e is not None]
            if not points:
                continue
            n, e = np.array([p[0] for p in points]), np.array([p[1] for p in points])
            ax.plot(n, e[:, 0], "o-", color=colour, label=method)
            ax.fill_between(n, e[:, 1], e[:, 2], color=colour, alpha=0.2)
        ax.set_xscale("log", base=2)
        ax.set_xticks(UAV_COUNTS, [str(n) for n in UAV_COUNTS])
        ax.set_xlabel("UAVs N")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0, 0].legend()
    fig.suptitle(f"{layout} devices: learner IQM over seeds, heuristics mean over episodes, 95 % intervals shaded")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def flight_section(cells: list[Cell], played: dict[str, dict]) -> list[str]:
    """What the learner flies: issue 15's presets fly straight at the target, so its speed is all it chooses; its
    mean speed on the evaluation episodes (each seed's FlightRecorder summary) beside the best line's speed."""
    lines = ["Issue 15's presets fly straight at the target (`heading_limit_deg: 0`): the actor chooses the speed "
             "alone (a slice adds what it names: candidate scores, channel scores, a climb rate), so in the main cells "
             "the learner is a straight line whose speed may follow the state. Its mean flight speed on "
             "the evaluation episodes (the mean over seeds of each seed's mean, and the seeds' range) beside the "
             "straight line's best constant speed; V_max is 20 m/s. Its hovers a mission and the data a hover "
             "brings (means over seeds) tell a tour from a policy that farms the paper's per-hover rewards (r_dc "
             "pays the rate and r_aux +500 a hover, whatever the data; docs/model.md): a farm is many hovers of "
             "little data.", "",
             "| cell | learner's speed (m/s) | seeds' range | best line's speed (m/s) | hovers | Mbit a hover |",
             "|---|---|---|---|---|---|"]
    for cell in cells:
        speeds = [r["flight"]["speed_mps"] for r in cell.records]
        if speeds:
            hovers, mbit = hovers_of(cell)
            per_hover = f"{mbit:.3g}" if hovers else "-"
            lines.append(f"| {cell.label} | {np.mean(speeds):.1f} | {min(speeds):.1f}-{max(speeds):.1f} | "
                         f"{played[cell.label]['speed_mps']:.1f} | {hovers:.1f} | {per_hover} |")
    return lines + [""]


def scaling_section(cells: dict[tuple[int, str], Cell], played: dict[str, dict]) -> list[str]:
    """Point 3: team data collected as N grows, against N times the N = 1 figure, the data the devices offer and
    the data lost to full buffers (the saturation criterion)."""
    lines = [f"Team data collected (Mbit; the learner's IQM over seeds, a heuristic's mean over episodes) at each N, "
             f"per UAV, as a share of N times the same method's N = 1 figure (the goal: at least {SCALING_GOAL:g} "
             "until the network saturates), and the data collected and the data lost to full buffers, each as a share "
             "of the data the devices offer over the mission (initial buffers and expected arrivals). The network is "
             f"*saturated* once a method loses less than {SATURATED_LOSS:.0%} of the offered data: every buffer is "
             "emptied before it fills, so another UAV finds emptier buffers rather than more data. The shares are "
             "ratios of point estimates (for the learner, of IQMs over seeds), without intervals; the data's own "
             "intervals are in the main tables. A share of the "
             "offered data collected would be no criterion: what arrives after a device's last visit is still in its "
             "buffer when the mission ends (*left*: offered less collected and lost).", "",
             "| layout | method | N | data (Mbit) | per UAV | / (N x N = 1) | / offered | lost / offered | "
             "left / offered |",
             "|---|---|---|---|---|---|---|---|---|"]
    summary = []
    for layout in LAYOUTS:
        for method in METHODS:
            rows = []
            for n in UAV_COUNTS:
                cell = cells.get((n, layout))
                if cell is None:
                    continue
                data = estimates(cell, played[cell.label], "data_collected_mbit")[method]
                lost = estimates(cell, played[cell.label], "packets_lost")[method]
                if data is not None:
                    lost_mbit = float(data_bits(lost[0], cell.env["buffer_capacity_packets"],
                                                cell.env["full_buffer_bits"])) / 1e6
                    rows.append((n, data[0], lost_mbit, played[cell.label]["offered_mbit"]))
            if not rows or rows[0][0] != 1:
                continue
            base = rows[0][1]
            saturated = next((n for n, _, lost, offered in rows if lost < SATURATED_LOSS * offered), None)
            below = [(n, data) for n, data, _, _ in rows if saturated is None or n < saturated]
            short = [n for n, data in below if data < SCALING_GOAL * n * base]
            for n, data, lost, offered in rows:
                lines.append(f"| {layout} | {method} | {n} | {data:.1f} | {data / n:.1f} | {data / (n * base):.2f} | "
                             f"{data / offered:.2f} | {lost / offered:.3f} | {1 - (data + lost) / offered:.2f} |")
            if not any(n > 1 for n, _ in below):
                goal = "; no N > 1 lies below it, so the goal has nothing to hold for"
            elif not short:
                goal = "; the goal holds below it"
            else:
                goal = f"; below it the goal fails at N = {', '.join(map(str, short))}"
            summary.append(f"- {layout}, {method}: " + (f"saturated at N = {saturated}" if saturated else
                                                         f"not saturated at N <= {rows[-1][0]}") + goal)
    return lines + [""] + summary + [""]


class MapAt:
    """An episode observer that keeps the map (an rgb_array frame) of the first step at or after ``at_s``, or of the
    last step of an episode that ends before it."""

    def __init__(self, at_s: float) -> None:
        self.at_s, self.frame, self._held = at_s, None, False

    def reset(self, env: UAVNetworkEnv, infos: dict, episode: int) -> None:
        self.frame, self._held = None, False

    def step(self, env: UAVNetworkEnv, infos: dict) -> None:
        if not self._held and (env.mission_time_s >= self.at_s or not env.agents):
            self.frame, self._held = draw_frame(env.scene(), 512), True


class Both:
    """Two episode observers as one."""

    def __init__(self, *observers: Any) -> None:
        self.observers = observers

    def reset(self, env: UAVNetworkEnv, infos: dict, episode: int) -> None:
        for observer in self.observers:
            observer.reset(env, infos, episode)

    def step(self, env: UAVNetworkEnv, infos: dict) -> None:
        for observer in self.observers:
            observer.step(env, infos)


def learner_run(out: Path, n: int) -> Path:
    """The run directory of the learner at N over RECORDED_LAYOUT devices: that of the lowest seed the machine still
    holds (seed 1's path where it holds none)."""
    def run(seed: int) -> Path:
        if n == 1:
            return out / "multi_uav_n1" / "trials" / f"device_layout={RECORDED_LAYOUT},seed={seed}"
        return out / "multi_uav_main" / "trials" / f"seed={seed},num_uavs={n},device_layout={RECORDED_LAYOUT}"

    held = [run(seed) for seed in range(1, SEEDS + 1) if (run(seed) / "evaluation.json").is_file()]
    return held[0] if held else run(1)


def recorded_runs(records: Path) -> dict[str, dict[str, Any]]:
    """What the last ``--recordings`` wrote of each N's learner (RECORDED_RUNS): its run, seed, and the data its run
    directory's evaluation collected beside its record's (a rerun of a lost run directory need not learn the
    recorded policy)."""
    path = records / HEURISTICS / RECORDED_RUNS
    return json.loads(path.read_text()) if path.is_file() else {}


def write_recordings(directory: Path, images: Path, out: Path, records: Path, cells: dict[tuple[int, str], Cell],
                     played: dict[str, dict]) -> list[str]:
    """For each N over RECORDED_LAYOUT devices: one evaluation episode of the learner (its lowest seed whose run
    directory is here) and of the heuristic with the higher return, as Rerun recordings in ``directory``; the
    learner's map at FRAME_AT_S as a PNG in ``images``, and which run it is in ``records``' RECORDED_RUNS. Returns
    what was written and what was not (a recording that fails is reported, not raised: the report is written all
    the same)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from marl_uav.viz.cli import make_logger

    done, runs = [], recorded_runs(records)
    for n in UAV_COUNTS:
        cell = cells.get((n, RECORDED_LAYOUT))
        if cell is None:
            continue
        config = env_config_from_dict(cell.env, cell.label)
        name = max(METHODS[1:], key=lambda m: estimates(cell, played[cell.label], "return")[m][0])
        speed = played[cell.label]["speed_mps"]
        policies: dict[str, tuple[EnvConfig, Any]] = {}
        if name == "assignment":
            planned = replace(config, association="learned")
            policies[name] = (planned, lambda env: AssignmentPolicy(env, speed))
        else:
            policies[name] = (config, lambda env: StraightLinePolicy(speed, env.config))
        run = learner_run(out, n)
        learner, missing = None, f"{run} is not here"
        if (run / "evaluation.json").is_file():
            try:
                _, learner, _ = load_trained(run)
            except ConfigError as exc:
                missing = str(exc)
        if learner is None:
            done.append(f"N = {n}: no learner recording: {missing}")
        else:
            policies["learner"] = (config, lambda env: (lambda obs: learner.act(obs, explore=False)))
        for method, (env_config, make) in policies.items():
            env = UAVNetworkEnv(env_config)
            policy: Policy = make(env)
            path = directory / f"n{n}_{method.replace(' ', '_')}.rrd"
            logger = make_logger(["save", str(path)], env_config, f"N = {n}, {method}")
            frame = MapAt(FRAME_AT_S)
            try:
                play(env, policy, 1, EVALUATION_SEED, Both(logger, frame))
            except Exception as exc:  # a recording is not worth the report it would stop
                done.append(f"N = {n}: no {method} recording: {type(exc).__name__}: {exc}")
                continue
            finally:
                logger.close()
            done.append(f"N = {n}: {path}" + (f" ({run.name})" if method == "learner" else ""))
            if method == "learner":
                images.mkdir(parents=True, exist_ok=True)
                for stale in images.glob(f"multi_uav_n{n}_seed*.png"):
                    stale.unlink()
                seed = trial_axes(run.name)["seed"]
                png = images / f"multi_uav_n{n}_seed{seed}.png"
                plt.imsave(png, frame.frame)
                done.append(f"N = {n}: {png}")
                evaluated = json.loads((run / "evaluation.json").read_text())["latest"]["team"]
                record = next(r for r in cell.records if trial_axes(r["name"])["seed"] == seed)
                runs[str(n)] = {"run": run.name, "seed": int(seed),
                                "data_collected_mbit": evaluated["data_collected_mbit"][0],
                                "recorded_data_collected_mbit": record["results"]["latest"]["data_collected_mbit"],
                                "validation_returns": validation_curve(run)["returns"],
                                "recorded_validation_returns": record["validation"]["returns"]}
    path = records / HEURISTICS / RECORDED_RUNS
    path.write_text(json.dumps(dict(sorted(runs.items())), indent=1) + "\n")
    return done


def frames_section(images: Path, doc: Path, records: Path) -> list[str]:
    """The learner's map at FRAME_AT_S for each N, as the last ``--recordings`` wrote it (the PNG names its seed),
    and which recorded runs are reruns whose policy is not the recorded one (their data collected side by side)."""
    lines, runs, reruns = [], recorded_runs(records), []
    for n in UAV_COUNTS:
        for png in sorted(images.glob(f"multi_uav_n{n}_seed*.png")):
            seed = png.stem.rsplit("_seed", 1)[1]
            caption = f"N = {n}, {RECORDED_LAYOUT} devices, the learner (seed {seed}) at {FRAME_AT_S:.0f} s"
            lines.append(f"![{caption}]({os.path.relpath(png, doc.parent)})")
        run = runs.get(str(n))
        if run and not np.isclose(run["data_collected_mbit"], run["recorded_data_collected_mbit"], rtol=1e-9):
            ours, theirs = run["validation_returns"], run["recorded_validation_returns"]
            reruns.append(f"N = {n}'s learner (seed {run['seed']}) is of a run trained again with the same config "
                          "and seed, its own run directory being lost (here on a machine whose venv had been "
                          "installed anew since). It did not learn the recorded policy: "
                          f"{run['data_collected_mbit']:.1f} Mbit on the 30 episodes, where the record collects "
                          f"{run['recorded_data_collected_mbit']:.1f}. The two runs' first validations agree to "
                          f"{abs(ours[0] / theirs[0] - 1):.0e} of the return "
                          f"({ours[0]:.4f} and {theirs[0]:.4f}), "
                          f"their second do not ({ours[1]:.0f} and {theirs[1]:.0f}): on one machine a seed repeats "
                          "a run's episodes exactly (tests/test_runs.py checks its first ones), and a "
                          "difference in the last digits of the arithmetic grows, over the updates, into another "
                          "policy. Its recording and map are of the policy it learned.")
    if reruns:
        lines = [*reruns, "", *lines]
    return lines or ["No frame yet: `--recordings DIR` writes them from the learners' run directories."]


def slice_seeds(sweep: Sweep) -> tuple[int, int]:
    """How many slices a sweep holds (its trials' groups by everything but the seed), and seeds per slice."""
    count = len({group_key(t.values) for t in sweep.trials})
    return count, len(sweep.trials) // count


def compute_section(records: Path, sweeps: dict[str, Sweep], cells: list[Cell], played: dict[str, dict]) -> list[str]:
    """The training minutes of each sweep's recorded trials and the heuristics' minutes, each env counted once
    (the slices that change only the learner play the main cell's env)."""
    lines = ["| part | trials recorded | training minutes (one worker) |", "|---|---|---|"]
    minutes = {}
    for name, sweep in sweeps.items():
        trials = list(read_records(records / Path(name).stem).values())
        minutes[name] = [t["minutes"] for t in trials]
        lines.append(f"| `{name}` | {len(trials)} of {len(sweep.trials)} | {sum(minutes[name]):.0f} |")
    folder, group = N1_UNIFORM
    reused = n1_uniform_trials(records)
    lines.append(f"| `{folder}.yaml`'s {group} (issue 15's, the N = 1 uniform cell) | {len(reused)} | "
                 f"{sum(t['minutes'] for t in reused):.0f} |")
    envs = {cache_key(cell.env, cell.episodes): played[cell.label] for cell in cells}
    lines.append(f"| heuristics (speed sweeps, the best line, the assignment) | {len(envs)} envs | "
                 f"{sum(p['minutes'] for p in envs.values()):.0f} |")
    path = records / HEURISTICS / UNCOUNTED_RUNS
    uncounted = json.loads(path.read_text()) if path.is_file() else []
    for run in uncounted:
        lines.append(f"| not in the records: `{run['run']}`, {run['why']} | 1 | {run['minutes']:.0f} |")
    counted = sum(map(sum, minutes.values())) + sum(t["minutes"] for t in reused) + sum(
        p["minutes"] for p in envs.values())
    lines += ["", f"In all {(counted + sum(r['minutes'] for r in uncounted)) / 60:.1f} h on one worker. "
                  "Two trials run at once on the machine's two cores, so the wall-clock is about half the "
                  "training minutes; the evaluation of each trial (30 episodes) is not counted."]
    slices = sweeps[SLICES_FILE]
    done = minutes[SLICES_FILE]
    if done:  # why the slices have fewer seeds than the main table: the grid's wall-clock with SEEDS of them
        slice_count, per_slice = slice_seeds(slices)
        median = float(np.median(done))
        with_all, planned = ((counted + (trials - len(done)) * median) / 120  # two workers: minutes / 2 / 60
                             for trials in (slice_count * SEEDS, len(slices.trials)))
        lines += ["", f"The slices have {per_slice} seeds each: with {SEEDS}, the grid would take about "
                      f"{with_all:.0f} h of wall-clock with two workers (the minutes above and each missing slice "
                      f"trial at the recorded ones' median, {median:.0f} min), over the issue's ~24 h; with "
                      f"{per_slice}, about {planned:.0f} h."]
    return lines


def main() -> int:
    parser = benchmark_parser(__doc__.splitlines()[0], ROOT / "docs" / "results" / "multi-uav.md", RECORDS, SWEEPS)
    parser.add_argument("--recordings", type=Path, help="also write the Rerun recordings (and the PNGs) here")
    parser.add_argument("--heuristics-only", action="store_true",
                        help="only play the heuristics of every env the sweep files train on (cached), no report")
    args = parser.parse_args()
    try:
        sweeps = {name: load_sweep(args.sweeps / name) for name in SWEEP_FILES}
        if args.heuristics_only:
            for cell in sweep_cells(sweeps):
                heuristics(args.records / HEURISTICS, cell)
            return 0
        limits = deadlines(args)
        for name in SWEEP_FILES:
            run_and_record(args.sweeps / name, args.out / Path(name).stem, args.records / Path(name).stem,
                           args.workers, not args.report_only, **limits)
        cells, slices = main_cells(args.records), slice_cells(args.records, sweeps)
        folder = args.records / HEURISTICS
        played = {cell.label: heuristics(folder, cell) for cell in [*cells.values(), *slices.values()]}
        images = IMAGES
        for layout in LAYOUTS:
            plot_against_n(images / f"multi_uav_{layout}.png", cells, played, layout)
        done = (write_recordings(args.recordings, images, args.out, args.records, cells, played)
                if args.recordings else [])
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for line in done:
        print(line)
    args.report.write_text("\n".join(report(args, sweeps, cells, slices, played, images)) + "\n")
    print(f"wrote {args.report}")
    return 0


def slices_progress(records: Path, sweeps: dict[str, Sweep]) -> list[str]:
    """A line saying how far the slices' sweep is, while it is not done (it resumes; its rows fill in as it runs)."""
    name = SWEEP_FILES[-1]
    done, planned = len(read_records(records / Path(name).stem)), len(sweeps[name].trials)
    if done >= planned:
        return []
    return [f"**In progress**: {done} of `{name}`'s {planned} trials are recorded; a slice without one has its "
            "heuristics' rows and a learner row of dashes, and one with fewer than 5 seeds says how many it has.", ""]


def report(args: argparse.Namespace, sweeps: dict[str, Sweep], cells: dict[tuple[int, str], Cell],
           slices: dict[str, Cell], played: dict[str, dict], images: Path) -> list[str]:
    out = str(args.out).replace(str(Path.home()), "~")
    lines = ["# Multi-UAV experiments (issue 17)", "",
             f"Written by `python benchmarks/multi_uav.py --out {out}` (`--report-only` to rebuild it from the records "
             "in `benchmarks/results/` alone). Learners: the IQM over seeds of each seed's mean over the 30 "
             "evaluation episodes (seeds 10000+), with its 95 % interval over seeds (5 seeds unless a cell says "
             "fewer); heuristics: the mean over the same episodes with its 95 % interval over episodes.", "",
             "## What is compared", "",
             "The learner, the straight line and the assignment planner, and how to read the team return: "
             "[multi-uav-methods.md](multi-uav-methods.md).", ""]
    for layout in LAYOUTS:
        rows = [(f"N = {n}", cells[(n, layout)], played[cells[(n, layout)].label], METHODS)
                for n in UAV_COUNTS if (n, layout) in cells]
        lines += [f"## Main table, {layout} devices", "", *metrics_table(rows),
                  f"![{layout}]({os.path.relpath(images / f'multi_uav_{layout}.png', args.report.parent)})", ""]
    lines += ["## How the learner flies", "", *flight_section([*cells.values(), *slices.values()], played)]
    lines += ["## Where the learner beats the heuristics", "", "The main table's cells:", "",
              *verdict_section(list(cells.values()), played),
              "The slices' (each learner over its own seeds, a slice's heuristics on its own env):", "",
              *verdict_section(list(slices.values()), played)]
    lines += ["## Scaling", "", *scaling_section(cells, played)]
    main = cells.get((4, "clustered"))
    rows = [("main cell", main, played[main.label], METHODS)] if main else []
    rows += [(label, cell, played[cell.label], ("learner",) if main and cell.env == main.env else METHODS)
             for label, cell in slices.items()]
    lines += ["## Slices at N = 4, clustered devices", "",
              "The main cell (priority association, orthogonal uplinks, MADDPG with separate parameters, 2-D) with "
              "one thing changed at a time. A slice that changes only the learner plays the main cell's env, so its "
              "heuristics are the main cell's. Co-channel interference with a fixed channel per UAV (C = N = 4, "
              "UAV i on channel i) is the main cell itself: no two uplinks share a channel, and its episodes are "
              "those of orthogonal uplinks, metric for metric (tests/test_env_options.py checks it). The slices have "
              f"{slice_seeds(sweeps[SLICES_FILE])[1]} seeds each where the main table has {SEEDS} (Compute says why).",
              "",
              *slices_progress(args.records, sweeps), *metrics_table(rows),
              *(slice_effect_section(main, list(slices.values()), played) if main and main.records else [])]
    lines += ["## Recordings", "", "`python benchmarks/multi_uav.py --report-only --recordings ~/recordings/multi_uav` "
              f"writes, for each N over {RECORDED_LAYOUT} devices, `nN_learner.rrd` (the final policy of the lowest "
              "seed whose run directory under `--out` the machine still holds; the command prints which) and the "
              "recording of the heuristic with the higher team return (`nN_assignment.rrd` or `nN_straight_line.rrd`), "
              "each one evaluation episode (seed 10000); `rerun ~/recordings/multi_uav/n4_learner.rrd` opens one. "
              "Without its run directory a "
              "learner has no recording (the command says so) and its map below stays as committed. The maps below "
              f"are the learner's at {FRAME_AT_S:.0f} s of those episodes, each naming its seed.", "",
              *frames_section(images, args.report, args.records), ""]
    lines += ["## Compute", "",
              *compute_section(args.records, sweeps, [*cells.values(), *slices.values()], played), ""]
    lines += ["## How to run your own", "", *own_section(cells, slices), ""]
    return lines


def own_section(cells: dict[tuple[int, str], Cell], slices: dict[str, Cell]) -> list[str]:
    """How to run a study of one's own, with the minutes a trial took here at each N."""
    minutes = {}
    for cell in [*cells.values(), *slices.values()]:
        for record in cell.records:
            minutes.setdefault(record["env"]["num_uavs"], []).append(record["minutes"])
    took = ", ".join(f"N = {n}: {np.median(m):.0f} min" for n, m in sorted(minutes.items())) or "none recorded yet"
    return [
        "Copy a sweep file, change its trials (any `--set` key of `docs/config.md` is an axis; `config` picks "
        "another base file, `num_uavs` and `seed` are axes too), and run it; it resumes when run again:", "",
        "```bash",
        "cp configs/sweeps/multi_uav_slices.yaml configs/sweeps/my_study.yaml",
        "python -m marl_uav.sweep configs/sweeps/my_study.yaml --out ~/sweeps/my_study --workers 2",
        "python -m marl_uav.sweep report ~/sweeps/my_study        # report.md: IQM and intervals beside the lines",
        "python -m marl_uav.sweep configs/sweeps/my_study.yaml --out ~/sweeps/my_study --engine ray --workers 16",
        "```", "",
        f"A trial's training took, median over the trials here (two at once on this 2-core machine): {took}, its "
        "evaluation aside. With two workers a sweep takes about half the sum of its trials' minutes; "
        "with `--engine ray` on K cores about 2/K of that (each trial is one single-threaded process, so the "
        "speed-up is the number of trials at once, up to the number of trials).",
    ]


if __name__ == "__main__":
    sys.exit(main())
