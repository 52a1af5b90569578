"""The report of a sweep, rebuilt from its run directories alone: ``python -m marl_uav.sweep report DIR``.

Writes into ``DIR``:

- ``sweep.csv``: one row per finished trial, its axis values (from its folder name) and, for each
  evaluated checkpoint, the mean over its evaluation episodes of every team metric
  (``latest.return``, ``best.served``, ...);
- ``report.md``: per group of trials that differ only in seed, for each checkpoint and metric, the
  IQM and the mean over seeds with 95 % stratified-bootstrap confidence intervals, computed by
  **rliable** (``get_interval_estimates`` with its ``aggregate_iqm`` and ``aggregate_mean``), beside
  the straight-line baselines on the same evaluation episodes;
- ``report.png``: each group's return (IQM and its interval, both checkpoints) beside the best
  straight line's.

The baselines are V_max, V_ME, V_MR and the best constant speed of a 0.5-m/s sweep, each played on
the trials' evaluation seeds with the env config of the group (kept in ``baselines.json`` so that
a second report does not play them again). The best speed is picked on those same episodes: that
favours the baseline, never the learner. Needs the ``sweep`` extra (rliable, matplotlib).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from marl_uav.baselines import baseline_speed_mps, speed_sweep, sweep_speeds_mps
from marl_uav.config import ConfigError, env_config_from_dict
from marl_uav.experiment.evaluate import EVALUATION_SEED
from marl_uav.metrics import TEAM_METRICS, defined

#: Bootstrap resamples of each interval (rliable's default is 50,000; 10,000 gives the same two digits here).
BOOTSTRAP_REPS = 10_000
CONFIDENCE = 0.95
BASELINES_FILE = "baselines.json"
BEST_LINE = "best straight line"  # the key of the best constant speed in baselines_for's result, "... (12.5 m/s)"


def trial_axes(name: str) -> dict[str, str]:
    """The axis values of a trial from its folder name ``axis=value,...``; a value may hold commas (a list,
    ``algo.weight_factors=[100.0,100.0,3.0,1.0]``): a part starts only where ``key=`` does."""
    return dict(part.split("=", 1) for part in re.split(r",(?=[\w.]+=)", name) if "=" in part)


def read_trials(out: Path) -> list[dict[str, Any]]:
    """Every finished trial under ``out/trials``: name, axes, env config, evaluation episodes and results."""
    trials = []
    for run_dir in sorted((out / "trials").glob("*/")):
        evaluation_path = run_dir / "evaluation.json"
        if not evaluation_path.is_file():
            continue
        evaluation = json.loads(evaluation_path.read_text())
        config = yaml.safe_load((run_dir / "config.yaml").read_text())
        trials.append({"name": run_dir.name, "axes": trial_axes(run_dir.name), "env": config["env"],
                       "results": {which: {k: mean for k, (mean, _) in r["team"].items()}
                                   for which, r in evaluation.items()},
                       "episodes": _episodes_of(next(iter(evaluation.values()))["title"])})
    return trials


def _episodes_of(title: str) -> int:
    """The number of evaluation episodes, from evaluate's title ('..., 30 episode(s) from seed 10000')."""
    return int(title.rsplit(" episode(s) from seed", 1)[0].rsplit(" ", 1)[-1])


def group_key(axes: Iterable[tuple[str, Any]]) -> str:
    """The name of a group of trials that differ only in seed: their other ``(axis, value)`` pairs, as in a trial's
    folder name (``num_uavs=4,association=nearest``), or "all" where seed is the only axis."""
    return ",".join(f"{k}={v}" for k, v in axes if k != "seed") or "all"


def group_trials(trials: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Trials that differ only in seed, by :func:`group_key` of their axes."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for trial in trials:
        groups.setdefault(group_key(trial["axes"].items()), []).append(trial)
    return groups


def _bootstrap(scores: np.ndarray | tuple[np.ndarray, ...], aggregate, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """rliable's point estimates and 95 % percentile intervals of ``aggregate`` over ``scores``: one (runs, 1)
    array (a stratified bootstrap over its runs) or a tuple of them (each resampled on its own)."""
    from rliable import library as rly

    # rliable 1.2's bootstraps draw their resamples from numpy's global generator (np.random.choice in their
    # update_indices), whatever random_state they are given. So that a report is repeatable, that generator is
    # seeded for this call alone and given back its state afterwards: nothing else of the process sees it change.
    saved = np.random.get_state()
    try:
        np.random.seed(seed)
        with warnings.catch_warnings():  # arch, below rliable, would rather have a Generator than a RandomState
            warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
            points, intervals = rly.get_interval_estimates(
                {"x": scores}, aggregate, reps=BOOTSTRAP_REPS, confidence_interval_size=CONFIDENCE,
                random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(saved)
    return np.atleast_1d(points["x"]), np.asarray(intervals["x"]).reshape(2, -1)


def interval_estimates(per_seed: np.ndarray, seed: int = 0) -> dict[str, tuple[float, float, float]]:
    """IQM and mean over seeds of ``per_seed`` (shape (seeds,)), each with its 95 % stratified-bootstrap interval:
    ``{"iqm": (point, low, high), "mean": (...)}``, from rliable."""
    from rliable import metrics

    def aggregate(scores: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_mean(scores)])

    per_seed = defined(per_seed)
    if not len(per_seed):
        return {name: (math.nan, math.nan, math.nan) for name in ("iqm", "mean")}
    points, intervals = _bootstrap(per_seed.reshape(-1, 1), aggregate, seed)
    return {name: (float(points[k]), float(intervals[0, k]), float(intervals[1, k]))
            for k, name in enumerate(("iqm", "mean"))}


def mean_interval(values: np.ndarray, seed: int = 0) -> tuple[float, float, float]:
    """The mean of ``values`` (a deterministic policy's figure per evaluation episode) and its 95 % percentile
    bootstrap interval over them: ``(point, low, high)``, the statistic :func:`interval_estimates` gives as "mean",
    from scipy's vectorised bootstrap. rliable draws its resamples in a Python loop (about 5 s an interval), and a
    report of many cells needs hundreds of heuristic intervals; learners' few-seed figures stay rliable's."""
    from scipy.stats import bootstrap

    values = defined(values)
    if len(values) < 2:  # no spread to resample
        point = float(values[0]) if len(values) else math.nan
        return point, point, point
    result = bootstrap((values,), np.mean, n_resamples=BOOTSTRAP_REPS, confidence_level=CONFIDENCE,
                       method="percentile", vectorized=True, rng=np.random.default_rng(seed))
    return float(values.mean()), float(result.confidence_interval.low), float(result.confidence_interval.high)


def iqm_difference(first: np.ndarray, second: np.ndarray, seed: int = 0) -> tuple[float, float, float]:
    """IQM of ``first``'s seeds less that of ``second``'s, with its 95 % interval: rliable's independent stratified
    bootstrap, each group's seeds resampled on their own (two learners' seeds share no randomness)."""
    from rliable import metrics

    def aggregate(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(a) - metrics.aggregate_iqm(b)])

    points, intervals = _bootstrap((first.reshape(-1, 1), second.reshape(-1, 1)), aggregate, seed)
    return float(points[0]), float(intervals[0, 0]), float(intervals[1, 0])


def cache_key(env_dict: dict[str, Any], episodes: int) -> str:
    """The key of what an env config played over ``episodes`` evaluation episodes, in a JSON cache."""
    return hashlib.sha256(json.dumps([env_dict, episodes], sort_keys=True).encode()).hexdigest()[:16]


def baselines_for(out: Path, env_dict: dict[str, Any], episodes: int) -> dict[str, dict[str, float]]:
    """The straight-line baselines' mean team metrics on the evaluation episodes, cached in baselines.json."""
    key = cache_key(env_dict, episodes)
    path = out / BASELINES_FILE
    cache = json.loads(path.read_text()) if path.is_file() else {}
    if key not in cache:
        config = env_config_from_dict(env_dict, "a trial's config.yaml")
        points = speed_sweep(config, sweep_speeds_mps(config), episodes, seed=EVALUATION_SEED)
        means = {p["speed_mps"]: {k: m for k, (m, _) in p["team"].items()} for p in points}
        best = max(means, key=lambda speed: means[speed]["return"])
        lines = {f"{name} ({baseline_speed_mps(name, config):.1f} m/s)":
                 means[baseline_speed_mps(name, config)] for name in ("vmax", "vme", "vmr")}
        lines[f"{BEST_LINE} ({best:g} m/s)"] = means[best]
        cache[key] = lines
        path.write_text(json.dumps(cache, indent=1))
    return cache[key]


def best_line(baselines: dict[str, dict[str, float]]) -> tuple[float, dict[str, float]]:
    """The best straight line of :func:`baselines_for`'s result: its speed (m/s), read off its key "... (12.5 m/s)",
    and its metrics."""
    name = next(k for k in baselines if k.startswith(BEST_LINE))
    return float(name.removeprefix(BEST_LINE).strip().removeprefix("(").removesuffix(" m/s)")), baselines[name]


def format_number(value: float) -> str:
    """Four significant digits, but whole numbers from 10,000 on (a return of -386012, not -3.86e+05); "-" for an
    undefined (NaN) figure."""
    if math.isnan(value):
        return "-"
    return f"{value:.0f}" if abs(value) >= 1e4 else f"{value:.4g}"


def format_estimate(estimate: tuple[float, float, float]) -> str:
    """``point [low, high]``, each as :func:`format_number` writes it; "-" for an undefined figure."""
    if math.isnan(estimate[0]):
        return "-"
    point, low, high = map(format_number, estimate)
    return f"{point} [{low}, {high}]"


def write_report(out: Path) -> Path:
    """Write sweep.csv, report.md and report.png of the sweep in ``out``; return the path of report.md."""
    trials = read_trials(out)
    if not trials:
        raise ConfigError(f"{out}: no finished trial (no trials/*/evaluation.json) to report on")
    checkpoints = sorted({which for t in trials for which in t["results"]}, key=("latest", "best").index)
    metrics = reported_metrics(trials)
    _write_csv(out / "sweep.csv", trials, checkpoints, metrics)
    groups = group_trials(trials)
    lines = [f"# Sweep report: `{out.name}`", "",
             f"Written by `python -m marl_uav.sweep report {out}` from {len(trials)} finished trial(s). Each trial's "
             "score is its mean over its evaluation episodes (seeds 10000+); across the seeds of a group: the IQM "
             f"and the mean, each with its {CONFIDENCE:.0%} stratified-bootstrap confidence interval "
             f"(rliable, {BOOTSTRAP_REPS} resamples), as `point [low, high]`. `latest` is the final policy, "
             "`best` the checkpoint chosen on the trainer's validation episodes (seeds 20000+).", ""]
    figure = []
    for name, members in groups.items():
        episodes = members[0]["episodes"]
        envs = {json.dumps(t["env"], sort_keys=True) for t in members}
        if len(envs) > 1:
            raise ConfigError(f"{out}: the trials of group {name!r} have different env configs; they differ in more "
                              "than their seed")
        baselines = baselines_for(out, members[0]["env"], episodes)
        _, line_metrics = best_line(baselines)
        seeds = ", ".join(sorted((t["axes"].get("seed", "?") for t in members), key=str))
        lines += [f"## {name}", "", f"{len(members)} seed(s) ({seeds}), {episodes} evaluation episodes each, "
                  f"N = {members[0]['env']['num_uavs']}.", ""]
        lines += ["| checkpoint | metric | IQM [95 % CI] | mean [95 % CI] | " + " | ".join(baselines) + " |",
                  "|---|---|---|---|" + "---|" * len(baselines)]
        for which in checkpoints:
            for metric in metrics:
                scores = np.array([t["results"][which][metric] for t in members if which in t["results"]])
                if not len(scores):
                    continue
                estimates = interval_estimates(scores)
                if metric == "return":
                    figure.append((f"{name}, {which}", estimates["iqm"], line_metrics["return"]))
                row = " | ".join(format_number(baselines[b][metric]) for b in baselines)
                lines.append(f"| {which} | {metric} | {format_estimate(estimates['iqm'])} | "
                             f"{format_estimate(estimates['mean'])} | {row} |")
        for which in checkpoints:
            returns = np.array([t["results"][which]["return"] for t in members if which in t["results"]])
            gap = 100 * (returns - line_metrics["return"]) / abs(line_metrics["return"])
            lines += ["", f"`{which}` against the best straight line, seed by seed: "
                      + ", ".join(f"{g:+.1f} %" for g in gap)]
        lines.append("")
    lines += ["![returns of the groups with their intervals](report.png)", ""]
    _plot(out / "report.png", figure)
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def reported_metrics(trials: list[dict[str, Any]]) -> list[str]:
    """The team metrics that every trial's evaluation holds: trials evaluated before a metric existed (a sweep
    that spans versions) leave it out of the report rather than fail it."""
    return [m for m in TEAM_METRICS if all(m in result for t in trials for result in t["results"].values())]


def _write_csv(path: Path, trials: list[dict[str, Any]], checkpoints: list[str], metrics: list[str]) -> None:
    axes = list(dict.fromkeys(k for t in trials for k in t["axes"]))
    columns = ["trial", *axes, *(f"{which}.{m}" for which in checkpoints for m in metrics)]
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns)
        writer.writeheader()
        for t in trials:
            row = {"trial": t["name"], **t["axes"]}
            row |= {f"{which}.{m}": t["results"][which][m] for which in t["results"] for m in metrics}
            writer.writerow(row)


def _plot(path: Path, figure: list[tuple[str, tuple[float, float, float], float]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 0.55 * len(figure) + 1.5))
    for k, (label, (point, low, high), line) in enumerate(figure):
        ax.errorbar(point, k, xerr=[[point - low], [high - point]], fmt="o", color="tab:blue", capsize=4)
        ax.plot([line], [k], "|", color="tab:orange", markersize=18, markeredgewidth=2)
    ax.set_yticks(range(len(figure)), [label for label, _, _ in figure])
    ax.set_xlabel("return (w . r): IQM over seeds with its 95 % interval; orange: best straight line")
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
