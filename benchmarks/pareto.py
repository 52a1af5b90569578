"""Issue 18's fronts: runs their sweeps, scores each method's front and writes docs/pareto.md.

    python benchmarks/pareto.py --out ~/sweeps           # run what is not recorded yet, then write the report
    python benchmarks/pareto.py --report-only            # the report from the records alone

What is compared, on ``configs/paper_static.yaml`` (N = 1) and ``configs/multi_uav.yaml`` (N = 3, team
objectives), each a point of objectives per policy, the mean over the 30 evaluation episodes (seeds 10000+):

- the straight line at every speed of a 0.5-m/s sweep (one family, deterministic);
- ``pareto_n1.yaml``: issue 15's tuned learner trained at each weight of ``simplex_grid(3)`` (10 weights, 3 seeds;
  the centre's seeds are ``learners_n1.yaml``'s paper_static_tuned trials), its final policy;
- ``pareto_conditioned_n1.yaml`` / ``_n3.yaml``: the preference-conditioned learner (``algo.preference:
  sampled``), 3 seeds, each final policy evaluated at every preference of ``simplex_grid(6)`` (28, which hold the
  10 of ``simplex_grid(3)``) while its run directory is there (a record's ``front``);
- ``benchmarks/pareto_capql.py``'s records: morl-baselines' CAPQL on the same budget and evaluation, on the env's
  own actions and (``--moves target``) on the speed alone, flown as our tuned learner flies its commands, and
  there with its weights drawn over the whole simplex (``--weights simplex``) rather than near the centre.

The objectives are the sum rate (bit/s/Hz, what r_dc sums), the harvested energy (uJ) and minus the propulsion
energy of flight and hover (kJ: the reward counts flight power only, but a hover's rotors spin too, so serving
more costs energy), all maximised. A front is scored by its hypervolume
(:func:`marl_uav.multi_objective.front.hypervolume`, pymoo's indicator) over objectives normalised by the bounds
of :func:`bounds` with the lower bounds as reference point, and by its expected utility over the preferences of
``simplex_grid(3)`` on the same normalised objectives. As in ``benchmarks/learners.py`` every finished trial is
a record in ``benchmarks/results/<sweep>/`` (in git); the lines are cached in
``benchmarks/results/pareto/lines.json``. Needs the ``sweep`` and ``mo`` extras (rliable, matplotlib, pymoo).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from marl_uav.baselines import evaluate, speed_sweep, sweep_speeds_mps
from marl_uav.config import ConfigError, EnvConfig, load_env_config, to_plain
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.evaluate import EVALUATION_SEED
from marl_uav.experiment.sweep import load_sweep
from marl_uav.experiment.sweep_report import cache_key, format_number, group_trials, interval_estimates
from marl_uav.multi_objective import preference_of, simplex_grid, weights_of
from marl_uav.multi_objective.front import expected_utility, hypervolume, non_dominated, normalise
from marl_uav.physics import propulsion_power_w
from study import (
    CAPQL_STEPS, FINE_GRID, IMAGES, KEPT, benchmark_parser, current, deadlines, front, read_records, run_and_record,
)

ROOT = Path(__file__).resolve().parent.parent
SWEEPS = ROOT / "configs" / "sweeps"
RECORDS = ROOT / "benchmarks" / "results"
FOLDER = "pareto"  # the records folder of the lines and of CAPQL
FIXED, CONDITIONED, CONDITIONED_N3 = "pareto_n1", "pareto_conditioned_n1", "pareto_conditioned_n3"
CENTRE = ("learners_n1", "config=paper_static_tuned")  # the fixed-weight sweep's centre: these records' seeds 1-3
SEEDS = (1, 2, 3)
GRID = 3  # simplex_grid divisions of the fixed-weight runs' weights (FINE_GRID: the conditioned policies' evaluation)
FINE_POINTS = (FINE_GRID + 1) * (FINE_GRID + 2) // 2
OBJECTIVES = ("sum rate (bit/s/Hz)", "harvested energy (uJ)", "-propulsion energy (kJ)")
#: Upper bounds of the sum rate and the harvested energy per UAV: round numbers above every point measured
#: (the report checks it); the propulsion energy's bounds are physical (:func:`bounds`).
SUM_RATE_PER_UAV, HARVEST_PER_UAV_UJ = 400.0, 400.0
OVERRUN = 1.1  # the last hover may run past the mission time: the most energy is the most power over 1.1 missions
#: CAPQL's records (pareto_capql.py --moves env / target, --weights simplex) under records/FOLDER, by the method's
#: name in the tables.
CAPQL_FOLDERS = {"CAPQL (morl-baselines) on the env's actions, one run": "capql",
                 "CAPQL flying the tuned learner's moves, one run": "capql_target",
                 "CAPQL (morl-baselines) on the env's actions, weights over the whole simplex, one run":
                     "capql_simplex",
                 "CAPQL flying the tuned learner's moves, weights over the whole simplex, one run":
                     "capql_target_simplex"}
EPISODES = 30  # evaluation episodes of every point


def objectives(team: dict[str, float]) -> np.ndarray:
    """A policy's objective vector of its mean team metrics: sum rate, harvested energy, -propulsion energy (kJ)."""
    return np.array([team["sum_rate"], team["harvested_energy_uj"],
                     -(team["flight_energy_j"] + team["hover_energy_j"]) / 1e3])


def bounds(config: EnvConfig) -> tuple[np.ndarray, np.ndarray]:
    """The normalisation's bounds (low, high) for N UAVs: sum rate in [0, N 400], harvest in [0, N 400 uJ],
    propulsion energy between N P_min T (every UAV at the max-endurance speed all mission) and N P_max 1.1 T."""
    n, speeds = config.num_uavs, np.linspace(0.0, config.max_speed_mps, 2001)
    power = propulsion_power_w(speeds, **config.rotor_kwargs())
    least, most = n * power.min() * config.mission_s / 1e3, n * power.max() * OVERRUN * config.mission_s / 1e3
    return np.array([0.0, 0.0, -most]), np.array([n * SUM_RATE_PER_UAV, n * HARVEST_PER_UAV_UJ, -least])


def front_of_run(run_dir: Path, episodes: int) -> list[dict[str, Any]]:
    """A preference-conditioned run's final policy at every preference (:func:`front`; a record's ``front``,
    measured while the run directory exists)."""
    experiment, learner, _ = load_trained(run_dir)

    def act_for(weights: tuple[float, ...], lam: np.ndarray):
        learner.set_preference(weights)
        return lambda obs: learner.act(obs, explore=False)

    return front(experiment.env, act_for, episodes, experiment.moves)


def lines(folder: Path, config: EnvConfig, episodes: int) -> list[dict[str, Any]]:
    """The straight line at every speed of :func:`sweep_speeds_mps`: speed and mean team metrics, cached in
    ``folder/lines.json`` by env and episodes."""
    key = cache_key(to_plain(config), episodes)
    path = folder / "lines.json"
    cache = json.loads(path.read_text()) if path.is_file() else {}
    if key not in cache:
        print(f"straight lines at N = {config.num_uavs}: a speed sweep over {episodes} episodes", flush=True)
        points = speed_sweep(config, sweep_speeds_mps(config), episodes, seed=EVALUATION_SEED)
        cache[key] = [{"speed_mps": p["speed_mps"], "team": {k: p["team"][k][0] for k in KEPT}} for p in points]
        folder.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(cache, indent=1) + "\n")
    return cache[key]


class Method:
    """A method's fronts: per seed (or one, for the lines) the objective points (M, 3) and the preference each
    point was asked for ((M, 3), None for the lines), and what a front cost: its training minutes and, for our
    learners, its training episodes (the budget point 2 weighs)."""

    def __init__(self, name: str, points: dict[str, np.ndarray], preferences: dict[str, np.ndarray] | None,
                 minutes: dict[str, float], episodes: dict[str, float] | None = None) -> None:
        self.name, self.points, self.preferences, self.minutes = name, points, preferences, minutes
        self.episodes = episodes or {}

    def coarse(self) -> Method:
        """The same method at the preferences of ``simplex_grid(GRID)`` only (the fixed-weight runs' weights)."""
        if self.preferences is None:
            return self
        grid = simplex_grid(GRID)
        keep = {s: np.array([any(np.allclose(p, g) for g in grid) for p in prefs]) for s, prefs in self.preferences.items()}
        return Method(f"{self.name}, at the {len(grid)} weights", {s: self.points[s][keep[s]] for s in self.points},
                      {s: self.preferences[s][keep[s]] for s in self.preferences}, self.minutes, self.episodes)

    def union(self) -> np.ndarray:
        return np.concatenate(list(self.points.values()))

    def whole_seeds(self) -> list[str]:
        """The seeds with a point at every weight of ``simplex_grid(GRID)``: for the fixed-weight runs, a seed
        whose front is complete (its minutes the cost of a front)."""
        return [s for s, p in self.points.items() if len(p) == len(simplex_grid(GRID))]


def _conditioned(name: str, fronts: dict[str, tuple[list[dict], float]],
                 episodes: dict[str, float] | None = None) -> Method | None:
    if not fronts:
        return None
    points = {s: np.array([objectives(p["team"]) for p in front]) for s, (front, _) in fronts.items()}
    prefs = {s: np.array([p["preference"] for p in front]) for s, (front, _) in fronts.items()}
    return Method(name, points, prefs, {s: minutes for s, (_, minutes) in fronts.items()}, episodes)


def centre_records(records: Path, sweeps: Path, centre: tuple[str, str]) -> list[dict[str, Any]]:
    """The records of ``centre``'s group (records folder, group) at SEEDS that its sweep file makes as it stands now
    (:func:`study.current`): a preset changed since leaves them out, as it would its own
    sweep's."""
    folder, group = centre
    held = current(read_records(records / folder), load_sweep(sweeps / f"{folder}.yaml"))
    return [t for t in group_trials(list(held.values())).get(group, []) if int(t["axes"]["seed"]) in SEEDS]


def capql_records(folder: Path) -> dict[str, dict[str, Any]]:
    """CAPQL's records (seed=S.json) on the same budget and evaluation as the conditioned learner's."""
    held = {path.stem: json.loads(path.read_text()) for path in sorted(folder.glob("seed=*.json"))}
    return {s: r for s, r in held.items() if r["steps"] == CAPQL_STEPS and r["episodes"] == EPISODES}


def methods_n1(records: Path, sweeps: Path, config: EnvConfig, episodes: int) -> list[Method]:
    """The N = 1 methods that have records: lines, fixed-weight runs, the conditioned learner, CAPQL."""
    line_points = lines(records / FOLDER, config, episodes)
    found = [Method("straight lines (every speed)", {"all": np.array([objectives(p["team"]) for p in line_points])},
                    None, {})]
    fixed = [*read_records(records / FIXED).values(), *centre_records(records, sweeps, CENTRE)]
    by_seed: dict[str, list[dict]] = {}
    for trial in fixed:
        by_seed.setdefault(f"seed={trial['axes']['seed']}", []).append(trial)
    if by_seed:
        anchor = config.weights
        found.append(Method(
            "tuned learner, one run per weight",
            {s: np.array([objectives(t["results"]["latest"]) for t in ts]) for s, ts in sorted(by_seed.items())},
            {s: np.array([preference_of(t["env"]["weights"], anchor) for t in ts]) for s, ts in sorted(by_seed.items())},
            {s: float(sum(t["minutes"] for t in ts)) for s, ts in sorted(by_seed.items())},
            {s: float(sum(t["train"]["episodes"] for t in ts)) for s, ts in sorted(by_seed.items())}))
    held = [t for t in read_records(records / CONDITIONED).values() if "front" in t]
    conditioned = {f"seed={t['axes']['seed']}": (t["front"], t["minutes"]) for t in held}
    conditioned_episodes = {f"seed={t['axes']['seed']}": float(t["train"]["episodes"]) for t in held}
    capql = {name: capql_records(records / FOLDER / folder) for name, folder in CAPQL_FOLDERS.items()}
    for method in (_conditioned("conditioned tuned learner, one run", conditioned, conditioned_episodes),
                   *(_conditioned(name, {s: (r["front"], r["minutes"]) for s, r in held.items()})
                     for name, held in capql.items())):
        if method is not None:
            found.append(method)
    return found


def mean_estimate(values: np.ndarray) -> tuple[float, float, float]:
    """The mean over seeds with its 95 % bootstrap interval; one seed: the value itself."""
    return interval_estimates(values)["mean"] if len(values) > 1 else (float(values[0]),) * 3


def scores(method: Method, low: np.ndarray, high: np.ndarray) -> dict[str, Any]:
    """Per seed hypervolume and expected utility (over simplex_grid(GRID)), their means with 95 % intervals over
    seeds (one front: the value itself), and the hypervolume of every seed's points together."""
    grid = simplex_grid(GRID)
    hv = np.array([hypervolume(p, low, high) for p in method.points.values()])
    eu = np.array([expected_utility(p, grid, low, high) for p in method.points.values()])
    return {"hv": hv, "eu": eu, "hv_estimate": mean_estimate(hv), "eu_estimate": mean_estimate(eu),
            "hv_union": hypervolume(method.union(), low, high), "points": int(np.mean([len(p) for p in method.points.values()]))}


def _estimate_text(estimate: tuple[float, float, float], digits: int = 4) -> str:
    point, lo, hi = estimate
    return f"{point:.{digits}f}" if lo == hi == point else f"{point:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def complete(method: Method | None) -> bool:
    """Whether a fixed-weight method has every seed at every weight of simplex_grid(GRID)."""
    return method is not None and len(method.whole_seeds()) == len(SEEDS)


def score_table(methods: list[Method], low: np.ndarray, high: np.ndarray, reference: Method | None) -> list[str]:
    """Hypervolume, expected utility and cost of each method (and of its coarse-grid points, where it has more);
    the share of the reference's union once the reference is complete (for the reference itself, what one
    seed's front covers of the union of all three: the scale the one-run learners' shares are read on). A
    fixed-weight seed's minutes count only once it holds every weight: a partial sum is no front's cost."""
    reference_hv = hypervolume(reference.union(), low, high) if complete(reference) else None
    rows = ["| method | seeds | points a front | hypervolume | all seeds' points together | expected utility | "
            "share of the fixed-weight runs' union | minutes a front |", "|---|---|---|---|---|---|---|---|"]
    for method in methods:
        variants = [method]
        if method.preferences is not None and method is not reference and len(method.coarse().union()) < len(method.union()):
            variants.append(method.coarse())
        for variant in variants:
            s = scores(variant, low, high)
            share = "-" if reference_hv is None else _estimate_text(mean_estimate(s["hv"] / reference_hv), 3)
            minutes = [variant.minutes[seed] for seed in (variant.whole_seeds() if variant is reference
                                                          else variant.minutes)]
            cost = f"{np.mean(minutes):.1f}" if minutes else "-"
            rows.append(f"| {variant.name} | {len(variant.points) if variant.preferences is not None else '-'} | "
                        f"{s['points']} | {_estimate_text(s['hv_estimate'])} | {s['hv_union']:.4f} | "
                        f"{_estimate_text(s['eu_estimate'])} | {share} | {cost} |")
    return rows + [""]


def outside_bounds(methods: list[Method], low: np.ndarray, high: np.ndarray) -> list[str]:
    """A line for each method with points outside the normalisation's bounds (none is the expected case)."""
    notes = []
    for method in methods:
        p = normalise(method.union(), low, high)
        out = np.any((p < 0) | (p > 1), axis=1)
        if out.any():
            notes.append(f"- {method.name}: {int(out.sum())} of {len(p)} points lie outside the bounds "
                         f"(normalised extremes {np.round(p.min(axis=0), 3).tolist()} to {np.round(p.max(axis=0), 3).tolist()})")
    return notes


def weight_table(methods: list[Method]) -> list[str]:
    """The objectives at each weight of simplex_grid(GRID): the fixed-weight runs' and the one-run learners' mean
    over seeds."""
    grid = simplex_grid(GRID)
    with_prefs = [m for m in methods if m.preferences is not None]
    header = "| preference (dc, eh, ec) | " + " | ".join(f"{m.name}: {', '.join(o.split(' (')[0] for o in OBJECTIVES)}"
                                                          for m in with_prefs) + " |"
    rows = [header, "|---|" + "---|" * len(with_prefs)]
    for lam in grid:
        cells = []
        for method in with_prefs:
            at = [method.points[s][np.all(np.isclose(method.preferences[s], lam), axis=1)] for s in method.points]
            at = [a for a in at if len(a)]
            cells.append("-" if not at else ", ".join(format_number(v) for v in np.mean(np.concatenate(at), axis=0)))
        rows.append(f"| ({', '.join(f'{x:.2f}' for x in lam)}) | " + " | ".join(cells) + " |")
    return rows + [""]


def reach_table(methods: list[Method]) -> list[str]:
    """The best value of each objective on a method's points (all seeds), and which method reaches the highest: how
    far along each axis a front extends, which the hypervolume folds into one number."""
    best = [np.max(m.union(), axis=0) for m in methods]
    top = np.max(best, axis=0)
    rows = ["| method | " + " | ".join(f"best {o}" for o in OBJECTIVES) + " |", "|---|" + "---|" * len(OBJECTIVES)]
    for method, values in zip(methods, best):
        cells = [f"**{format_number(v)}**" if np.isclose(v, t) else format_number(v) for v, t in zip(values, top)]
        rows.append(f"| {method.name} | " + " | ".join(cells) + " |")
    return rows + ["", "Bold: the highest of the column.", ""]


def spread_table(methods: list[Method]) -> list[str]:
    """For each method with several preferences, how far its points move as the preference does: per objective, the
    range (highest less lowest) over one seed's points, the mean over seeds. A policy that ignores its preference
    input covers one point of the front whatever it is asked for, which its hypervolume alone does not say."""
    rows = ["| method | " + " | ".join(f"range of {o}" for o in OBJECTIVES) + " |", "|---|" + "---|" * len(OBJECTIVES)]
    for method in methods:
        ranges = [np.ptp(p, axis=0) for p in method.points.values() if len(p) > 1]
        if method.preferences is not None and ranges:
            rows.append(f"| {method.name} | " + " | ".join(format_number(v) for v in np.mean(ranges, axis=0)) + " |")
    return rows + [""]


def plot_fronts(path: Path, methods: list[Method], title: str) -> None:
    """The 2-D projections of every method's points (all seeds), those on the method's 3-D front filled."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = [(0, 1), (0, 2), (1, 2)]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    markers = ["o", "s", "^", "D", "v", "P"]  # for the methods of points (the lines are a line)
    for k, method in enumerate(methods):
        union = method.union()
        front = non_dominated(union)
        colour, marker = f"C{k}", markers[k % len(markers)]
        for ax, (i, j) in zip(axes, pairs):
            if method.preferences is None:  # the line family, in speed order
                ax.plot(union[:, i], union[:, j], "-", color=colour, lw=1, alpha=0.7, label=method.name)
                ax.scatter(union[front, i], union[front, j], s=14, color=colour)
                continue
            ax.scatter(union[~front, i], union[~front, j], s=22, marker=marker, facecolors="none", edgecolors=colour,
                       alpha=0.6)
            ax.scatter(union[front, i], union[front, j], s=22, marker=marker, color=colour, label=method.name)
    for ax, (i, j) in zip(axes, pairs):
        ax.set_xlabel(OBJECTIVES[i])
        ax.set_ylabel(OBJECTIVES[j])
        ax.grid(alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), fontsize=8, loc="lower center", ncol=3)  # below, not over a panel
    fig.suptitle(f"{title}: filled = on the method's own 3-D front (all seeds' points), hollow = dominated")
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


N3_CENTRE = ("learners_n3", "train.algo=maddpg,config=multi_uav_tuned")  # the tuned MADDPG at the env's own w


def methods_n3(records: Path, sweeps: Path, config: EnvConfig, episodes: int) -> list[Method]:
    """The N = 3 methods that have records: lines, the tuned MADDPG at the env's w, the conditioned MADDPG."""
    line_points = lines(records / FOLDER, config, episodes)
    found = [Method("straight lines (every speed, every UAV)",
                    {"all": np.array([objectives(p["team"]) for p in line_points])}, None, {})]
    centre = centre_records(records, sweeps, N3_CENTRE)
    if centre:
        found.append(Method("tuned MADDPG at the env's w (learners_n3)",
                            {f"seed={t['axes']['seed']}": objectives(t["results"]["latest"])[None] for t in centre},
                            {f"seed={t['axes']['seed']}": np.full((1, 3), 1 / 3) for t in centre},
                            {f"seed={t['axes']['seed']}": t["minutes"] for t in centre}))
    conditioned = {f"seed={t['axes']['seed']}": (t["front"], t["minutes"])
                   for t in read_records(records / CONDITIONED_N3).values() if "front" in t}
    method = _conditioned("conditioned tuned MADDPG, one run", conditioned)
    return found + ([method] if method else [])


def main() -> int:
    parser = benchmark_parser(__doc__.splitlines()[0], ROOT / "docs" / "pareto.md", RECORDS, SWEEPS)
    args = parser.parse_args()
    try:
        limits = deadlines(args)
        for name in (FIXED, CONDITIONED, CONDITIONED_N3):
            measures = {} if name == FIXED else {"front": front_of_run}
            run_and_record(args.sweeps / f"{name}.yaml", args.out / name, args.records / name, args.workers,
                           not args.report_only, measures, **limits)
        n1 = load_env_config(ROOT / "configs" / "paper_static.yaml")
        n3 = load_env_config(ROOT / "configs" / "multi_uav.yaml")
        found = {1: methods_n1(args.records, args.sweeps, n1, EPISODES),
                 3: methods_n3(args.records, args.sweeps, n3, EPISODES)}
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    images = IMAGES
    for n, methods in found.items():
        plot_fronts(images / f"pareto_n{n}.png", methods, f"N = {n}")
    args.report.write_text("\n".join(report(args, found, {1: n1, 3: n3}, images)) + "\n")
    print(f"wrote {args.report}")
    return 0


def report(args: Any, found: dict[int, list[Method]], configs: dict[int, EnvConfig], images: Path) -> list[str]:
    out = str(args.out).replace(str(Path.home()), "~")
    lines_ = ["# Pareto fronts (issue 18)", "",
              f"Written by `python benchmarks/pareto.py --out {out}` (`--report-only` to rebuild it from the records in "
              "`benchmarks/results/` alone); CAPQL's records by `python benchmarks/pareto_capql.py --seeds 1 2 3` "
              "(and `--moves target`). "
              "Every point is a policy's mean over the 30 evaluation episodes (seeds 10000+); nothing here was "
              "chosen on them.", "", *_method_notes(), ""]
    for n, methods in found.items():
        low, high = bounds(configs[n])
        reference = next((m for m in methods if m.name.startswith("tuned learner, one run per weight")), None)
        lines_ += [f"## N = {n}" + (", `configs/paper_static.yaml`" if n == 1 else ", `configs/multi_uav.yaml`, team objectives"),
                   "", f"Bounds of the normalisation (low, high): {_bounds_text(low, high)}; the reference point is the "
                   "low corner.", ""]
        lines_ += score_table(methods, low, high, reference)
        lines_ += outside_bounds(methods, low, high) or ["Every point lies within the bounds."]
        lines_ += ["", *([*_goal(methods, low, high, reference), ""] if n == 1 else []), "Objectives at each weight of the grid "
                   "(mean over seeds; sum rate, harvested energy, -propulsion energy in kJ):", "", *weight_table(methods),
                   "How far each front reaches along each objective (the best of its points, all seeds):", "",
                   *reach_table(methods),
                   "How far each method's points move with the preference it is trained or asked at (the range "
                   f"over one seed's points, the mean over seeds; a one-run learner's {FINE_POINTS} preferences hold "
                   f"the {len(simplex_grid(GRID))} of the fixed-weight runs, so its range can only be the wider):", "",
                   *spread_table(methods),
                   f"![fronts at N = {n}]({os.path.relpath(images / f'pareto_n{n}.png', args.report.parent)})", ""]
    return lines_


def _bounds_text(low: np.ndarray, high: np.ndarray) -> str:
    return "; ".join(f"{name} [{format_number(lo)}, {format_number(hi)}]" for name, lo, hi in zip(OBJECTIVES, low, high))


def _method_notes() -> list[str]:
    return [
        "- **Objectives** (all maximised): the sum rate (bit/s/Hz, what r_dc sums), the harvested energy (uJ) and "
        "minus the propulsion energy of flight and hover (kJ). The reward's r_ec counts flight power only, but a "
        "hover's rotors spin too, so serving more devices costs energy: the propulsion energy is the objective, as "
        "the issue names it. The shaping term r_aux is not an objective.",
        "- **Preferences** lambda lie on the simplex of the three objective weights; a preference stands for the "
        "reward weights `[3 l_dc 100, 3 l_eh 100, 3 l_ec 5, 1]` (marl_uav/multi_objective/preference.py): the centre "
        "is the paper's w = [100, 100, 5, 1]. The fixed-weight runs are trained at the 10 preferences of "
        "`simplex_grid(3)` (corners, edge thirds, centre); the one-run learners are evaluated at the 28 of "
        "`simplex_grid(6)`, which hold those 10 (their rows 'at the 10 weights' use those alone).",
        "- **Hypervolume**: pymoo's indicator over the objectives normalised by the bounds stated in each section "
        "(the propulsion energy's are physical: every UAV at the max-endurance power for the whole mission, and at "
        "the largest power for 1.1 missions, as the last hover may run past the mission's end; the sum rate's and "
        "the harvest's are round numbers above every point measured), the low corner as reference point. "
        "**Expected utility**: the mean, over the 10 preferences of `simplex_grid(3)`, of the best lambda . v among "
        "a front's normalised points. Both per seed, as the mean over seeds with rliable's 95 % bootstrap interval; "
        "over 3 seeds that interval is the range of the seeds (a resample of one seed three times has chance "
        "1/27 > 2.5 %), so an interval above 0.95 means every seed is. 'All seeds' points together' scores the "
        "union of the seeds' fronts.",
        "- **Two meanings of a preference.** A learner's lambda stands for reward weights in the paper's units "
        "(`weights_of`); the expected utility's lambda weighs the *normalised* objectives. Both are points of the "
        "same simplex, and a table row labelled by a preference is the learner's lambda.",
        "- **CAPQL** runs as morl-baselines publishes it: SAC with a vector critic, its own hyperparameters but for the "
        "discount (0.95, the tuned learner's), and a new weight every step drawn within 22.5 deg of (1, 1, 1): of the "
        "28 evaluation preferences only 7 (the centre and the permutations of (3, 2, 1) / 6) lie within that cone, "
        "so the corners and edges are preferences it never trained at. Two interfaces: *the env's actions* (speed "
        "and world-frame yaw: it must learn to navigate, which our learner never does) and *the tuned learner's "
        "moves* (`--moves target`: its action is the speed alone, flown straight at the target, slot-fitted and kept "
        "in the area by the env's moves wrapper, marl_uav.envs.Moves, with our tuned learner's moves), "
        "the fair comparison of the learning itself. Rows 'weights over the whole simplex', when recorded, check "
        "whether the cone is why CAPQL flies one policy at every preference: its weights drawn from the symmetric "
        "Dirichlet(1) (`--weights simplex`), as our conditioned learner draws its preferences.",
        "- **Cost**: training minutes of one front: for the fixed-weight runs, the sum over its 10 runs (one seed; "
        "the mean over the seeds whose 10 runs are all recorded); for a one-run learner, its run (evaluation at the "
        "28 preferences not counted); CAPQL's in CPU minutes of its one-thread process (what it would take on a "
        "core of its own, whether or not it ran niced in other runs' gaps; its wall-clock minutes are in its "
        "record). "
        "Point 2's budget is weighed in training episodes (the conditioned run's 900 against a fixed-weight run's "
        "300), since wall-clock minutes on a shared machine measure its load too; the minutes stand beside. CAPQL "
        f"trains on {CAPQL_STEPS} env steps, the conditioned run's episodes at about 575 steps each; a record of "
        "fewer steps (a smoke run) is left out.",
        "- **N = 3**: every UAV learns its own reward vector (`team_reward: false`, as `configs/multi_uav.yaml` and "
        "issue 15's tuned MADDPG have it) under the preference the team shares; the objectives are the team's sums, "
        "what the UAVs' own rewards add up to. `--set env.team_reward=true` would train each UAV on those sums.",
        "- **Share of the union**: each seed's hypervolume over that of the union of the fixed-weight runs' fronts "
        "(all 3 seeds, 30 runs), the mean over seeds. The fixed-weight row itself says what one seed's 10 runs "
        "cover of that union: the yardstick for point 2's 95 %, which a single run must reach.",
    ]


def _goal(methods: list[Method], low: np.ndarray, high: np.ndarray, reference: Method | None) -> list[str]:
    """Point 2's goal: the conditioned run's hypervolume against the union of the fixed-weight runs' fronts, at
    most 3 times a fixed-weight run's cost."""
    conditioned = next((m for m in methods if m.name.startswith("conditioned")), None)
    if conditioned is None or len(conditioned.points) < len(SEEDS) or not complete(reference):
        return ["The goal of point 2 (one conditioned run, at most 3x a fixed-weight run's cost, with at least 95 % "
                f"of the hypervolume of the union of the fixed-weight runs' fronts) waits for the records of both: "
                f"{len(reference.union()) if reference else 0} of the {len(SEEDS) * len(simplex_grid(GRID))} "
                f"fixed-weight runs and {len(conditioned.points) if conditioned else 0} of the {len(SEEDS)} "
                "conditioned runs are recorded."]
    union = hypervolume(reference.union(), low, high)
    runs = len(reference.union())
    budget = np.mean(list(conditioned.episodes.values())) / (sum(reference.episodes.values()) / runs)
    minutes = np.mean(list(conditioned.minutes.values())) / (sum(reference.minutes.values()) / runs)
    texts = []
    for variant, where in ((conditioned, f"at the {FINE_POINTS} preferences of simplex_grid({FINE_GRID})"),
                           (conditioned.coarse(), f"at the {len(simplex_grid(GRID))} weights alone")):
        ratios = np.array([hypervolume(p, low, high) / union for p in variant.points.values()])
        texts.append((mean_estimate(ratios), ratios, where))
    lows, highs = [m[1] for m, _, _ in texts], [m[2] for m, _, _ in texts]
    if budget > 3:
        held = "does not hold (the run trains on more than 3 fixed-weight runs' episodes)"
    else:
        held = ("holds" if min(lows) >= 0.95 else "does not hold" if max(highs) < 0.95 else
                "is not settled (an interval spans 95 %, or one front reaches it and the other does not)")
    parts = [f"{_estimate_text(m, 3)} {where} (seeds {', '.join(f'{r:.3f}' for r in ratios)})"
             for m, ratios, where in texts]
    return [f"Point 2's goal {held}: the conditioned run's hypervolume is {parts[0]} of the hypervolume of the union "
            f"of the {runs} fixed-weight runs' fronts; {parts[1]}. It trains on {budget:.2f} times the episodes of "
            f"one fixed-weight run (the budget), in {minutes:.2f} times its minutes (wall-clock beside other runs on "
            "the machine's two cores, so a figure of the load as well). The goal: at least 0.95 on both fronts, at "
            "most 3 times the episodes."]


if __name__ == "__main__":
    raise SystemExit(main())
