"""Run a grid (or a list) of training runs, each an ordinary run directory, and resume it when run again.

    python -m marl_uav.sweep configs/sweeps/paper_static_5seeds.yaml [--out DIR] [--workers K]
    python -m marl_uav.sweep SWEEP.yaml --retry-failed
    python -m marl_uav.sweep SWEEP.yaml --engine ray [--address auto|HOST:PORT]   # Ray tasks (extra "ray")
    python -m marl_uav.sweep report DIR                 # sweep.csv, report.md, report.png (sweep_report.py)

A sweep file (YAML)::

    base: ../paper_static.yaml        # the experiment every trial starts from (relative to this file)
    episodes: 1600                    # train.episodes of every trial (default: the base's)
    grid:                             # the trials are every combination of these axes, in this order
      seed: [0, 1, 2, 3, 4]
      algo.twin_critics: [false, true] # any --set key; also num_uavs and config (another base file)
    # trials: [{seed: 0}, {seed: 1, algo.tau: 0.01}]   # or an explicit list instead of (or after) the grid
    evaluate:
      episodes: 30                    # evaluation episodes (seeds 10000+) of each trial at its end
      checkpoints: [latest, best]     # the final policy, and the best validated one
      keep_checkpoints: [latest]      # delete best.pt once evaluated (541 MB of replay at N = 4); default both

Each trial trains in ``DIR/trials/<axis=value,...>`` with ``python -m marl_uav.train`` (so
``evaluate``, ``plot`` and ``--resume`` work on it as on any run) and then writes
``evaluation.json`` (``python -m marl_uav.evaluate --json`` of each checkpoint). The default
``DIR`` is ``runs/sweeps/<sweep file name>``. Running the same command again resumes: a trial with
``evaluation.json`` is done and skipped, one with a checkpoint continues from it, and one that
failed (``failed.json``: its exit status and the end of its log) is left alone unless
``--retry-failed``; a failing trial never stops the others. Ctrl-C or SIGTERM (also when the sweep
came in with SIGINT ignored, under ``nohup ... &``) stops every running trial the way Ctrl-C stops
``train`` (each keeps its last finished episode) and the sweep exits with status 130. The sweep holds
``DIR``'s lock, and each trial its run directory's: a second sweep on ``DIR`` stops, naming the first.
A sweep killed outright (SIGKILL) takes its trials with it (:mod:`marl_uav.experiment.lifeline`), and a
rerun waits up to ``HELD_WAIT_S`` for a trial's trainer that is still stopping rather than fail it.
The progress bar counts the episodes of all trials (a trial's last once it is evaluated) and shows
trials done / running / failed; a sweep with failures ends by naming each failed trial, its
``failed.json``, the end of its log and the ``--retry-failed`` command.
Each run of the command appends a line to ``invocations.jsonl`` (start, minutes, workers, trials by
status), so that the wall-clock time of a sweep that spans sessions is their sum.
With ``--engine ray`` each trial is a Ray task of one CPU running the same commands, on the cluster at
``--address`` or, without one, on a local Ray instance of ``--workers`` CPUs; on a cluster the
sweep directory must be a folder every node sees, and every node needs this project installed.
Every trial's experiment is loaded and checked before any of them starts, so a bad axis is an
error naming the sweep file and the key.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Collection, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from marl_uav.config import ConfigError
from marl_uav.experiment.checkpoint import BEST_CHECKPOINT, CHECKPOINT, episodes_done, hold_directory, lock_holder
from marl_uav.experiment.evaluate import EVALUATION_SEED
from marl_uav.experiment.experiment import Experiment, load_experiment
from marl_uav.experiment.lifeline import PARENT_PID

#: Axis keys that are not ``--set`` keys: the base file of a trial, its number of UAVs and its seed.
SPECIAL_AXES = ("config", "num_uavs", "seed")
SWEEP_COPY = "sweep.yaml"  # the sweep file as the directory was started with, to refuse another sweep there
EVALUATION = "evaluation.json"
INVOCATIONS = "invocations.jsonl"  # one line per run of the sweep command: when, how, and what it left
FAILED = "failed.json"
CHECKPOINTS = ("latest", "best")
#: How long a trial waits for a trainer that still holds its run directory (s) before it is left as it stands.
HELD_WAIT_S = 120.0
#: Lines of a failed trial's log that the sweep's last lines show.
FAILURE_LINES = 5


@dataclass(frozen=True)
class Trial:
    """One run of a sweep: its axis values (in axis order) and the experiment they make."""

    values: tuple[tuple[str, Any], ...]
    experiment: Experiment = field(compare=False)

    @property
    def name(self) -> str:
        """The trial's folder name, ``axis=value,...`` (a config axis shows its file's stem)."""
        parts = []
        for key, value in self.values:
            text = Path(value).stem if key == "config" else json.dumps(value).strip('"')
            parts.append(f"{key}={text}".replace("/", "_").replace(" ", ""))
        return ",".join(parts) or "base"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file: where it is, its trials, and how each is evaluated at its end."""

    path: Path
    base: Path
    episodes: int | None
    trials: tuple[Trial, ...]
    eval_episodes: int
    eval_checkpoints: tuple[str, ...]
    keep_checkpoints: tuple[str, ...]
    raw: dict = field(compare=False)


def load_sweep(path: str | Path) -> Sweep:
    """Read and check ``path``; every trial's experiment is loaded here, so a bad value fails before any run."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"sweep file not found: {path}")
    with path.open() as fh:
        try:
            raw = yaml.safe_load(fh) or {}
        except yaml.YAMLError as exc:
            raise ConfigError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: must hold a mapping with 'base' and 'grid' or 'trials'")
    unknown = sorted(set(raw) - {"base", "episodes", "grid", "trials", "evaluate"})
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {unknown}; a sweep file has base, episodes, grid, trials, evaluate")
    if not isinstance(raw.get("base"), str):
        raise ConfigError(f"{path}: base = {raw.get('base')!r}: must name the experiment file the trials start from")
    base = (path.parent / raw["base"]).resolve()
    episodes = raw.get("episodes")
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1):
        raise ConfigError(f"{path}: episodes = {episodes!r}: must be an integer >= 1")
    combos = _grid(path, raw.get("grid")) + _listed(path, raw.get("trials"))
    if not combos:
        raise ConfigError(f"{path}: no trials: give a grid of axes or a list of trials")
    trials = tuple(Trial(values, _experiment(path, base, values, episodes)) for values in combos)
    names = [t.name for t in trials]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ConfigError(f"{path}: trials {repeated} appear more than once")
    evaluation = raw.get("evaluate") or {}
    if not isinstance(evaluation, dict) or set(evaluation) - {"episodes", "checkpoints", "keep_checkpoints"}:
        raise ConfigError(f"{path}: evaluate = {evaluation!r}: takes 'episodes', 'checkpoints' and 'keep_checkpoints'")
    eval_episodes = evaluation.get("episodes", 30)
    if isinstance(eval_episodes, bool) or not isinstance(eval_episodes, int) or eval_episodes < 1:
        raise ConfigError(f"{path}: evaluate.episodes = {eval_episodes!r}: must be an integer >= 1")
    checkpoints = evaluation.get("checkpoints", list(CHECKPOINTS))
    if not isinstance(checkpoints, list) or not checkpoints or set(checkpoints) - set(CHECKPOINTS):
        raise ConfigError(f"{path}: evaluate.checkpoints = {checkpoints!r}: a list of {list(CHECKPOINTS)}")
    if "best" in checkpoints and any(t.experiment.train.eval_every == 0 for t in trials):
        raise ConfigError(f"{path}: evaluate.checkpoints has 'best', but a trial never validates (train.eval_every = 0)")
    keep = evaluation.get("keep_checkpoints", list(CHECKPOINTS))
    if not isinstance(keep, list) or "latest" not in keep or set(keep) - set(CHECKPOINTS):
        raise ConfigError(f"{path}: evaluate.keep_checkpoints = {keep!r}: a list of {list(CHECKPOINTS)} with 'latest' "
                          "(a trial's record replays its final policy)")
    return Sweep(path, base, episodes, trials, eval_episodes, tuple(checkpoints), tuple(keep), raw)


def _axis_values(path: Path, key: Any, values: Any, where: str) -> list:
    if not isinstance(key, str) or not key:
        raise ConfigError(f"{path}: {where}: axis {key!r} must be a key name")
    if not isinstance(values, list):
        raise ConfigError(f"{path}: {where}.{key} = {values!r}: must be a list of values")
    if not values:
        raise ConfigError(f"{path}: {where}.{key} is empty: an axis needs at least one value")
    return values


def _grid(path: Path, grid: Any) -> list[tuple[tuple[str, Any], ...]]:
    if grid is None:
        return []
    if not isinstance(grid, dict) or not grid:
        raise ConfigError(f"{path}: grid = {grid!r}: must map each axis to its list of values")
    axes = [(key, _axis_values(path, key, values, "grid")) for key, values in grid.items()]
    return [tuple(zip([k for k, _ in axes], combo)) for combo in itertools.product(*[v for _, v in axes])]


def _listed(path: Path, trials: Any) -> list[tuple[tuple[str, Any], ...]]:
    if trials is None:
        return []
    if not isinstance(trials, list) or not all(isinstance(t, dict) for t in trials):
        raise ConfigError(f"{path}: trials = {trials!r}: must be a list of mappings of axis values")
    return [tuple(t.items()) for t in trials]


def _experiment(path: Path, base: Path, values: tuple[tuple[str, Any], ...], episodes: int | None) -> Experiment:
    """The experiment of one trial; an error names the sweep file and the axis."""
    settings = dict(values)
    config = base
    if "config" in settings:
        if not isinstance(settings["config"], str):
            raise ConfigError(f"{path}: trial {settings}: config = {settings['config']!r}: must be a file path")
        config = (path.parent / settings["config"]).resolve()
    for key in ("num_uavs", "seed"):
        if key in settings and (isinstance(settings[key], bool) or not isinstance(settings[key], int)):
            raise ConfigError(f"{path}: trial {settings}: {key} = {settings[key]!r}: must be an integer")
    sets = [f"{key}={json.dumps(value)}" for key, value in settings.items() if key not in SPECIAL_AXES]
    try:
        return load_experiment(config, sets, uavs=settings.get("num_uavs"), seed=settings.get("seed"),
                               episodes=episodes)
    except ConfigError as exc:
        raise ConfigError(f"{path}: trial {dict(values)}: {exc}") from None


# ---------------------------------------------------------------------------------------------------- running
def trial_argv(sweep: Sweep, trial: Trial, run_dir: Path) -> list[str]:
    """The train command of a trial: a resume if its run has a checkpoint, else a fresh start."""
    if (run_dir / CHECKPOINT).is_file():  # the episodes again: a start cut short may have asked for fewer
        return [sys.executable, "-m", "marl_uav.train", "--resume", str(run_dir), "--no-progress", "--episodes",
                str(trial.experiment.train.episodes)]
    settings = dict(trial.values)
    argv = [sys.executable, "-m", "marl_uav.train", "--config", str(base_of(sweep, trial)), "--out", str(run_dir),
            "--no-progress"]
    if "num_uavs" in settings:
        argv += ["--uavs", str(settings["num_uavs"])]
    if "seed" in settings:
        argv += ["--seed", str(settings["seed"])]
    if sweep.episodes is not None:
        argv += ["--episodes", str(sweep.episodes)]
    for key, value in settings.items():
        if key not in SPECIAL_AXES:
            argv += ["--set", f"{key}={json.dumps(value)}"]
    return argv


def base_of(sweep: Sweep, trial: Trial) -> Path:
    """The experiment file a trial starts from: its ``config`` axis, else the sweep's base."""
    config = dict(trial.values).get("config")
    return sweep.base if config is None else (sweep.path.parent / config).resolve()


def status(run_dir: Path) -> str:
    """``done``, ``failed``, ``interrupted`` (it has a checkpoint to continue) or ``new``."""
    if (run_dir / EVALUATION).is_file():
        return "done"
    if (run_dir / FAILED).is_file():
        return "failed"
    return "interrupted" if (run_dir / CHECKPOINT).is_file() else "new"


class _Runner:
    """Runs trials as subprocesses, each in a process group of its own so that one Ctrl-C reaches each once."""

    def __init__(self, sweep: Sweep, out: Path) -> None:
        self.sweep, self.out = sweep, out
        self.running: dict[str, subprocess.Popen] = {}
        self.stopping = False
        self.lock = threading.Lock()

    def _call(self, name: str, argv: list[str], log: Path) -> int:
        with self.lock:
            if self.stopping:
                return 130
            with log.open("a") as fh:
                fh.write(f"$ {' '.join(argv)}\n")
                fh.flush()
                process = subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True,
                                           env={**os.environ, "PYTHONUNBUFFERED": "1", PARENT_PID: str(os.getpid())})
            self.running[name] = process
        try:
            return process.wait()
        except BaseException:  # interrupted while waiting (Ray's cancel): stop the trial as Ctrl-C stops train
            process.send_signal(signal.SIGINT)
            process.wait()
            raise
        finally:
            with self.lock:
                self.running.pop(name, None)

    def run(self, trial: Trial) -> str:
        """Train and evaluate one trial; its final status."""
        run_dir = self.out / "trials" / trial.name
        if not self._released(trial.name, run_dir):
            return status(run_dir)
        if not (run_dir / CHECKPOINT).is_file() and run_dir.exists():
            shutil.rmtree(run_dir)  # an earlier start that ended before its first episode: nothing to keep
        run_dir.mkdir(parents=True, exist_ok=True)
        log = run_dir.parent / f"{trial.name}.log"  # beside the run: train wants an empty directory to start in
        code = self._call(trial.name, trial_argv(self.sweep, trial, run_dir), log)
        if code != 0:
            return self._ended(run_dir, log, code, "train")
        results = {}
        for which in self.sweep.eval_checkpoints:
            if which == "best" and not (run_dir / BEST_CHECKPOINT).is_file():
                continue
            argv = [sys.executable, "-m", "marl_uav.evaluate", str(run_dir), "--checkpoint", which, "--episodes",
                    str(self.sweep.eval_episodes), "--seed", str(EVALUATION_SEED), "--json"]
            out_file = run_dir / f"evaluation-{which}.tmp"
            with out_file.open("w") as fh, log.open("a") as errors:  # its messages go to the trial's log
                code = subprocess.run(argv, stdout=fh, stderr=errors,
                                      env={**os.environ, PARENT_PID: str(os.getpid())}).returncode
            if code != 0:
                return self._ended(run_dir, log, code, f"evaluate --checkpoint {which}")
            results[which] = json.loads(out_file.read_text())
            out_file.unlink()
        (run_dir / EVALUATION).write_text(json.dumps(results, indent=1))
        if "best" not in self.sweep.keep_checkpoints:
            (run_dir / BEST_CHECKPOINT).unlink(missing_ok=True)
        return "done"

    def _released(self, name: str, run_dir: Path) -> bool:
        """Whether ``run_dir`` is free to train in, after waiting up to :data:`HELD_WAIT_S` for a trainer that
        still holds it: one of an earlier run of this sweep that died (it stops within a second of its sweep, but
        saving its checkpoint can take a while), or one a user started there. A trial still held is left as it
        stands, and said so, not marked failed."""
        holder = lock_holder(run_dir)
        if holder is None:
            return True
        print(f"{name}: its run directory is held by {holder} (a trainer of an earlier run of this sweep, stopping?);"
              f" waiting up to {HELD_WAIT_S:g} s for it", file=sys.stderr, flush=True)
        deadline = time.monotonic() + HELD_WAIT_S
        while holder is not None and time.monotonic() < deadline and not self.stopping:
            time.sleep(0.5)
            holder = lock_holder(run_dir)
        if holder is not None:
            print(f"{name}: still held by {holder}; left as it stands (stop that process, then run the sweep again)",
                  file=sys.stderr, flush=True)
        return holder is None

    def _ended(self, run_dir: Path, log: Path, code: int, stage: str) -> str:
        if self.stopping or code in (130, 128 + signal.SIGTERM, -signal.SIGINT):
            return "interrupted"
        tail = log.read_text()[-4000:] if log.is_file() else ""
        (run_dir / FAILED).write_text(json.dumps({"stage": stage, "exit_status": code, "log_tail": tail}, indent=1))
        return "failed"

    def stop(self) -> None:
        """Ctrl-C: no new trial starts, and every running one gets one SIGINT (it saves and stops)."""
        with self.lock:
            self.stopping = True
            for process in self.running.values():
                if process.poll() is None:
                    process.send_signal(signal.SIGINT)


def _trial_task(sweep: Sweep, out: Path, trial: Trial) -> str:
    """One trial on a Ray worker: the same subprocesses as on this machine; Ray's cancel stops it like Ctrl-C."""
    try:
        return _Runner(sweep, out).run(trial)
    except KeyboardInterrupt:
        return "interrupted"


def _run_on_ray(sweep: Sweep, out: Path, todo: list[Trial], workers: int, address: str | None,
                bar: _SweepProgress) -> dict[str, str]:
    """Run ``todo`` as Ray tasks of one CPU each: on the cluster at ``address``, or on a local Ray instance of
    ``workers`` CPUs. Ray core, not Ray Tune: a trial resumes from its own checkpoints, so Tune's experiment state
    would be a second record of the same thing. On a cluster ``out`` must be a folder every node sees."""
    import ray

    ray.init(address=address, num_cpus=None if address else workers, include_dashboard=False,
             log_to_driver=False, ignore_reinit_error=True)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_trial_task)
        refs = {task.remote(sweep, out, trial): trial for trial in todo}
        pending = list(refs)
        try:
            while pending:
                _, pending = ray.wait(pending, num_returns=len(pending), timeout=1.0)
                bar.show(out, running=min(len(pending), workers))
        except KeyboardInterrupt:
            for ref in refs:
                ray.cancel(ref)  # a KeyboardInterrupt in the task, which stops its trial with SIGINT
            ray.wait(list(refs), num_returns=len(refs), timeout=60.0)
            raise
        return {refs[ref].name: ray.get(ref) for ref in refs}
    finally:
        ray.shutdown()


#: Asked as a trial is about to start (engine 'local'): None to start it, or why not (it is left as it stands).
MayStart = Callable[["Trial"], "str | None"]
#: Called as each trial ends (engine 'local'), with its name and status, while the others run on.
OnDone = Callable[[str, str], None]


def run_sweep(sweep: Sweep, out: Path, workers: int, retry_failed: bool = False, progress: bool = True,
              engine: str = "local", address: str | None = None, only: Collection[str] | None = None,
              may_start: MayStart | None = None, on_done: OnDone | None = None) -> dict:
    """Run every trial of ``sweep`` not yet done under ``out`` with ``engine`` ('local': ``workers`` processes on
    this machine; 'ray': Ray tasks, on the cluster at ``address`` or a local instance); return the count of
    trials by status. ``only``: the names of the trials to run, the others left as they stand (a report that
    holds some trials' records from an earlier machine runs the rest). With the local engine, ``may_start`` is
    asked before each trial starts (a machine held until a known hour starts only what it can finish) and
    ``on_done`` told as each ends (so that its results are kept before the next ends). The sweep holds ``out``'s
    lock while it runs: a second sweep on it stops with a ConfigError."""
    if only is not None:
        unknown = sorted(set(only) - {t.name for t in sweep.trials})
        if unknown:
            raise ConfigError(f"{sweep.path} has no trial named {', '.join(map(repr, unknown))}")
    if engine != "local" and (may_start or on_done):
        raise ConfigError(f"engine {engine!r}: may_start and on_done are for the local engine")
    prepare(sweep, out)
    with hold_directory(out, "marl_uav.sweep"), _stop_on_signals():
        return _run_sweep(sweep, out, workers, retry_failed, progress, engine, address, only, may_start, on_done)


@contextmanager
def _stop_on_signals() -> Iterator[None]:
    """Ctrl-C and SIGTERM both raise KeyboardInterrupt while a sweep runs, so that it stops its trials (each saves),
    even where SIGINT came in ignored: a sweep started with nohup or `&`, from the CLI or a script such as
    benchmarks/learners.py, whose trials would otherwise inherit the ignored SIGINT and outlive it. A handler can
    only be set in the main thread; elsewhere the caller's signals stand."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {sig: signal.signal(sig, _interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _run_sweep(sweep: Sweep, out: Path, workers: int, retry_failed: bool, progress: bool, engine: str,
               address: str | None, only: Collection[str] | None, may_start: MayStart | None,
               on_done: OnDone | None) -> dict:
    states = {t.name: status(out / "trials" / t.name) for t in sweep.trials}
    if retry_failed:
        for trial in sweep.trials:
            if states[trial.name] == "failed":
                (out / "trials" / trial.name / FAILED).unlink()
                states[trial.name] = status(out / "trials" / trial.name)
    chosen = [t for t in sweep.trials if only is None or t.name in only]
    todo = [t for t in chosen if states[t.name] in ("new", "interrupted")]
    bar = _SweepProgress(chosen, progress, out)
    try:
        if todo and engine == "ray":
            states |= _run_on_ray(sweep, out, todo, workers, address, bar)
        elif todo:
            states |= _run_here(sweep, out, todo, workers, bar, may_start, on_done)
    finally:
        bar.show(out, running=0)
        bar.close()
    counts = {s: list(states.values()).count(s) for s in ("done", "failed", "interrupted", "new")}
    return {k: v for k, v in counts.items() if v}


def _run_here(sweep: Sweep, out: Path, todo: list[Trial], workers: int, bar: _SweepProgress,
              may_start: MayStart | None = None, on_done: OnDone | None = None) -> dict[str, str]:
    """Run ``todo`` on this machine in its order, ``workers`` trials at a time (each a subprocess, the next started
    as one ends, if ``may_start`` lets it); Ctrl-C stops them all."""
    runner = _Runner(sweep, out)

    def run(trial: Trial) -> str:
        why = may_start(trial) if may_start is not None else None
        if why is not None:
            print(f"{trial.name} not started: {why}", flush=True)
            return status(out / "trials" / trial.name)
        state = runner.run(trial)
        if on_done is not None:
            on_done(trial.name, state)
        return state

    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="trial") as pool:
        futures = {pool.submit(run, t): t for t in todo}
        try:
            while any(not f.done() for f in futures):
                bar.show(out, running=sum(1 for f in futures if f.running()))
                time.sleep(1.0)
        except KeyboardInterrupt:
            runner.stop()
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        return {trial.name: future.result() for future, trial in futures.items()}


def prepare(sweep: Sweep, out: Path) -> None:
    """Create ``out`` for ``sweep``, or check that it already holds this sweep (a copy of its file is kept)."""
    copy = out / SWEEP_COPY
    if copy.is_file():
        held = yaml.safe_load(copy.read_text())
        if held != sweep.raw:
            raise ConfigError(f"{out} holds another sweep ({copy} differs from {sweep.path}); pick another --out")
        return
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"{out} exists, is not empty and holds no sweep; pick another --out")
    out.mkdir(parents=True, exist_ok=True)
    copy.write_text(yaml.safe_dump(sweep.raw, sort_keys=False))


class _SweepProgress:
    """A tqdm bar of the episodes of the trials this run of the sweep covers (all, or those ``only`` names), with
    trials done / running / failed (nothing when off); a trial's last episode counts once it is evaluated. It starts
    at the episodes earlier runs left in ``out``, so that the rate and the time left of a resumed sweep count only
    this run's episodes."""

    def __init__(self, trials: list[Trial], enabled: bool, out: Path) -> None:
        self._bar = None
        self._trials = trials
        if enabled:
            from tqdm import tqdm

            total = sum(t.experiment.train.episodes for t in trials)
            self._bar = tqdm(total=total, initial=self._episodes(out), unit="ep", dynamic_ncols=True, file=sys.stderr)

    def _episodes(self, out: Path) -> int:
        """The episodes trained, a trial's last one counted once the trial is evaluated too: the bar reads 100 %
        only when every trial is done."""
        counted = 0
        for trial in self._trials:
            run_dir, episodes = out / "trials" / trial.name, trial.experiment.train.episodes
            counted += min(episodes_done(run_dir), episodes if status(run_dir) == "done" else episodes - 1)
        return counted

    def show(self, out: Path, running: int) -> None:
        if self._bar is None:
            return
        done = sum(1 for t in self._trials if status(out / "trials" / t.name) == "done")
        failed = sum(1 for t in self._trials if status(out / "trials" / t.name) == "failed")
        self._bar.n = self._episodes(out)
        self._bar.set_postfix(done=done, running=running, failed=failed, trials=len(self._trials), refresh=False)
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def report_main(argv: list[str]) -> int:
    """``python -m marl_uav.sweep report DIR``: sweep.csv, report.md and report.png from the run directories."""
    parser = argparse.ArgumentParser(prog="python -m marl_uav.sweep report",
                                     description="rebuild a sweep's sweep.csv, report.md and report.png")
    parser.add_argument("out", type=Path, help="the sweep directory")
    args = parser.parse_args(argv)
    try:
        from marl_uav.experiment.sweep_report import write_report
    except ImportError as exc:
        print(f"error: the report needs the sweep extra (pip install -e '.[sweep]'): {exc}", file=sys.stderr)
        return 2
    try:
        if not (args.out / SWEEP_COPY).is_file():
            raise ConfigError(f"{args.out}: not a sweep directory (it has no {SWEEP_COPY})")
        print(write_report(args.out))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["report"]:
        return report_main(argv[1:])
    parser = argparse.ArgumentParser(prog="python -m marl_uav.sweep", description=__doc__.split("\n")[0],
                                     epilog="python -m marl_uav.sweep report DIR rebuilds a sweep's report")
    parser.add_argument("sweep", type=Path, help="a sweep file (see configs/sweeps/)")
    parser.add_argument("--out", type=Path, help="the sweep directory (default runs/sweeps/<sweep file name>)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="trials run at once on this machine (default: the cores)")
    parser.add_argument("--retry-failed", action="store_true", help="run the trials that failed again")
    parser.add_argument("--engine", choices=["local", "ray"], default="local",
                        help="'local': --workers processes here (default); 'ray': Ray tasks (pip install -e '.[ray]')")
    parser.add_argument("--address", help="with --engine ray: the cluster ('auto' or HOST:PORT); default: start a "
                                          "local Ray instance of --workers CPUs")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        if args.workers < 1:
            raise ConfigError(f"--workers {args.workers}: must be >= 1")
        if args.address and args.engine != "ray":
            raise ConfigError(f"--address {args.address}: is for --engine ray")
        if args.engine == "ray":
            try:
                import ray  # noqa: F401
            except ImportError:
                raise ConfigError("--engine ray needs Ray: pip install -e '.[ray]'") from None
        sweep = load_sweep(args.sweep)
        out = args.out or Path("runs") / "sweeps" / args.sweep.stem
        began, started = time.monotonic(), time.strftime("%Y-%m-%dT%H:%M:%S%z")
        try:
            counts = run_sweep(sweep, out, args.workers, args.retry_failed, progress=not args.no_progress,
                               engine=args.engine, address=args.address)
        finally:  # the sweep's wall-clock time across sessions is the sum over these lines
            if (out / SWEEP_COPY).is_file():
                left = {t.name: status(out / "trials" / t.name) for t in sweep.trials}
                with (out / INVOCATIONS).open("a") as fh:
                    fh.write(json.dumps({"started": started, "wall_min": round((time.monotonic() - began) / 60, 2),
                                         "workers": args.workers, "engine": args.engine,
                                         "trials": {s: list(left.values()).count(s) for s in set(left.values())}})
                             + "\n")
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"\ninterrupted; each running trial kept its last finished episode. Continue with the same command: "
              f"python -m marl_uav.sweep {args.sweep}" + (f" --out {args.out}" if args.out else ""), file=sys.stderr)
        return 130
    minutes = (time.monotonic() - began) / 60
    print(json.dumps({"sweep_dir": str(out), "trials": counts, "wall_min": round(minutes, 1)}, indent=1))
    if counts.get("failed"):
        retry = f"python -m marl_uav.sweep {args.sweep}" + (f" --out {args.out}" if args.out else "") + " --retry-failed"
        print(failures_text(sweep, out, retry), file=sys.stderr)
        return 1
    return 0


def failures_text(sweep: Sweep, out: Path, retry: str) -> str:
    """The failed trials of ``sweep`` in ``out``, each with its failed.json, its stage and exit status and the last
    lines of its log, and the command that runs them again."""
    failed = [t for t in sweep.trials if status(out / "trials" / t.name) == "failed"]
    lines = [f"{len(failed)} trial(s) failed:"]
    for trial in failed:
        run_dir = out / "trials" / trial.name
        failure = json.loads((run_dir / FAILED).read_text())
        lines.append(f"  {trial.name}: {failure['stage']} exited with status {failure['exit_status']}; "
                     f"see {run_dir / FAILED} and {run_dir.parent / (trial.name + '.log')}")
        tail = [line for line in failure["log_tail"].splitlines() if line.strip()][-FAILURE_LINES:]
        lines += [f"    | {line}" for line in tail]
    return "\n".join([*lines, f"Once mended, run them again with: {retry}"])
