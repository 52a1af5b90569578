"""What the studies of benchmarks/ share, and only they: records of finished trials, the studies' command line
and deadlines, a policy's Pareto front over preferences, and the slot-fitted straight line.

Scripts beside this file import it by name (``from study import ...``); the library (``marl_uav/``) never does.

Records: a sweep's finished trials as one small JSON file that outlives their run directories.

A run directory holds megabytes of checkpoints and lives outside the repository, on a machine that a later
session may not get back. A report that spans sweeps of many hours (``benchmarks/learners.py``) instead reads
records: for each finished trial, what the report needs of it and nothing else, a few kilobytes kept in git
beside the documents they make.

A record holds the trial's name and axes, its env config, its evaluation episodes and each evaluated
checkpoint's mean team metrics (the fields of :func:`~marl_uav.experiment.sweep_report.read_trials`), its
validation curve (training minutes and validation return at each validation), its minutes of wall-clock, and
how its final policy flies on the evaluation episodes (:class:`~marl_uav.experiment.evaluate.FlightRecorder`'s
summary, measured once, when the trial is recorded), and whatever else its caller measures of the run directory
while it is still there (``measures``: e.g. a preference-conditioned policy's objectives at every weight of a
grid, ``benchmarks/pareto.py``). A records folder holds ``trials.json`` and the
straight-line baselines of its trials' envs (``baselines.json``, :func:`~marl_uav.experiment.sweep_report.
baselines_for`'s cache), so the report's lines travel with it. A record also keeps the trial's algo and train
configs: one whose configs the sweep would no longer make (a preset changed since) is dropped, and its trial
runs again.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import os
import threading
import time
from pathlib import Path
from typing import Any, Callable, Mapping

import math

import numpy as np
import yaml

from marl_uav.baselines import evaluate
from marl_uav.config import ConfigError, EnvConfig
from marl_uav.envs import UAVNetworkEnv, target_offset_m
from marl_uav.envs.wrappers import Moves, MovesConfig, fit_to_slots
from marl_uav.experiment.checkpoint import load_trained
from marl_uav.experiment.evaluate import EVALUATION_SEED, FlightRecorder
from marl_uav.experiment.experiment import SECTION_TYPES, experiment_from_sections
from marl_uav.experiment.sweep import Sweep, Trial, load_sweep, run_sweep
from marl_uav.experiment.sweep_report import read_trials, write_report
from marl_uav.multi_objective import simplex_grid, weights_of

TRIALS_FILE = "trials.json"
#: A measurement kept in a record: a finished trial's run directory and evaluation episodes -> a JSON value.
Measure = Callable[[Path, int], Any]
#: A trial's expected wall-clock over the recorded minutes of its other seeds: the evaluation and the record's
#: replay of the final policy come after a trial's own minutes. Measured 1.05-1.10 for multi_uav_main's N = 2, 4
#: and 8 pairs on an idle 2-core machine; the rest is room for a loaded one.
MARGIN = 1.25


def validation_curve(run_dir: Path) -> dict[str, list[float]]:
    """A run's training minutes and validation return at each validation (eval.csv's episodes read against the
    cumulative wall-clock of metrics.csv, the episodes' time without validation's)."""
    with (run_dir / "metrics.csv").open() as fh:
        wall = {int(r["episode"]): float(r["wall_s"]) for r in csv.DictReader(fh)}
    with (run_dir / "eval.csv").open() as fh:
        rows = [r for r in csv.DictReader(fh) if int(r["episode"]) in wall]
    return {"minutes": [wall[int(r["episode"])] / 60 for r in rows], "returns": [float(r["return"]) for r in rows]}


def run_minutes(run_dir: Path) -> float:
    """A finished run's minutes of wall-clock: its training episodes and its validations (summary.json)."""
    summary = json.loads((run_dir / "summary.json").read_text())
    return (summary["wall_s"] + summary.get("validation_s", 0.0)) / 60


def flight(run_dir: Path, episodes: int) -> dict[str, float]:
    """How the run's final policy flies over ``episodes`` evaluation episodes (FlightRecorder's summary)."""
    experiment, learner, _ = load_trained(run_dir)
    env = experiment.make_env()
    recorder = FlightRecorder(lambda obs: learner.act(obs, explore=False), env)
    evaluate(env, recorder, episodes, seed=EVALUATION_SEED)
    return recorder.summary()


def read_records(folder: Path) -> dict[str, dict[str, Any]]:
    """The records in ``folder`` by trial name (none when it holds no trials.json)."""
    path = folder / TRIALS_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def _plain(config: dict) -> str:
    return json.dumps(json.loads(json.dumps(config)), sort_keys=True)


def _recorded_config(record: dict[str, Any]) -> str | None:
    """A record's configs as today's config types make them (a field added since at its default), or None
    where they no longer load (a field removed since)."""
    try:
        return _plain(experiment_from_sections({k: record[k] for k in SECTION_TYPES if k in record}, "a record").to_dict())
    except ConfigError:
        return None


def current(records: dict[str, dict[str, Any]], sweep: Sweep) -> dict[str, dict[str, Any]]:
    """The records of ``sweep``'s trials as the sweep file and its configs make them now: a record of a trial the
    file no longer holds, or one trained with other values (a preset changed since), is left out."""
    configs = {t.name: _plain(t.experiment.to_dict()) for t in sweep.trials}
    return {name: r for name, r in records.items() if name in configs and _recorded_config(r) == configs[name]}


def update_records(sweep: Sweep, sweep_dir: Path, folder: Path,
                   measures: Mapping[str, Measure] | None = None) -> dict[str, dict[str, Any]]:
    """Bring ``folder``'s records in line with ``sweep``: drop those :func:`current` leaves out, record every
    finished trial in ``sweep_dir`` (a run directory of the sweep, possibly absent) that ``folder`` lacks, with
    each of ``measures`` under its key (also added to a record that lacks one while its run directory is there),
    write trials.json when anything changed, and return the records."""
    held = read_records(folder)
    records = current(held, sweep)
    finished = read_trials(sweep_dir) if (sweep_dir / "trials").is_dir() else []
    for trial in (t for t in finished if t["name"] in records):
        missing = {key: m for key, m in (measures or {}).items() if key not in records[trial["name"]]}
        run_dir = sweep_dir / "trials" / trial["name"]
        records[trial["name"]] = records[trial["name"]] | {key: m(run_dir, trial["episodes"]) for key, m in missing.items()}
    for trial in (t for t in finished if t["name"] not in records):
        run_dir = sweep_dir / "trials" / trial["name"]
        config = yaml.safe_load((run_dir / "config.yaml").read_text())
        record = trial | {k: config[k] for k in ("moves", "algo", "train") if k in config}
        if not current({trial["name"]: record}, sweep):
            continue  # trained with other values than the sweep makes now: not worth the replay below
        curve = validation_curve(run_dir) | {"episodes": int(config["train"]["eval_episodes"])}
        records[trial["name"]] = record | {"validation": curve, "minutes": run_minutes(run_dir),
                                           "flight": flight(run_dir, trial["episodes"])} | {
            key: measure(run_dir, trial["episodes"]) for key, measure in (measures or {}).items()}
    if records != held:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / TRIALS_FILE).write_text(json.dumps(dict(sorted(records.items())), indent=1) + "\n")
    return records


def expected_minutes(name: str, records: Mapping[str, dict[str, Any]]) -> float | None:
    """The wall-clock the trial ``name`` is expected to take: MARGIN times the median minutes of the records of
    trials that differ from it only in their seed; None where there is none."""
    def others(trial: str) -> str:
        return ",".join(part for part in trial.split(",") if not part.startswith("seed="))

    minutes = [r["minutes"] for r in records.values() if others(r["name"]) == others(name)]
    return MARGIN * float(np.median(minutes)) if minutes else None


def run_and_record(sweep_file: Path, sweep_dir: Path, folder: Path, workers: int, run: bool = True,
                   measures: Mapping[str, Measure] | None = None, start_before: float | None = None,
                   end_by: float | None = None) -> Sweep:
    """Run (``run``) the trials of ``sweep_file`` that ``folder`` holds no current record of, in ``sweep_dir``, then
    record every finished one there (with ``measures``, as :func:`update_records`); return the sweep. The trials run
    ``workers`` at a time in the sweep's order, the next started as one ends, and each is recorded as soon as it
    ends: a machine lost mid-sweep loses only the trials it was running. On a machine held until a known hour, no
    trial starts at or after ``start_before`` (a ``time.time()``), so that the cores are free for the report; nor
    does one that :func:`expected_minutes` says would end after ``end_by``, while a later, shorter one still may:
    the last hours go to what they can finish. With ``run``, the sweep directory's own report (``python -m
    marl_uav.sweep report``) is rewritten when an evaluation is newer than it (at N > 1 it takes minutes); without,
    the sweep directory is only read."""
    sweep = load_sweep(sweep_file)
    records = update_records(sweep, sweep_dir, folder, measures)
    todo = [t.name for t in sweep.trials if t.name not in records]
    if run and todo:
        print(f"sweep {sweep_file.name} -> {sweep_dir}: {len(todo)} trial(s) to run, {workers} at a time", flush=True)
        lock = threading.Lock()

        def may_start(trial: Trial) -> str | None:
            if start_before is not None and time.time() >= start_before:
                return "--start-before has passed"
            with lock:
                minutes = expected_minutes(trial.name, records)
            if end_by is not None and minutes is not None and time.time() + 60 * minutes > end_by:
                return f"expected to take {minutes:.0f} min, it would end after --end-by"
            return None

        def record(name: str, state: str) -> None:
            nonlocal records
            with lock:
                records = update_records(sweep, sweep_dir, folder, measures)

        run_sweep(sweep, sweep_dir, workers, only=todo, may_start=may_start, on_done=record)  # Ctrl-C: raises
    if not run:
        return sweep
    evaluated = [p.stat().st_mtime for p in (sweep_dir / "trials").glob("*/evaluation.json")]
    report = sweep_dir / "report.md"
    if evaluated and (not report.is_file() or report.stat().st_mtime < max(evaluated)):
        write_report(sweep_dir)
    return sweep


def clock_time(text: str, now: datetime.datetime | None = None, option: str = "--start-before") -> float:
    """``option``'s value (``--start-before``, ``--end-by``) on this machine's clock, as a ``time.time()``:
    ``HH:MM`` is its next occurrence (today's, or tomorrow's if today's has passed); ``YYYY-MM-DDTHH:MM`` is that
    moment, passed or not, for scripts chained after one another that must share one deadline."""
    now = now or datetime.datetime.now()
    try:
        if "T" in text:
            return datetime.datetime.fromisoformat(text).timestamp()
        hour, minute = (int(part) for part in text.split(":"))
        at = now.replace(hour=hour, minute=minute, second=0, microsecond=0)
    except ValueError:
        raise ConfigError(f"{option} {text!r}: need a clock time HH:MM (e.g. 07:20) or a date and time "
                          "YYYY-MM-DDTHH:MM (e.g. 2026-12-21T07:20)") from None
    if at <= now:
        at += datetime.timedelta(days=1)
    return at.timestamp()


def deadlines(args: argparse.Namespace) -> dict[str, float | None]:
    """A benchmark's ``--start-before`` and ``--end-by`` as :func:`run_and_record`'s keyword arguments."""
    return {key: clock_time(text, option=f"--{key.replace('_', '-')}") if text else None
            for key, text in (("start_before", args.start_before), ("end_by", args.end_by))}


def benchmark_parser(description: str, report: Path, records: Path, sweeps: Path) -> argparse.ArgumentParser:
    """The arguments the benchmarks that run sweeps and write a report from their records share
    (``benchmarks/learners.py``, ``multi_uav.py``, ``pareto.py``)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=Path.home() / "sweeps", help="folder of the sweep directories")
    parser.add_argument("--records", type=Path, default=records, help="folder of the sweeps' records")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="trials at once")
    parser.add_argument("--report-only", action="store_true", help="run no trial: record what OUT holds, then report")
    parser.add_argument("--start-before", metavar="HH:MM", help="start no trial at or after this clock time, HH:MM "
                        "(its next occurrence) or YYYY-MM-DDTHH:MM (the machine is held until then); the report is "
                        "written from what is recorded")
    parser.add_argument("--end-by", metavar="HH:MM", help="start no trial expected to end after this clock time (as "
                        "--start-before), by its recorded minutes at other seeds; a later, shorter one may")
    parser.add_argument("--report", type=Path, default=report)
    parser.add_argument("--sweeps", type=Path, default=sweeps, help="folder of the sweep files")
    return parser


# ------------------------------------------------------------------------------------------ reports
#: Where every report's pictures go, whichever page shows them.
IMAGES = Path(__file__).resolve().parent.parent / "docs" / "img"


def image_link(picture: Path, report: Path) -> str:
    """The Markdown path of ``picture`` as seen from the page ``report``."""
    return Path(os.path.relpath(picture, report.parent)).as_posix()


# ------------------------------------------------------------------------------------------ Pareto fronts
#: simplex_grid divisions of the preferences a conditioned policy is evaluated at (benchmarks/pareto.py's FINE_GRID).
FINE_GRID = 6
#: The mean team metrics a front keeps of each point.
KEPT = ("return", "served", "sum_rate", "harvested_energy_uj", "flight_energy_j", "hover_energy_j",
        "data_collected_mbit", "mean_flight_power_w")
#: CAPQL's budget in env steps, the conditioned learner's 900 episodes of about 575 steps (pareto_capql.py's default):
#: a record trained on fewer (a smoke run) is not on the same budget and stays out of the table.
CAPQL_STEPS = 900 * 575


def front(config: EnvConfig, act_for: Any, episodes: int, moves: MovesConfig | None = None) -> list[dict[str, Any]]:
    """Mean team metrics over the evaluation episodes at every preference of ``simplex_grid(FINE_GRID)``, of the
    policy ``act_for(weights, lam)`` returns for it (scored with those weights), acting through ``moves``."""
    points = []
    for lam in simplex_grid(FINE_GRID):
        weights = tuple(float(w) for w in weights_of(lam, config.weights))
        env = Moves(UAVNetworkEnv(config.replace(weights=weights)), moves)
        result = evaluate(env, act_for(weights, lam), episodes, seed=EVALUATION_SEED)
        points.append({"preference": lam.tolist(), "team": {k: result["team"][k][0] for k in KEPT}})
    return points


# ------------------------------------------------------------------------------------------ policies
class SlotFittedPolicy:
    """Straight at the target, at the lowest speed that reaches the D_dc disc in as few whole slots as
    ``speed_mps`` would (one UAV, the paper's observation): the moves' ``fit_slots`` at a constant
    commanded speed."""

    def __init__(self, speed_mps: float, config: EnvConfig) -> None:
        self.speed_mps, self._config = speed_mps, config

    def __call__(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        cfg, actions = self._config, {}
        area_m, reach_m = (cfg.area_width_m, cfg.area_height_m), cfg.max_speed_mps * cfg.slot_s
        for agent, obs in observations.items():
            speed = fit_to_slots(np.array([self.speed_mps / cfg.max_speed_mps]), obs[None], area_m, reach_m,
                                 cfg.dc_radius_m)
            dx_m, dy_m = target_offset_m(obs.astype(np.float64), area_m).tolist()
            actions[agent] = np.array([speed[0], math.atan2(dy_m, dx_m) / math.pi])
        return actions
