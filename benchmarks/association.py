"""Issue 49: learners that choose their devices, on the data objective, against every heuristic planner.

    python benchmarks/association.py --out ~/sweeps/association            # train what is missing, then report
    python benchmarks/association.py --report-only                          # rebuild the report from the records

The cells are the main table's (N = 1, 2, 4, 8 x uniform, clustered) on ``configs/association.yaml`` (the main
table's env with association 'learned' and the data objective). In each cell it plays the heuristics on the 30
evaluation episodes (seeds 10000+) and on the validation episodes (20000+, for the curves): the assignment
planner, the data-greedy planner (both at V_MR, on the cell's candidates) and the nearest-neighbour tour
(association 'nearest', at V_MR); it trains the choice learner for each of 5 seeds (``marl_uav.experiment.
choice_train``, its run directory under ``--out``, resumed if interrupted) and evaluates its final greedy
policy on the same 30 episodes. The generalisation runs train once on a mix of N (``configs/association_general.
yaml``) and are evaluated unchanged at N = 1, 2, 8, 16 and at J = 300. Every finished piece is a record in
benchmarks/results/association/ (``heuristics.json``, ``trials.json``), written as it ends; the report,
docs/results/association.md, is built from the records alone.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from marl_uav.baselines import DataGreedyPolicy, AssignmentPolicy, StraightLinePolicy, baseline_speed_mps
from marl_uav.config import EnvConfig
from marl_uav.envs import UAVNetworkEnv
from marl_uav.envs.choices import Choices
from marl_uav.experiment.choice_train import (
    ChoiceExperiment, load_choice_experiment, load_net, read_curve,
)
from marl_uav.experiment.sweep_report import interval_estimates, mean_interval
from marl_uav.physics import offered_bits

sys.path.insert(0, str(Path(__file__).resolve().parent))
from choice_study import (  # noqa: E402
    EVALUATION, SEEDS, VALIDATION, Odometer, ci, current, read_json, record_rerun, run_pieces,
    train_logged,
)

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "association.yaml"
GENERAL_CONFIG = ROOT / "configs" / "association_general.yaml"
RECORDS = ROOT / "benchmarks" / "results" / "association"
REPORT = ROOT / "docs" / "results" / "association.md"
IMAGES = ROOT / "docs" / "img"
CELLS = tuple((n, layout) for layout in ("uniform", "clustered") for n in (1, 2, 4, 8))
#: Where the generalisation policy is evaluated: (num_uavs, num_devices, layout).
GENERAL_CELLS = tuple((n, j, layout) for layout in ("uniform", "clustered")
                      for n, j in ((1, 100), (2, 100), (4, 100), (8, 100), (16, 100), (4, 300)))
#: The heuristic planners, each at V_MR (the straight lines' speed of the earlier tables) and at V_max (where a
#: planner collects more, it is the stronger bar).
PLANNERS = ("assignment", "data-greedy", "nearest tour")
SPEEDS = ("V_MR", "V_max")
HEURISTICS = tuple(f"{planner} at {speed}" for planner in PLANNERS for speed in SPEEDS)
METRICS = ("data_collected_mbit", "energy_per_mbit_j", "near_collisions", "return", "served", "packets_lost",
           "fairness", "flight_time_s")
#: The goal's margin where the best heuristic collects less than this share of the offered data.
MARGIN_BELOW, MARGIN = 0.8, 1.10


def label(n: int, layout: str, j: int = 100) -> str:
    return f"N{n}-{layout}" + (f"-J{j}" if j != 100 else "")


def _behaviour(team: dict[str, float], distance_m: float) -> dict[str, float]:
    served = team["served"]
    return {"hovers": served, "mbit_a_hover": team["data_collected_mbit"] / served if served else 0.0,
            "speed_mps": distance_m / team["flight_time_s"] if team["flight_time_s"] else 0.0,
            "leg_m": distance_m / served if served else 0.0}


def episode_row(team: dict[str, float], distance_m: float) -> dict[str, float]:
    return {**{m: team[m] for m in METRICS}, **_behaviour(team, distance_m)}


def cell_env(experiment: ChoiceExperiment, n: int, layout: str, j: int = 100) -> EnvConfig:
    return experiment.env.replace(num_uavs=n, device_layout=layout, num_devices=j)


def play_heuristic(name: str, config: EnvConfig, seeds: range) -> list[dict[str, float]]:
    """One of :data:`HEURISTICS` on ``config`` (its association set as the heuristic needs), one row per seed."""
    planner, _, speed_name = name.partition(" at ")
    speed = baseline_speed_mps("vmr" if speed_name == "V_MR" else "vmax", config)
    if planner == "nearest tour":
        env = Odometer(UAVNetworkEnv(config.replace(association="nearest")))
        policy = StraightLinePolicy(speed, env.config)
    else:
        raw = UAVNetworkEnv(config)
        env = Odometer(raw)
        policy = (AssignmentPolicy if planner == "assignment" else DataGreedyPolicy)(raw, speed)
    rows = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        while env.agents:
            obs, *_ = env.step(policy(obs))
        rows.append(episode_row(env.episode_summary()["team"], env.distance_m))
    return rows


def offered(config: EnvConfig, seeds: range) -> list[float]:
    env = UAVNetworkEnv(config)
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        out.append(offered_bits(env.buffers_packets, env.arrival_rates_pps, config.mission_s,
                                config.buffer_capacity_packets, config.full_buffer_bits) / 1e6)
    return out


def heuristics_record(config: EnvConfig) -> dict[str, Any]:
    start = time.perf_counter()
    return {"offered_mbit": offered(config, EVALUATION),
            "evaluation": {name: play_heuristic(name, config, EVALUATION) for name in HEURISTICS},
            "validation": {name: play_heuristic(name, config, VALIDATION) for name in HEURISTICS},
            "minutes": (time.perf_counter() - start) / 60}


def evaluate_learner(experiment: ChoiceExperiment, run_dir: Path, config: EnvConfig,
                     seeds: range, observers: tuple = ()) -> tuple[list[dict[str, float]], dict[str, float]]:
    """The run's final greedy policy on ``config`` (any N and J), one row per seed, and its speed choices."""
    from marl_uav.algos.choice_ppo import ChoicePolicy

    net = load_net(run_dir, experiment)
    odometer = Odometer(UAVNetworkEnv(config), observers)
    env = Choices(odometer, experiment.choices)
    policy = ChoicePolicy(net, env)
    speeds = np.zeros(len(experiment.choices.speeds_mps))
    nearest = chosen = 0
    rows = []
    for seed in seeds:
        obs, infos = env.reset(seed=seed)
        while env.agents:
            obs, _, _, _, infos = env.step(policy(obs))
            for info in infos.values():
                if info["choice"] >= 0:
                    k, s = divmod(info["choice"], len(speeds))
                    speeds[s] += 1
                    chosen += 1
                    nearest += k == 0
        rows.append(episode_row(env.episode_summary()["team"], odometer.distance_m))
    choices = {f"speed {v:g} m/s": float(c / max(speeds.sum(), 1)) for v, c in zip(experiment.choices.speeds_mps, speeds)}
    choices["nearest candidate"] = nearest / max(chosen, 1)
    return rows, choices


# ------------------------------------------------------------------------------------------ trials
def trial_name(kind: str, n: int, layout: str, seed: int) -> str:
    return f"{kind}-{label(n, layout)}-seed{seed}"


def run_trial(args: tuple) -> tuple[str, dict[str, Any]]:
    """Train (or resume) one run, then evaluate it: the record of the trial."""
    kind, n, layout, seed, out, sets = args
    name = trial_name(kind, n, layout, seed)
    experiment = trial_experiment(kind, n, layout, seed, sets)
    run_dir = Path(out) / name
    book = train_logged(experiment, run_dir)
    record: dict[str, Any] = {"kind": kind, "num_uavs": n, "layout": layout, "seed": seed,
                              "config": experiment.to_dict(), "book": book, "curve": read_curve(run_dir)}
    if kind == "main":
        rows, choices = evaluate_learner(experiment, run_dir, cell_env(experiment, n, layout), EVALUATION)
        record |= {"episodes": rows, "choices": choices}
        if seed == SEEDS[0]:
            record_rerun(experiment, run_dir, cell_env(experiment, n, layout), run_dir.parent / f"{name}.rrd",
                         evaluate_learner, "benchmarks/association.py")
    else:
        record["at"] = {}
        for m, j, at_layout in GENERAL_CELLS:
            if at_layout != layout:
                continue
            rows, choices = evaluate_learner(experiment, run_dir, cell_env(experiment, m, at_layout, j), EVALUATION)
            record["at"][label(m, at_layout, j)] = {"episodes": rows, "choices": choices}
    return name, record


def trial_experiment(kind: str, n: int, layout: str, seed: int, sets: tuple[str, ...] = ()) -> ChoiceExperiment:
    """The experiment of a trial as the configs make it now."""
    return load_choice_experiment(CONFIG if kind == "main" else GENERAL_CONFIG,
                                  [*sets, f"env.num_uavs={n}", f"env.device_layout={layout}", f"train.seed={seed}"])


def record_experiment(record: dict[str, Any], sets: tuple[str, ...] = ()) -> ChoiceExperiment:
    """The experiment the configs make today for a trial's record."""
    return trial_experiment(record["kind"], record["num_uavs"], record["layout"], record["seed"], sets)


def heuristic_cells() -> dict[str, EnvConfig]:
    """Every env the report needs heuristics on, by label: the main cells and the generalisation's."""
    experiment = load_choice_experiment(CONFIG)
    wanted = {label(n, layout): cell_env(experiment, n, layout) for n, layout in CELLS}
    return wanted | {label(n, layout, j): cell_env(experiment, n, layout, j) for n, j, layout in GENERAL_CELLS}


def run_heuristics(name: str) -> tuple[str, dict[str, Any]]:
    return name, heuristics_record(heuristic_cells()[name])


def run_task(task: tuple) -> tuple[str, str, dict[str, Any]]:
    """A pool's task: the heuristics of a cell, or a trial."""
    if task[0] == "heuristics":
        return ("heuristics", *run_heuristics(task[1]))
    return ("trials", *run_trial(task))


def run_all(out: Path, records: Path, workers: int, kinds: tuple[str, ...], seeds: tuple[int, ...],
            cells: set[str] | None = None, sets: tuple[str, ...] = ()) -> None:
    """The heuristics of every cell the records lack, then every trial they lack (of ``cells``, by label, if given),
    ``workers`` at once; each record written as its piece ends. ``sets`` (``section.key=value``) change every
    trial's config: for a smoke run into other records."""
    held = {kind: read_json(records / f"{kind}.json") for kind in ("heuristics", "trials")}
    wanted = (lambda name: cells is None or name in cells)
    todo: list[tuple] = [("heuristics", name) for name in heuristic_cells()
                         if name not in held["heuristics"] and wanted(name)]
    for seed in seeds:  # the seed is the outer axis: a sweep cut short has every cell at its first seeds
        if "main" in kinds:
            todo += [("main", n, layout, seed, str(out), sets) for n, layout in CELLS
                     if wanted(label(n, layout))]
        if "general" in kinds:
            todo += [("general", 4, layout, seed, str(out), sets)
                     for layout in ("uniform", "clustered") if cells is None or f"general-{layout}" in cells]
    done = current(held["trials"], lambda t: record_experiment(t, sets))
    todo = [t for t in todo if t[0] == "heuristics" or trial_name(*t[:4]) not in done]
    run_pieces(todo, records, out, workers, run_task)


# ------------------------------------------------------------------------------------------ report
def _per_seed(trials: list[dict], key: str, cell: str | None = None) -> np.ndarray:
    rows = [t["at"][cell]["episodes"] if cell else t["episodes"] for t in trials]
    return np.array([np.nanmean([r[key] for r in episodes]) for episodes in rows])


def best_heuristic(heur: dict[str, Any]) -> str:
    return max(HEURISTICS, key=lambda h: np.mean([r["data_collected_mbit"] for r in heur["evaluation"][h]]))


def verdict(trials: list[dict], heur: dict[str, Any], cell: str | None = None) -> dict[str, Any]:
    """The goal's checks for one cell: IQM data >= the best heuristic's mean (and 1.10x where it collects under 80 %
    of the offered data), IQM J/Mbit <= its, IQM near-collision pairs <= its, and no seed below its data."""
    best = best_heuristic(heur)
    rows = heur["evaluation"][best]
    mean = {k: float(np.nanmean([r[k] for r in rows])) for k in ("data_collected_mbit", "energy_per_mbit_j",
                                                                   "near_collisions")}
    offered_mbit = float(np.mean(heur["offered_mbit"]))
    factor = MARGIN if mean["data_collected_mbit"] < MARGIN_BELOW * offered_mbit else 1.0
    iqm = {k: interval_estimates(_per_seed(trials, k, cell))["iqm"] for k in mean}
    seeds_data = _per_seed(trials, "data_collected_mbit", cell)
    checks = {
        "data": iqm["data_collected_mbit"][0] >= factor * mean["data_collected_mbit"],
        "energy": iqm["energy_per_mbit_j"][0] <= mean["energy_per_mbit_j"],
        "collisions": iqm["near_collisions"][0] <= mean["near_collisions"],
        "every seed": bool((seeds_data >= mean["data_collected_mbit"]).all()),
    }
    return {"best": best, "mean": mean, "iqm": iqm, "factor": factor, "offered": offered_mbit, "checks": checks,
            "seeds": len(trials)}


def report(records: Path, path: Path) -> str:
    heur = read_json(records / "heuristics.json")
    trials = current(read_json(records / "trials.json"), record_experiment)
    lines = ["# Learners that choose their devices (issue 49)", "",
             "Written by `python benchmarks/association.py` (`--report-only` rebuilds it from the records in "
             "`benchmarks/results/association/`). The env is `configs/association.yaml`: the main table's "
             f"(docs/results/multi-uav.md) with association `learned` over K = {load_choice_experiment(CONFIG).env.candidates_k} "
             "candidates and the data objective "
             "(docs/model.md, *Objective*). Learner: the choice learner (docs/learning.md), its final greedy policy, "
             "the IQM over seeds of each seed's mean over the 30 evaluation episodes (seeds 10000+), with its 95 % "
             "stratified-bootstrap interval (rliable); heuristics: the mean over the same episodes with its 95 % "
             "bootstrap interval. *Best heuristic*: the one that collects the most data in the cell. *Offered*: "
             "the data the devices offer over the mission (initial buffers and expected arrivals), the bound of "
             "what any policy collects.", ""]
    lines += ["## Main grid", "",
              "| cell | method | data (Mbit) | energy per Mbit (J) | near-collision pairs | return (data objective) "
              "| hovers | offered (Mbit) |", "|---|---|---|---|---|---|---|---|"]
    goals = []
    for n, layout in CELLS:
        name = label(n, layout)
        if name not in heur:
            continue
        h = heur[name]
        offered_mbit = float(np.mean(h["offered_mbit"]))
        mine = [t for t in trials.values() if t["kind"] == "main" and t["num_uavs"] == n and t["layout"] == layout]
        if mine:
            cells = [ci(*interval_estimates(_per_seed(mine, k))["iqm"]) for k in
                     ("data_collected_mbit", "energy_per_mbit_j", "near_collisions", "return", "hovers")]
            lines.append(f"| {name} | learner ({len(mine)} seeds) | " + " | ".join(cells) + f" | {offered_mbit:.0f} |")
        for method in HEURISTICS:
            rows = h["evaluation"][method]
            cells = [ci(*mean_interval(np.array([r[k] for r in rows]))) for k in
                     ("data_collected_mbit", "energy_per_mbit_j", "near_collisions", "return", "hovers")]
            lines.append(f"| {name} | {method} | " + " | ".join(cells) + f" | {offered_mbit:.0f} |")
        if mine:
            goals.append((name, verdict(mine, h)))
    lines += ["", "## The goal, cell by cell", "",
              "Each check of issue 49's point 4: the learner's IQM against the best heuristic's mean (data at least "
              "1.10x where that heuristic collects under 80 % of the offered data), and every seed's data at least "
              "the best heuristic's.", "",
              "| cell | best heuristic | its data | its share of offered | learner's data | needed | data | J/Mbit | "
              "collisions | every seed |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, v in goals:
        c = v["checks"]
        lines.append(f"| {name} | {v['best']} | {v['mean']['data_collected_mbit']:.0f} | "
                     f"{v['mean']['data_collected_mbit'] / v['offered']:.2f} | {v['iqm']['data_collected_mbit'][0]:.0f} | "
                     f"{v['factor'] * v['mean']['data_collected_mbit']:.0f} | " +
                     " | ".join("yes" if c[k] else "**no**" for k in ("data", "energy", "collisions", "every seed")) + " |")
    general = [t for t in trials.values() if t["kind"] == "general"]
    if general:
        lines += ["", "## One policy for every N", "",
                  "Trained once per seed on `configs/association_general.yaml` (a mix of N, each cell's layout) and "
                  "evaluated unchanged.", "",
                  "| evaluated at | learner's data | best heuristic | its data | at least its data |", "|---|---|---|---|---|"]
        for m, j, layout in GENERAL_CELLS:
            name = label(m, layout, j)
            mine = [t for t in general if t["layout"] == layout and name in t.get("at", {})]
            if not mine or name not in heur:
                continue
            v = verdict(mine, heur[name], cell=name)
            lines.append(f"| {name} | {ci(*v['iqm']['data_collected_mbit'])} | {v['best']} | "
                         f"{v['mean']['data_collected_mbit']:.0f} | "
                         f"{'yes' if v['iqm']['data_collected_mbit'][0] >= v['mean']['data_collected_mbit'] else '**no**'} |")
    main = [t for t in trials.values() if t["kind"] == "main"]
    if main:
        lines += ["", "## Cost", "",
                  "Each run trains for `train.minutes` of wall clock on one core (two runs share the machine's two), "
                  "validation included; the env's sample throughput while training is its own steps (slots, and "
                  "jumps over hovers) a second of that wall clock, the learner's updates included.", "",
                  "| cell | runs | minutes a run | env steps/s | decisions/s | episodes |", "|---|---|---|---|---|---|"]
        for n, layout in CELLS:
            mine = [t for t in main if t["num_uavs"] == n and t["layout"] == layout]
            if not mine:
                continue
            wall = np.array([t["book"]["wall_s"] for t in mine])
            lines.append(f"| {label(n, layout)} | {len(mine)} | {wall.mean() / 60:.1f} | "
                         f"{np.mean([t['book']['env_steps'] for t in mine] / wall):.0f} | "
                         f"{np.mean([t['book']['decisions'] for t in mine] / wall):.0f} | "
                         f"{np.mean([t['book']['episodes'] for t in mine]):.0f} |")
        picture = IMAGES / "association-curves.png"
        if plot_curves(main, heur, picture):
            lines += ["", f"![curves]({Path('../img') / picture.name})", "",
                      "Validation data collected (5 episodes, seeds 20000+) against wall clock, one line a seed, beside "
                      "the heuristics' means on the same episodes."]
        lines += ["", "## How the learned policy behaves", "",
                  "Means over the evaluation episodes (the learner's over its seeds too): hovers a mission, Mbit a "
                  "hover, mean flight speed and metres flown a hover; for the learner, the share of its choices at "
                  "each speed and of its nearest candidate.", "",
                  "| cell | method | hovers | Mbit a hover | speed (m/s) | m a hover | choices |", "|---|---|---|---|---|---|---|"]
        for n, layout in CELLS:
            name = label(n, layout)
            mine = [t for t in main if t["num_uavs"] == n and t["layout"] == layout]
            if not mine or name not in heur:
                continue
            choice = {k: np.mean([t["choices"][k] for t in mine]) for k in mine[0]["choices"]}
            lines.append(f"| {name} | learner | {_behaviour_cells([r for t in mine for r in t['episodes']])} | " +
                         ", ".join(f"{k} {v:.0%}" for k, v in choice.items()) + " |")
            lines += [f"| {name} | {method} | {_behaviour_cells(heur[name]['evaluation'][method])} | |"
                      for method in HEURISTICS]
    lines += headroom_section(read_json(records / "headroom.json"), heur)
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def _behaviour_cells(rows: list[dict[str, float]]) -> str:
    return " | ".join(f"{np.mean([r[k] for r in rows]):.3g}" for k in ("hovers", "mbit_a_hover", "speed_mps", "leg_m"))


def headroom_section(headroom: dict[str, Any], heur: dict[str, Any]) -> list[str]:
    """The report's account of the N = 1 cells from ``benchmarks/association_headroom.py``'s record: where the
    offered data goes under two unrelated planners, and the flight a visit that 1.10x the best heuristic asks."""
    if not headroom:
        return []
    lines = ["", "## Headroom at N = 1", "",
             "Written from `python benchmarks/association_headroom.py` (the same 30 evaluation episodes): the offered "
             "data split into what a planner collected, what the buffers still hold when the mission ends and what "
             "overflowed, for the data-greedy planner and for a cyclic tour (every device once in the order of a "
             "2-opt tour of their positions at reset, over and over, blind to the buffers), both at V_max; and the "
             "seconds each visit costs. *1.10x asks*: the flight a visit left when the planner's Mbit a visit and "
             "hover seconds a visit are kept and the visits are as many as 1.10x the best heuristic's data needs.", "",
             "| cell | planner | data (Mbit) | held at the end | overflowed | offered | visits | flight s a visit "
             "| hover s a visit | Mbit a visit | 1.10x asks (flight s a visit) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, cell in headroom.items():
        best = heur[name]["evaluation"][best_heuristic(heur[name])] if name in heur else None
        target_mbit = MARGIN * np.mean([r["data_collected_mbit"] for r in best]) if best else math.nan
        for planner, rows in cell.items():
            if planner == "offered_mbit":
                continue
            m = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
            per_visit = m["data_collected_mbit"] / m["visits"]
            visits = target_mbit / per_visit
            hover_s = m["hover_time_s"] / m["visits"]
            asks = (m["flight_time_s"] + m["hover_time_s"] - visits * hover_s) / visits
            lines.append(f"| {name} | {planner} | {m['data_collected_mbit']:.0f} | {m['held_at_end_mbit']:.0f} | "
                         f"{m['overflow_mbit']:.0f} | {np.mean(cell['offered_mbit']):.0f} | {m['visits']:.0f} | "
                         f"{m['flight_time_s'] / m['visits']:.2f} | {hover_s:.2f} | {per_visit:.2f} | {asks:.2f} |")
    return lines


def plot_curves(main: list[dict], heur: dict[str, Any], picture: Path) -> bool:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(16, 7), sharex=False)
    for ax, (n, layout) in zip(axes.ravel(), CELLS):
        name = label(n, layout)
        for t in sorted((t for t in main if t["num_uavs"] == n and t["layout"] == layout), key=lambda t: t["seed"]):
            ax.plot([r["wall_s"] / 60 for r in t["curve"]], [r["val_data_mbit"] for r in t["curve"]], lw=1,
                    label=f"seed {t['seed']}")
        if name in heur:
            for method in HEURISTICS:
                planner, _, speed = method.partition(" at ")
                ax.axhline(np.mean([r["data_collected_mbit"] for r in heur[name]["validation"][method]]),
                           color=("k", "tab:red", "tab:green")[PLANNERS.index(planner)],
                           ls="--" if speed == "V_MR" else ":", lw=1, label=method)
        ax.set_title(name)
        ax.set_xlabel("wall clock (min)")
        ax.set_ylabel("validation data (Mbit)")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    picture.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(picture, dpi=80)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path.home() / "sweeps" / "association")
    parser.add_argument("--records", type=Path, default=RECORDS)
    parser.add_argument("--report", type=Path, default=REPORT)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--kinds", default="main,general", help="which trials: main, general or both")
    parser.add_argument("--seeds", default=",".join(map(str, SEEDS)))
    parser.add_argument("--cells", help="only these cells, by label (N1-uniform, ..., general-uniform), comma-separated")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="change every trial's config (a smoke run; give it other --records)")
    args = parser.parse_args(argv)
    if not args.report_only:
        run_all(args.out, args.records, args.workers, tuple(args.kinds.split(",")),
                tuple(int(s) for s in args.seeds.split(",")),
                set(args.cells.split(",")) if args.cells else None, tuple(args.sets))
    print(report(args.records, args.report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
