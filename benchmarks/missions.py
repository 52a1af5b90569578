"""Issue 50: hour-long missions on batteries, the heuristics with the return rule and the choice learner with its home
action, on the data they collect, the UAVs they lose and the age of the data.

    python benchmarks/missions.py --out ~/sweeps/missions          # play and train what is missing, then report
    python benchmarks/missions.py --levers --out ~/sweeps/missions # the levers tried on point 5 (LEVERS)
    python benchmarks/missions.py --report-only                     # rebuild the report from the records

The cells are N = 1, 2, 4 x uniform, clustered on ``configs/missions.yaml`` (the choice learner's env flown for 3600 s
on 200 kJ batteries, a third of the energy a UAV draws there, with one base at the centre and the ages tracked). In
each cell it plays every heuristic of :data:`HEURISTICS` with the return rule (``marl_uav.baselines.ReturnHome``) on
the 30 evaluation episodes (seeds 10000+) and on the validation episodes (20000+), and the data-greedy planner without
it, to show what the rule buys; it trains the choice learner for each of 5 seeds (``marl_uav.experiment.choice_train``,
its run directory under ``--out``, resumed if interrupted) and evaluates its final greedy policy on the same 30
episodes. ``--levers`` trains the changes of the learner's config tried on point 5 (:data:`LEVERS`) and judges each
on validation episodes only. Each finished piece is a record in benchmarks/results/missions/ (``heuristics.json``,
``trials.json``, ``levers.json``), written as it ends; the report, docs/results/missions.md, is built from the
records alone.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from choice_study import (  # noqa: E402
    EVALUATION, SEEDS, VALIDATION, VALIDATION_SEED, Odometer, ci, current, read_json, record_rerun, run_pieces,
    train_logged,
)

from marl_uav.baselines import (  # noqa: E402
    AssignmentPolicy, DataGreedyPolicy, ReturnHome, StraightLinePolicy, baseline_speed_mps,
)
from marl_uav.config import EnvConfig  # noqa: E402
from marl_uav.envs import UAVNetworkEnv  # noqa: E402
from marl_uav.envs.choices import Choices  # noqa: E402
from marl_uav.experiment.choice_train import (  # noqa: E402
    ChoiceExperiment, load_choice_experiment, load_net, read_curve,
)
from marl_uav.experiment.sweep_report import interval_estimates, mean_interval  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "configs" / "missions.yaml"
RECORDS = ROOT / "benchmarks" / "results" / "missions"
REPORT = ROOT / "docs" / "results" / "missions.md"
IMAGES = ROOT / "docs" / "img"
CELLS = tuple((n, layout) for n in (1, 2, 4) for layout in ("uniform", "clustered"))
#: The heuristics, each with the return rule: the straight lines (the paper's priority rule), the nearest tour and
#: the two planners, at V_MR and at V_max.
PLANNERS = ("straight line", "nearest tour", "assignment", "data-greedy")
HEURISTICS = tuple(f"{planner} at {speed}" for planner in PLANNERS for speed in ("V_MR", "V_max"))
#: Played too, without the return rule: what it buys.
UNGUIDED = "data-greedy at V_max, no return rule"
METRICS = ("data_collected_mbit", "energy_per_mbit_j", "mean_age_s", "peak_age_s", "age_fairness",
           "mean_buffer_age_s", "uavs_lost", "recharges", "base_energy_j", "uavs_landed_at_end", "near_collisions",
           "return", "served")
#: Point 5's bar: no UAV lost on at least this share of the evaluation episodes (Bayerlein et al. landed 99.4 %).
NO_LOSS_SHARE = 0.995


def label(n: int, layout: str) -> str:
    return f"N{n}-{layout}"


def cell_env(experiment: ChoiceExperiment, n: int, layout: str) -> EnvConfig:
    return experiment.env.replace(num_uavs=n, device_layout=layout)


def episode_row(team: dict[str, float], homes: list[float]) -> dict[str, float]:
    """An episode's record: its team metrics and the mean battery fraction at which a UAV turned home."""
    return {**{m: team[m] for m in METRICS}, "home_level": float(np.mean(homes)) if homes else float("nan"),
            "homes": float(len(homes))}


def play_heuristic(name: str, config: EnvConfig, seeds: range) -> list[dict[str, float]]:
    """One of :data:`HEURISTICS` (or :data:`UNGUIDED`) on ``config``, one row per seed."""
    planner, _, rest = name.partition(" at ")
    speed = baseline_speed_mps("vmr" if rest.startswith("V_MR") else "vmax", config)
    if planner == "nearest tour":
        config = config.replace(association="nearest")
    elif planner == "straight line":
        config = config.replace(association="priority")
    env = UAVNetworkEnv(config)
    if planner in ("straight line", "nearest tour"):
        inner = StraightLinePolicy(speed, config)
    else:
        inner = (AssignmentPolicy if planner == "assignment" else DataGreedyPolicy)(env, speed)
    rows = []
    for seed in seeds:
        policy = inner if name == UNGUIDED else ReturnHome(inner, config)
        obs, _ = env.reset(seed=seed)
        while env.agents:
            obs, *_ = env.step(policy(obs))
        rows.append(episode_row(env.episode_summary()["team"], getattr(policy, "triggers", [])))
    return rows


def heuristics_record(config: EnvConfig) -> dict[str, Any]:
    start = time.perf_counter()
    return {"evaluation": {name: play_heuristic(name, config, EVALUATION) for name in (*HEURISTICS, UNGUIDED)},
            "validation": {name: play_heuristic(name, config, VALIDATION) for name in HEURISTICS},
            "minutes": (time.perf_counter() - start) / 60}


def evaluate_learner(experiment: ChoiceExperiment, run_dir: Path, config: EnvConfig, seeds: range,
                     observers: tuple = ()) -> tuple[list[dict[str, float]], dict[str, float]]:
    """The run's final greedy policy on ``config``, one row per seed, and how it goes home: the share of its home
    choices it made while some device was still affordable (not forced by the mask)."""
    from marl_uav.algos.choice_ppo import ChoicePolicy

    net = load_net(run_dir, experiment)
    env = Choices(Odometer(UAVNetworkEnv(config), observers), experiment.choices)
    policy = ChoicePolicy(net, env)
    home = config.candidates_k * len(experiment.choices.speeds_mps)
    rows, forced, chosen = [], 0, 0
    for seed in seeds:
        obs, infos = env.reset(seed=seed)
        homes = []
        while env.agents:
            actions = policy(obs)
            for agent, action in actions.items():
                if infos[agent]["deciding"] and action == home:
                    homes.append(float(obs[agent]["observation"][3]))
                    chosen += 1
                    forced += int(obs[agent]["action_mask"][:-1].sum() == 0)
            obs, _, _, _, infos = env.step(actions)
        rows.append(episode_row(env.episode_summary()["team"], homes))
    return rows, {"home choices": float(chosen), "forced by the mask": forced / max(chosen, 1)}


# ------------------------------------------------------------------------------------------ trials
def trial_name(n: int, layout: str, seed: int) -> str:
    return f"{label(n, layout)}-seed{seed}"


def trial_experiment(n: int, layout: str, seed: int, sets: tuple[str, ...] = ()) -> ChoiceExperiment:
    return load_choice_experiment(CONFIG, [*sets, f"env.num_uavs={n}", f"env.device_layout={layout}",
                                           f"train.seed={seed}"])


def run_trial(args: tuple) -> tuple[str, dict[str, Any]]:
    """Train (or resume) one run, then evaluate it: the record of the trial."""
    n, layout, seed, out, sets = args
    name = trial_name(n, layout, seed)
    experiment = trial_experiment(n, layout, seed, sets)
    run_dir = Path(out) / name
    book = train_logged(experiment, run_dir)
    config = cell_env(experiment, n, layout)
    rows, homes = evaluate_learner(experiment, run_dir, config, EVALUATION)
    if seed == SEEDS[0]:
        record_rerun(experiment, run_dir, config, run_dir.parent / f"{name}.rrd", evaluate_learner,
                     "benchmarks/missions.py")
    return name, {"num_uavs": n, "layout": layout, "seed": seed, "config": experiment.to_dict(), "book": book,
                  "curve": read_curve(run_dir), "episodes": rows, "homes": homes}


def record_experiment(record: dict[str, Any], sets: tuple[str, ...] = ()) -> ChoiceExperiment:
    """The experiment the configs make today for a trial's record."""
    return trial_experiment(record["num_uavs"], record["layout"], record["seed"], sets)


# ------------------------------------------------------------------------------------------ levers
#: What was tried to lift the learner over point 5's bars: changes of its config, each trained on N1-uniform at
#: seed 1 and judged on :data:`LEVER_EPISODES` validation episodes beside the data-greedy planner at V_max with the
#: return rule (the best heuristic of every cell). "As configured" is the cell's seed-1 trial itself.
LEVERS: dict[str, tuple[str, ...]] = {
    "as configured": (),
    "age price 5e-4 Mbit/s^2": ("env.age_price=0.0005",),
    "age price 2e-3 Mbit/s^2": ("env.age_price=0.002",),
    "no energy price": ("env.data_weights=[1.0,0.01,0.0,1.0]",),
    "40 min of training": ("train.minutes=40.0",),
    "age price 1e-3 Mbit/s^2, 40 min": ("env.age_price=0.001", "train.minutes=40.0"),
}
LEVER_CELL = (1, "uniform")
LEVER_SEED = 1
LEVER_EPISODES = range(VALIDATION_SEED, VALIDATION_SEED + 20)
LEVER_PLANNER = "data-greedy at V_max"


def lever_dir(out: Path, name: str) -> Path:
    """Where a lever's run lives: the seed-1 trial's own directory for "as configured", else under levers/."""
    if not LEVERS[name]:
        return out / trial_name(*LEVER_CELL, LEVER_SEED)
    return out / "levers" / "".join(c if c.isalnum() else "-" for c in name)


def run_lever(name: str, out: str) -> tuple[str, dict[str, Any]]:
    """Train (or resume) one lever's run, then play it and the planner on the lever episodes."""
    experiment = trial_experiment(*LEVER_CELL, LEVER_SEED, LEVERS[name])
    run_dir = lever_dir(Path(out), name)
    book = train_logged(experiment, run_dir)
    config = cell_env(experiment, *LEVER_CELL)
    rows, homes = evaluate_learner(experiment, run_dir, config, LEVER_EPISODES)
    return name, {"sets": list(LEVERS[name]), "config": experiment.to_dict(), "book": book, "episodes": rows,
                  "homes": homes, "planner": play_heuristic(LEVER_PLANNER, config, LEVER_EPISODES)}


def lever_experiment(record: dict[str, Any]) -> ChoiceExperiment:
    return trial_experiment(*LEVER_CELL, LEVER_SEED, tuple(record["sets"]))


def run_task(task: tuple) -> tuple[str, str, dict[str, Any]]:
    """A pool's task: the heuristics of a cell, a trial or a lever."""
    if task[0] == "heuristics":
        n, layout, sets = task[1:]
        return "heuristics", label(n, layout), heuristics_record(trial_experiment(n, layout, 0, sets).env)
    if task[0] == "lever":
        return ("levers", *run_lever(*task[1:]))
    return ("trials", *run_trial(task[1:]))


def run_levers(out: Path, records: Path, workers: int) -> None:
    """Every lever the records lack (or hold on other configs), ``workers`` at once."""
    done = current(read_json(records / "levers.json"), lever_experiment)
    run_pieces([("lever", name, str(out)) for name in LEVERS if name not in done], records, out, workers, run_task)


def run_all(out: Path, records: Path, workers: int, seeds: tuple[int, ...], cells: set[str] | None,
            sets: tuple[str, ...] = ()) -> None:
    """Every piece the records lack, ``workers`` at once, cell by cell (N = 1 first): a cell's heuristics, then its
    trials, so that a sweep cut short has whole cells; each record written as its piece ends."""
    held = {kind: read_json(records / f"{kind}.json") for kind in ("heuristics", "trials")}
    done = current(held["trials"], lambda t: record_experiment(t, sets))
    todo: list[tuple] = []
    for n, layout in CELLS:
        if cells is not None and label(n, layout) not in cells:
            continue
        if label(n, layout) not in held["heuristics"]:
            todo.append(("heuristics", n, layout, sets))
        todo += [("trial", n, layout, seed, str(out), sets) for seed in seeds
                 if trial_name(n, layout, seed) not in done]
    run_pieces(todo, records, out, workers, run_task)


# ------------------------------------------------------------------------------------------ report
def _per_seed(trials: list[dict], key: str) -> np.ndarray:
    return np.array([np.nanmean([r[key] for r in t["episodes"]]) for t in trials])


def _no_loss_share(rows: list[dict[str, float]]) -> float:
    return float(np.mean([r["uavs_lost"] == 0 for r in rows]))


def best_heuristic(heur: dict[str, Any]) -> str:
    """The heuristic with the return rule that collects the most data in the cell."""
    return max(HEURISTICS, key=lambda h: np.mean([r["data_collected_mbit"] for r in heur["evaluation"][h]]))


def verdict(trials: list[dict], heur: dict[str, Any]) -> dict[str, Any]:
    """Point 5's checks for one cell: no UAV lost on at least 99.5 % of the learner's evaluation episodes (over its
    seeds), IQM data >= the best heuristic's mean, IQM mean age of information <= its."""
    best = best_heuristic(heur)
    rows = heur["evaluation"][best]
    mean = {k: float(np.mean([r[k] for r in rows])) for k in ("data_collected_mbit", "mean_age_s")}
    iqm = {k: interval_estimates(_per_seed(trials, k))["iqm"] for k in mean}
    share = _no_loss_share([r for t in trials for r in t["episodes"]])
    return {"best": best, "mean": mean, "iqm": iqm, "share": share, "seeds": len(trials),
            "checks": {"no loss": share >= NO_LOSS_SHARE, "data": iqm["data_collected_mbit"][0] >= mean["data_collected_mbit"],
                       "age": iqm["mean_age_s"][0] <= mean["mean_age_s"]}}


REPORTED = ("data_collected_mbit", "mean_age_s", "peak_age_s", "energy_per_mbit_j", "recharges")


def report(records: Path, path: Path) -> str:
    heur = read_json(records / "heuristics.json")
    trials = current(read_json(records / "trials.json"), record_experiment)
    env = load_choice_experiment(CONFIG).env
    lines = ["# Persistent missions: batteries, bases and the age of the data (issue 50)", "",
             "Written by `python benchmarks/missions.py` (`--report-only` rebuilds it from the records in "
             "`benchmarks/results/missions/`). The env is `configs/missions.yaml`: the choice learner's "
             "(docs/results/association.md) flown for "
             f"{env.mission_s:.0f} s on {env.battery_j / 1e3:.0f} kJ batteries (a third of the energy a UAV draws there "
             f"in an hour), one base at the area's centre charging at {env.charge_power_w:.0f} W, the ages tracked "
             "(docs/model.md, *Persistent missions*). Every heuristic flies with the return rule "
             "(`marl_uav.baselines.ReturnHome`: home at V_MR once the battery meets the way home and a 20 s margin); "
             "the data-greedy planner also flies without it. Learner: the choice learner with its home action and its "
             "battery mask (docs/learning.md), its final greedy policy, the IQM over seeds of each seed's mean over "
             "the 30 evaluation episodes (seeds 10000+) with its 95 % stratified-bootstrap interval (rliable); "
             "heuristics: the mean over the same episodes with its 95 % bootstrap interval. *No loss*: the share of "
             "episodes on which no UAV was lost (the learner's over all its seeds' episodes). *Age*: the devices' "
             "time-average age of information (the time since each one's last completed upload), in s.", ""]
    lines += ["## Cells", "",
              "| cell | method | data (Mbit) | mean age (s) | peak age (s) | energy per Mbit (J) | recharges | "
              "UAVs lost an episode | no loss |", "|---|---|---|---|---|---|---|---|---|"]
    goals = []
    for n, layout in CELLS:
        name = label(n, layout)
        mine = [t for t in trials.values() if t["num_uavs"] == n and t["layout"] == layout]
        if mine:
            cells = [ci(*interval_estimates(_per_seed(mine, k))["iqm"]) for k in REPORTED]
            episodes = [r for t in mine for r in t["episodes"]]
            lines.append(f"| {name} | learner ({len(mine)} seeds) | " + " | ".join(cells) +
                         f" | {np.mean([r['uavs_lost'] for r in episodes]):.3g} | {_no_loss_share(episodes):.1%} |")
        if name not in heur:
            continue
        for method in (*HEURISTICS, UNGUIDED):
            rows = heur[name]["evaluation"][method]
            cells = [ci(*mean_interval(np.array([r[k] for r in rows]))) for k in REPORTED]
            lines.append(f"| {name} | {method} | " + " | ".join(cells) +
                         f" | {np.mean([r['uavs_lost'] for r in rows]):.3g} | {_no_loss_share(rows):.1%} |")
        if mine:
            goals.append((name, verdict(mine, heur[name])))
    lines += ["", "## The goal, cell by cell", "",
              "Issue 50's point 5: no UAV lost on at least 99.5 % of the evaluation episodes, and the learner's IQM "
              "data at least, and its IQM mean age at most, the best heuristic's (with the return rule) mean.", "",
              "| cell | seeds | best heuristic | its data | learner's data | its mean age | learner's mean age | "
              "episodes without a loss | no loss | data | age |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, v in goals:
        c = v["checks"]
        lines.append(f"| {name} | {v['seeds']} | {v['best']} | {v['mean']['data_collected_mbit']:.0f} | "
                     f"{v['iqm']['data_collected_mbit'][0]:.0f} | {v['mean']['mean_age_s']:.1f} | "
                     f"{v['iqm']['mean_age_s'][0]:.1f} | {v['share']:.1%} " +
                     "".join(f"| {'yes' if c[k] else '**no**'} " for k in ("no loss", "data", "age")) + "|")
    untrained = [label(n, layout) for n, layout in CELLS if label(n, layout) not in dict(goals)]
    if untrained:
        lines += ["", f"No learner trained yet on {', '.join(untrained)} (their heuristics are above)."]
    lines += going_home(heur, trials)
    lines += levers_section(current(read_json(records / "levers.json"), lever_experiment))
    if trials:
        picture = IMAGES / "missions-curves.png"
        plot_curves(list(trials.values()), heur, picture)
        lines += ["", f"![curves]({Path('../img') / picture.name})", "",
                  "Validation data collected (5 episodes, seeds 20000+) against wall clock, one line a seed, beside "
                  "the best heuristic's mean on the same episodes; crosses mark validations on which a UAV was lost."]
    text = "\n".join(lines) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return text


def going_home(heur: dict[str, Any], trials: dict[str, dict[str, Any]]) -> list[str]:
    """How each method goes home: the battery's fraction when a UAV turns home (the rule's trigger; the learner's
    home choices), how often a mission, and for the learner the share of its home choices the mask forced."""
    lines = ["", "## Going home", "",
             "Means over the evaluation episodes: how many times a mission a UAV turned home, the battery's fraction "
             "left when it did, the energy the bases put back (kJ) and the UAVs that ended the mission on a base; for "
             "the learner, the share of its home choices made when the mask left it nothing else.", "",
             "| cell | method | turns home | battery left then | base energy (kJ) | landed at the end | forced |",
             "|---|---|---|---|---|---|---|"]
    for n, layout in CELLS:
        name = label(n, layout)
        mine = [t for t in trials.values() if t["num_uavs"] == n and t["layout"] == layout]
        rows_of = {}
        if mine:
            rows_of["learner"] = [r for t in mine for r in t["episodes"]]
        if name in heur:
            best = best_heuristic(heur[name])
            rows_of[best] = heur[name]["evaluation"][best]
        for method, rows in rows_of.items():
            forced = f"{np.mean([t['homes']['forced by the mask'] for t in mine]):.0%}" if method == "learner" else ""
            lines.append(f"| {name} | {method} | {np.mean([r['homes'] for r in rows]):.2f} | "
                         f"{np.nanmean([r['home_level'] for r in rows]):.1%} | "
                         f"{np.mean([r['base_energy_j'] for r in rows]) / 1e3:.0f} | "
                         f"{np.mean([r['uavs_landed_at_end'] for r in rows]):.2f} | {forced} |")
    return lines


def levers_section(levers: dict[str, dict[str, Any]]) -> list[str]:
    """The levers tried (:data:`LEVERS`), each beside the planner on the same validation episodes."""
    if not levers:
        return []
    n, layout = LEVER_CELL
    lines = ["", "## Levers tried", "",
             f"Each a change of the learner's config, trained on {label(n, layout)} at seed {LEVER_SEED} and judged on "
             f"{len(LEVER_EPISODES)} validation episodes (seeds {LEVER_EPISODES.start}+, none of the evaluation's) "
             "beside the data-greedy planner at V_max with the return rule on the same episodes (`python "
             "benchmarks/missions.py --levers`); means with their 95 % bootstrap intervals, and the learner's lead "
             "(data: more is better; age: less is better).", "",
             "| lever | learner's data | learner's mean age | planner's data | planner's mean age | data lead | "
             "age lead |", "|---|---|---|---|---|---|---|"]
    for name in LEVERS:
        if name not in levers:
            continue
        mine, planner = levers[name]["episodes"], levers[name]["planner"]
        data, age = ([np.array([r[k] for r in rows]) for rows in (mine, planner)]
                     for k in ("data_collected_mbit", "mean_age_s"))
        lines.append(f"| {name} | {ci(*mean_interval(data[0]))} | {ci(*mean_interval(age[0]))} | "
                     f"{ci(*mean_interval(data[1]))} | {ci(*mean_interval(age[1]))} | "
                     f"{ci(*mean_interval(data[0] - data[1]))} | {ci(*mean_interval(age[1] - age[0]))} |")
    return lines


def plot_curves(trials: list[dict], heur: dict[str, Any], picture: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, (n, layout) in zip(axes.T.ravel(), CELLS):
        name = label(n, layout)
        for t in sorted((t for t in trials if t["num_uavs"] == n and t["layout"] == layout), key=lambda t: t["seed"]):
            minutes = [r["wall_s"] / 60 for r in t["curve"]]
            line, = ax.plot(minutes, [r["val_data_mbit"] for r in t["curve"]], lw=1, label=f"seed {t['seed']}")
            lost = [(m, r["val_data_mbit"]) for m, r in zip(minutes, t["curve"]) if r.get("val_uavs_lost", 0) > 0]
            if lost:
                ax.plot(*zip(*lost), "x", color=line.get_color())
        if name in heur:
            best = best_heuristic(heur[name])
            ax.axhline(np.mean([r["data_collected_mbit"] for r in heur[name]["validation"][best]]), color="k", ls="--",
                       lw=1, label=f"{best} (return rule)")
        ax.set_title(name)
        ax.set_xlabel("wall clock (min)")
        ax.set_ylabel("validation data (Mbit)")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    picture.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(picture, dpi=80)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path.home() / "sweeps" / "missions")
    parser.add_argument("--records", type=Path, default=RECORDS)
    parser.add_argument("--report", type=Path, default=REPORT)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--report-only", action="store_true")
    parser.add_argument("--seeds", default=",".join(map(str, SEEDS)))
    parser.add_argument("--cells", help="only these cells, by label (N1-uniform, ...), comma-separated")
    parser.add_argument("--levers", action="store_true", help="run the levers of point 5 (LEVERS), not the cells")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="change every trial's config (a smoke run; give it other --records)")
    args = parser.parse_args(argv)
    if args.levers:
        run_levers(args.out, args.records, args.workers)
    elif not args.report_only:
        run_all(args.out, args.records, args.workers, tuple(int(s) for s in args.seeds.split(",")),
                set(args.cells.split(",")) if args.cells else None, tuple(args.sets))
    print(report(args.records, args.report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
