"""What the choice learner's studies share (``benchmarks/association.py``, ``benchmarks/missions.py``), and only
they: the episodes they evaluate on, their JSON records, the pool that runs their pieces, an odometer and a Rerun
recording of a final policy.

A study is a set of pieces (a cell's heuristics, a trial: one training run and its evaluation), each written as a
record the moment it ends, into ``heuristics.json`` or ``trials.json`` of the study's records folder; the report is
built from the records alone. A trial's record keeps its config: one the study's configs no longer make (a preset
changed since) is left out of the report, and runs again (:func:`current`).
"""

from __future__ import annotations

import json
import math
import multiprocessing
from pathlib import Path
from typing import Any, Callable

import numpy as np
from pettingzoo.utils import BaseParallelWrapper

from marl_uav.config import ConfigError, EnvConfig
from marl_uav.envs import UAVNetworkEnv
from marl_uav.experiment.choice_train import ChoiceExperiment, experiment_from_sections, train_choices
from marl_uav.experiment.evaluate import EVALUATION_SEED

#: The evaluation episodes (seeds 10000+) every method of a cell is measured on.
EPISODES = 30
#: The validation episodes (seeds 20000+): the learners' curves and every choice made while building a study.
VALIDATION_SEED = 20_000
VALIDATION_EPISODES = 5
SEEDS = (1, 2, 3, 4, 5)
EVALUATION = range(EVALUATION_SEED, EVALUATION_SEED + EPISODES)
VALIDATION = range(VALIDATION_SEED, VALIDATION_SEED + VALIDATION_EPISODES)


class Odometer(BaseParallelWrapper):
    """Measures how far the UAVs fly (m), step by step, and hands each step to ``observers`` (a Rerun logger)."""

    def __init__(self, env: UAVNetworkEnv, observers: tuple = ()) -> None:
        super().__init__(env)
        self.observers = observers
        self.distance_m = 0.0

    def reset(self, seed=None, options=None):
        out = self.env.reset(seed=seed, options=options)
        self.distance_m = 0.0
        for observer in self.observers:
            observer.reset(self.env, out[1], 0)
        return out

    def step(self, actions):
        before = self.env.uav_positions_m
        out = self.env.step(actions)
        self.distance_m += float(np.linalg.norm(self.env.uav_positions_m - before, axis=1).sum())
        for observer in self.observers:
            observer.step(self.env, out[4])
        return out


def train_logged(experiment: ChoiceExperiment, run_dir: Path) -> dict[str, Any]:
    """Train (or resume) the run in ``run_dir`` on one thread, its progress lines in ``<run_dir>.log`` beside it;
    returns the run's book (:func:`~marl_uav.experiment.choice_train.train_choices`)."""
    import torch

    torch.set_num_threads(1)
    run_dir.mkdir(parents=True, exist_ok=True)
    with (run_dir.parent / f"{run_dir.name}.log").open("a") as fh:
        return train_choices(experiment, run_dir, progress=lambda line: print(line, file=fh, flush=True))


#: A study's evaluation of a final policy: (experiment, run_dir, env config, episode seeds, observers) -> (one row
#: per episode, what the study measures of the policy's choices).
Evaluate = Callable[[ChoiceExperiment, Path, EnvConfig, range, tuple], tuple[list[dict[str, float]], dict[str, float]]]


def record_rerun(experiment: ChoiceExperiment, run_dir: Path, config: EnvConfig, path: Path, evaluate: Evaluate,
                 who: str) -> None:
    """A Rerun recording (``path``, outside git) of the run's final policy on the first evaluation episode, played by
    the study's ``evaluate``; ``who`` is the study's script, named in the recording."""
    from marl_uav.viz.cli import RerunSink
    from marl_uav.viz.rerun_logger import RerunLogger, open_recording

    recording = open_recording(RerunSink("save", str(path)), config, name=path.stem, who=who)
    if recording is None:
        return
    logger = RerunLogger(recording, config)
    evaluate(experiment, run_dir, config, range(EVALUATION_SEED, EVALUATION_SEED + 1), (logger,))
    logger.close()


# ------------------------------------------------------------------------------------------ records
def read_json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text()) if path.is_file() else {}


def write_json(path: Path, value: dict[str, Any]) -> None:
    """``value``, keys sorted, written whole or not at all (a temporary file moved into place)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(dict(sorted(value.items())), indent=1) + "\n")
    tmp.replace(path)


def current(trials: dict[str, dict[str, Any]],
            experiment_of: Callable[[dict[str, Any]], ChoiceExperiment]) -> dict[str, dict[str, Any]]:
    """The records of trials trained on the configs as they are now (``experiment_of(record)``: the experiment the
    study makes today for the record's trial)."""
    def recorded(t: dict[str, Any]) -> dict[str, Any] | None:  # as today's config types make it (a new field at
        try:                                                       # its default), None where it no longer loads
            return experiment_from_sections(t["config"], "a record").to_dict()
        except ConfigError:
            return None

    return {name: t for name, t in trials.items() if recorded(t) == experiment_of(t).to_dict()}


def run_pieces(todo: list[tuple], records: Path, out: Path, workers: int,
               run_task: Callable[[tuple], tuple[str, str, dict[str, Any]]]) -> None:
    """Runs ``todo``, ``workers`` at once in spawned processes; ``run_task(piece)`` returns (``"heuristics"`` or
    ``"trials"``, the record's name, the record), written into that file of ``records`` as the piece ends, so that an
    interrupted study loses only the pieces still running."""
    print(f"{len(todo)} pieces to run, {workers} at once; logs in {out}", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        for kind, name, record in pool.imap_unordered(run_task, todo):
            path = records / f"{kind}.json"
            latest = read_json(path)
            latest[name] = record
            write_json(path, latest)
            print(f"recorded {kind} {name}", flush=True)


# ------------------------------------------------------------------------------------------ report
def _fmt(x: float) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.4g}"


def ci(point: float, low: float, high: float) -> str:
    """A figure and its interval as a table cell: ``7066 [7062, 7074]``."""
    return f"{_fmt(point)} [{_fmt(low)}, {_fmt(high)}]"
