"""Issue 15's learners against the best straight line: runs their sweeps and writes docs/results/learners.md.

    python benchmarks/learners.py --out ~/sweeps            # run what is not recorded yet, then write the report
    python benchmarks/learners.py --report-only              # the report from the records alone

The sweeps (configs/sweeps/, each resumable with the same command) are

- ``learners_n1.yaml``: the chosen preset on ``paper_static.yaml`` and ``paper.yaml``, 5 seeds (point 2);
- ``learners_n3.yaml``: MADDPG and independent MODDPG learners on ``multi_uav.yaml`` and its static
  variant, 5 seeds (point 3);
- ``learners_ablation.yaml``: the preset with each of its changes undone, 3 seeds (point 5);
- ``learners_n1_paper.yaml`` and ``learners_n3_paper.yaml``: the paper's learner (Algorithm 1's
  hyperparameters; MODDPG at N = 1, MADDPG at N = 3) for about the same budget, 3 seeds, for its validation
  curves (point 4).

Each finished trial is kept as a record in ``benchmarks/results/<sweep>/trials.json``
(benchmarks/study.py), committed: the sweeps take hours more than one machine is held, so a
later machine runs only the trials that have no record (or whose record a changed preset made stale) and
the report is written from the records alone. The straight lines of the records' envs are cached beside
them (``baselines.json``, ``validation_line.json``).

The report holds, per group of seeds, the final policy's return on the 30 evaluation episodes (seeds
10000+) as IQM and mean with rliable's 95 % intervals beside the best straight line on the same episodes,
the seed-by-seed gaps, whether the goal holds and by how much it misses; at N = 3, which learner wins and
by how much; the minutes each run took; curves of validation return (the trainer's 20 episodes from seed
20000, the only ones the search chose on) against training wall-clock, beside the paper learner's (the
records of ``learners_n1_paper.yaml`` and ``learners_n3_paper.yaml``) and the best line on those validation
episodes; the minutes each seed took to reach that line; and how the final policies fly (speed
flown and heading error). Needs the ``sweep`` extra (rliable, matplotlib).
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from marl_uav.baselines import speed_sweep, sweep_speeds_mps
from marl_uav.config import ConfigError, env_config_from_dict
from marl_uav.experiment.evaluate import FlightRecorder
from marl_uav.experiment.sweep_report import (
    baselines_for, best_line, format_estimate, format_number, group_trials, interval_estimates, iqm_difference,
)
from marl_uav.experiment.train import VALIDATION_SEED
from study import IMAGES, benchmark_parser, deadlines, image_link, read_records, run_and_record

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = ROOT / "configs" / "sweeps"
RECORDS = ROOT / "benchmarks" / "results"
MAIN = ("learners_n1.yaml", "learners_n3.yaml")
ABLATION = "learners_ablation.yaml"
PAPERS = ("learners_n1_paper.yaml", "learners_n3_paper.yaml")
TOLERANCE_N1 = -2.0  # point 2: no seed more than 2 % below the best line
BUDGET_MIN = 30.0  # point 4: minutes of wall-clock a run


def validation_line(records: Path, env_dict: dict, episodes: int) -> tuple[float, float]:
    """The best straight line (speed, return) of a 0.5-m/s sweep on the trainer's validation episodes, cached in
    ``records/validation_line.json``: the reference the curves are read against, chosen on no evaluation
    episode."""
    path = records / "validation_line.json"
    cache = json.loads(path.read_text()) if path.is_file() else {}
    key = json.dumps([env_dict, episodes], sort_keys=True)
    if key not in cache:
        config = env_config_from_dict(env_dict, "a trial's record")
        points = speed_sweep(config, sweep_speeds_mps(config), episodes, seed=VALIDATION_SEED)
        best = max(points, key=lambda p: p["team"]["return"][0])
        cache[key] = [best["speed_mps"], best["team"]["return"][0]]
        path.write_text(json.dumps(cache, indent=1) + "\n")
    speed, value = cache[key]
    return float(speed), float(value)


def env_key(env_dict: dict) -> str:
    """One env's identity across runs: its config's env section with every field an older run's file lacks at its
    default (the paper learner's sweep predates the env's later options)."""
    return json.dumps(asdict(env_config_from_dict(env_dict, "a trial's record")), sort_keys=True)


def curve(record: dict) -> tuple[np.ndarray, np.ndarray]:
    """(training minutes, validation return) at each validation of a recorded run."""
    return np.array(record["validation"]["minutes"]), np.array(record["validation"]["returns"])


def minutes_to_reach(minutes: np.ndarray, returns: np.ndarray, line: float) -> float | None:
    """The first validation's minutes at which the run returns at least ``line`` (None: never)."""
    hits = np.nonzero(returns >= line)[0]
    return float(minutes[hits[0]]) if len(hits) else None


def _pct(value: float, line: float) -> float:
    return 100 * (value - line) / abs(line)


def _label(axes: dict[str, str], among: list[dict[str, str]]) -> str:
    """The axes (seed aside) whose values not every one of ``among`` shares: what sets ``axes`` apart from them
    (all of them when ``among`` is ``axes`` alone)."""
    apart = [f"{k}={v}" for k, v in axes.items()
             if k != "seed" and (len(among) < 2 or not all(other.get(k) == v for other in among))]
    return ", ".join(apart) or "all"


def named_groups(trials: list[dict]) -> dict[str, list[dict]]:
    """The sweep report's groups of seeds, each named by the axes it does not share with every other group
    (``train.algo=maddpg, config=multi_uav_tuned`` rather than the whole trial name)."""
    groups = list(group_trials(trials).values())
    firsts = [members[0]["axes"] for members in groups]
    return {_label(members[0]["axes"], firsts): members for members in groups}


def _rerun(sweep_file: str) -> str:
    return (f"`python benchmarks/learners.py --out ~/sweeps` runs what is missing (alone: `python -m marl_uav.sweep "
            f"configs/sweeps/{sweep_file} --out ~/sweeps/{Path(sweep_file).stem}`)")


def goal_table(records: Path, sweep_file: str, n1: bool, expected: int) -> tuple[list[str], dict]:
    """The table of point 2 (``n1``) or 3 for one sweep of ``expected`` trials, and its groups for the others."""
    folder = records / Path(sweep_file).stem
    trials = list(read_records(folder).values())
    groups = named_groups(trials)
    if not trials:
        return [f"`{sweep_file}` has no recorded trial yet: {_rerun(sweep_file)}."], {"dir": folder, "groups": {}}
    lines = [f"From `{sweep_file}` ({len(trials)} of its {expected} trials recorded in "
             f"`benchmarks/results/{folder.name}/`), the final policy (`latest`) of each seed on the "
             f"{trials[0]['episodes']} evaluation episodes:", "",
             "| group | seeds | return, IQM [95 % CI] | mean [95 % CI] | best straight line | IQM gap | seeds' gaps "
             "| goal | minutes per run (max) |", "|---|---|---|---|---|---|---|---|---|"]
    for name, members in groups.items():
        speed, line = best_line(baselines_for(folder, members[0]["env"], members[0]["episodes"]))
        line = line["return"]
        scores = np.array([t["results"]["latest"]["return"] for t in members])
        est = interval_estimates(scores)
        gaps = [_pct(s, line) for s in scores]
        if n1:
            met = est["iqm"][0] >= line and min(gaps) >= TOLERANCE_N1
            verdict = "met" if met else (f"not met: IQM {_pct(est['iqm'][0], line):+.1f} %, worst seed "
                                         f"{min(gaps):+.1f} % (allowed {TOLERANCE_N1:+.0f} %)")
        else:
            verdict = "met" if est["iqm"][0] >= line else f"not met by {_pct(est['iqm'][0], line):+.1f} %"
        minutes = [t["minutes"] for t in members]
        lines.append(f"| {name} | {len(members)} | {format_estimate(est['iqm'])} | {format_estimate(est['mean'])} "
                     f"| {format_number(line)} ({speed:g} m/s) | {_pct(est['iqm'][0], line):+.1f} % | "
                     + ", ".join(f"{g:+.1f}" for g in gaps) + f" | {verdict} | {np.mean(minutes):.1f} "
                     f"({np.max(minutes):.1f}) |")
    if len(trials) < expected:
        lines += ["", f"The other {expected - len(trials)} trials have no record yet: {_rerun(sweep_file)}."]
    if not n1:
        lines += ["", *winners(folder, groups)]
    return lines, {"dir": folder, "groups": groups}


def winners(folder: Path, groups: dict[str, list[dict]]) -> list[str]:
    """Point 3's comparison: per env config with two groups, the one with the higher final IQM, by how much (its
    IQM less the other's, with rliable's 95 % interval) and whether it matches the best line."""
    by_env: dict[str, list[tuple[dict, np.ndarray]]] = {}
    for members in groups.values():
        scores = np.array([t["results"]["latest"]["return"] for t in members])
        by_env.setdefault(env_key(members[0]["env"]), []).append((members[0], scores))
    lines = []
    for entries in by_env.values():
        if len(entries) != 2:
            continue
        ranked = sorted(((interval_estimates(scores)["iqm"][0], trial, scores) for trial, scores in entries),
                        key=lambda e: -e[0])
        (iqm, first, a), (_, second, b) = ranked
        gap = iqm_difference(a, b)
        line = best_line(baselines_for(folder, first["env"], first["episodes"]))[1]["return"]
        pair = [first["axes"], second["axes"]]
        lines.append(f"- {_env_name(first['env'])}: **{_label(first['axes'], pair)}** wins over "
                     f"{_label(second['axes'], pair)} by "
                     f"{format_number(gap[0])} [{format_number(gap[1])}, {format_number(gap[2])}] in IQM "
                     f"({100 * gap[0] / abs(line):+.1f} % of the line's return"
                     + ("" if gap[1] > 0 else "; the interval holds 0: these seeds do not tell the two apart")
                     + "); the winner " + ("matches the best line." if iqm >= line
                                           else f"misses the best line by {_pct(iqm, line):+.1f} %."))
    return lines


def _env_name(env_dict: dict) -> str:
    return f"{env_dict['num_uavs']} UAV(s), {'static' if not env_dict['mobile_devices'] else 'mobile'}"


def curves_section(records: Path, images: Path, sweeps: list[dict], papers: list[Path], report: Path) -> list[str]:
    """One figure per env config: each group's validation curves against minutes, the paper learner's, the line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_env: dict[str, list[tuple[str, list[dict]]]] = {}
    for sweep in sweeps:
        for name, members in sweep["groups"].items():
            by_env.setdefault(env_key(members[0]["env"]), []).append((name, members))
    paper_runs: dict[str, list[dict]] = {}  # the paper learner's records by env
    for paper in papers:
        for record in read_records(paper).values():
            paper_runs.setdefault(env_key(record["env"]), []).append(record)
    if not by_env:
        return ["No run is recorded yet.", ""]
    episodes = {t["validation"]["episodes"] for groups in by_env.values() for _, members in groups for t in members}
    episodes |= {r["validation"]["episodes"] for runs in paper_runs.values() for r in runs}
    if len(episodes) != 1:
        raise ConfigError(f"the runs validate on different numbers of episodes ({sorted(episodes)}): their curves "
                          "cannot share one straight line")
    (episodes,) = episodes
    lines = [f"Validation return ({episodes} episodes from seed {VALIDATION_SEED}, noiseless policy) "
             "against the minutes of training; thin lines are seeds, thick ones their mean at each validation; "
             "the dashed line is the best straight line on the same validation episodes.", ""]
    table = ["| env | group | seeds reaching the line | minutes to reach it, per seed |", "|---|---|---|---|"]
    for k, (key, groups) in enumerate(by_env.items()):
        env_dict = json.loads(key)
        speed, line = validation_line(records, env_dict, episodes)
        fig, ax = plt.subplots(figsize=(8, 4.5))
        entries = [(name, [curve(t) for t in members]) for name, members in groups]
        if key in paper_runs:
            entries.append(("paper learner (Algorithm 1)", [curve(r) for r in paper_runs[key]]))
        for color, (name, curves) in zip(plt.rcParams["axes.prop_cycle"].by_key()["color"], entries):
            for minutes, returns in curves:
                ax.plot(minutes, returns, color=color, alpha=0.25, linewidth=0.8)
            size = min(len(c[0]) for c in curves)
            ax.plot(np.mean([c[0][:size] for c in curves], axis=0), np.mean([c[1][:size] for c in curves], axis=0),
                    color=color, linewidth=2, label=name)
            reached = [minutes_to_reach(m, r, line) for m, r in curves]
            table.append(f"| {_env_name(env_dict)} | {name} | {sum(m is not None for m in reached)} of "
                         f"{len(reached)} | " + ", ".join("-" if m is None else f"{m:.1f}" for m in reached) + " |")
        ax.axhline(line, color="black", linestyle="--", label=f"best straight line ({speed:g} m/s)")
        ax.axvline(BUDGET_MIN, color="grey", linestyle=":", label=f"{BUDGET_MIN:.0f} min")
        values = np.concatenate([returns for _, curves in entries for _, returns in curves] + [[line]])
        # Early, far-off validations are cut off, but never a group's best validation: each curve shows its peak.
        peaks = min(returns.max() for _, curves in entries for _, returns in curves)
        low, high = max(values.min(), min(line - 0.5 * abs(line), peaks)), values.max()
        ax.set_ylim(low - 0.05 * (high - low), high + 0.05 * (high - low))
        ax.set_xlabel("training wall-clock (min)")
        ax.set_ylabel("validation return (w . r)")
        ax.set_title(f"N = {env_dict['num_uavs']}, {env_dict['mobile_devices']} mobile devices")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        path = images / f"learners-curves-{k}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        lines.append(f"![validation return against minutes]({image_link(path, report)})")
        lines.append("")
    return lines + table + [""]


def flight_section(sweeps: list[dict]) -> list[str]:
    """How each group's final policies flew over the evaluation episodes (mean over seeds and UAVs, as recorded)."""
    lines = [f"On the steps begun more than {FlightRecorder.FAR_M:.0f} m from the target, over each seed's evaluation "
             "episodes, mean over seeds and UAVs (the straight line flies its speed with no heading error; the speed "
             "is the one flown, after the slot fit):", "",
             "| env | group | speed flown (m/s) | the best line's (m/s) | heading error, mean (deg) | median (deg) | "
             "steps more than 30 deg off |", "|---|---|---|---|---|---|---|"]
    for sweep in sweeps:
        for name, members in sweep["groups"].items():
            mean = {k: np.mean([t["flight"][k] for t in members]) for k in members[0]["flight"]}
            speed = best_line(baselines_for(sweep["dir"], members[0]["env"], members[0]["episodes"]))[0]
            lines.append(f"| {_env_name(members[0]['env'])} | {name} | {mean['speed_mps']:.1f} | "
                         f"{speed:g} | {mean['heading_error_deg']:.1f} | "
                         f"{mean['median_heading_error_deg']:.1f} | {100 * mean['off_30_deg']:.0f} % |")
    return lines + [""]


ABLATION_BASE = ("learners_n1", "config=paper_static_tuned")  # the preset the ablation undoes: its seeds 1-3


def ablation_section(records: Path) -> list[str]:
    """The preset, then each of its changes undone: final return beside the best line and what the change buys
    (the preset's IQM less the undone one's, with its 95 % interval), from the same seeds 1-3."""
    folder = records / Path(ABLATION).stem
    trials = list(read_records(folder).values())
    if not trials:
        return [f"The ablation has no recorded trial yet: {_rerun(ABLATION)}.", ""]
    base_folder, base_group = ABLATION_BASE
    seeds = {t["axes"]["seed"] for t in trials}
    preset = [t for t in group_trials(list(read_records(records / base_folder).values())).get(base_group, [])
              if t["axes"]["seed"] in seeds]
    preset_scores = np.array([t["results"]["latest"]["return"] for t in preset])
    line = best_line(baselines_for(folder, trials[0]["env"], trials[0]["episodes"]))[1]["return"]
    lines = ["| trial | seeds | final return, IQM [95 % CI] | against the best line | what the change buys: the "
             "preset's IQM less this one's [95 % CI] | best validated, IQM [95 % CI] | minutes a run |",
             "|---|---|---|---|---|---|---|"]
    groups = {"the preset (nothing undone; learners_n1.yaml's paper_static_tuned trials)": preset,
              **{f"undone: {name}": members for name, members in named_groups(trials).items()}}
    for name, members in groups.items():
        if not members:
            continue
        cells = {}
        for which in ("latest", "best"):
            scores = np.array([t["results"][which]["return"] for t in members if which in t["results"]])
            cells[which] = interval_estimates(scores)["iqm"] if len(scores) else None
        scores = np.array([t["results"]["latest"]["return"] for t in members])
        buys = "-" if members is preset or not len(preset_scores) else format_estimate(
            iqm_difference(preset_scores, scores))
        best = format_estimate(cells["best"]) if cells["best"] else "-"
        minutes = np.mean([t["minutes"] for t in members])
        lines.append(f"| {name} | {len(members)} | {format_estimate(cells['latest'])} | "
                     f"{_pct(cells['latest'][0], line):+.1f} % | {buys} | {best} | {minutes:.1f} |")
    return lines + ["", f"The best straight line on these episodes returns {format_number(line)}. A positive "
                    "difference is what the change adds to the preset's return; an interval that spans 0 says the "
                    "ablation's 3 seeds cannot tell the two apart.", ""]


def main() -> int:
    parser = benchmark_parser(__doc__.splitlines()[0], ROOT / "docs" / "results" / "learners.md", RECORDS, SWEEPS)
    args = parser.parse_args()
    try:
        limits = deadlines(args)
        expected = {name: len(run_and_record(args.sweeps / name, args.out / Path(name).stem,
                                             args.records / Path(name).stem, args.workers, not args.report_only,
                                             **limits).trials)
                    for name in (*MAIN, *PAPERS, ABLATION)}
        images = IMAGES
        images.mkdir(parents=True, exist_ok=True)
        sections, sweeps = [], []
        for name, n1 in zip(MAIN, (True, False)):
            table, sweep = goal_table(args.records, name, n1, expected[name])
            sections += [f"## {'N = 1 (point 2)' if n1 else 'N = 3 (point 3)'}", "", *table, ""]
            sweeps.append(sweep)
        papers = [args.records / Path(name).stem for name in PAPERS]
        sections += ["## Validation return against wall-clock (point 4)", "",
                     *curves_section(args.records, images, sweeps, papers, args.report)]
        sections += ["## Ablation (point 5)", "", *ablation_section(args.records)]
        sections += ["## How the final policies fly", "", *flight_section(sweeps)]
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = str(args.out).replace(str(Path.home()), "~")
    header = ["# Learners against the best straight line (issue 15)", "",
              f"Written by `python benchmarks/learners.py --out {out}` (`--report-only` to rebuild it from the records "
              "in `benchmarks/results/` alone). The preset, how it was chosen and every trial of the search: "
              "[learner-search.md](learner-search.md).", ""]
    args.report.write_text("\n".join(header + sections) + "\n")
    print(f"wrote {args.report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
