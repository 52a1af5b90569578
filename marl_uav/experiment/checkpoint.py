"""Checkpoints of a run: written atomically, read with ``weights_only=True``, checked against the run.

A checkpoint (``checkpoints/latest.pt``, and ``checkpoints/best.pt`` for the best validated policy)
holds the learner's networks, optimisers, replay, noise and generator states, the episodes done, the
trainer's timing and the resolved experiment it was trained with.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import pickle
import re
import shutil
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

import torch

from marl_uav.algos import Learner, make_learner
from marl_uav.config import ConfigError
from marl_uav.experiment.experiment import Experiment, experiment_from_sections, load_experiment

CHECKPOINT = Path("checkpoints") / "latest.pt"
BEST_CHECKPOINT = Path("checkpoints") / "best.pt"
CHECKPOINT_FORMAT = 1
LOCK = ".lock"  # held by the one process that writes a run (or sweep) directory; see hold_directory


class WriteError(Exception):
    """A file of a run could not be written: ``path``, and ``cause`` in words ("the disk is full (0.0 MiB free on
    /mnt)", "permission denied"). ``then`` may tell the user what was kept and how to go on."""

    def __init__(self, path: Path, cause: str) -> None:
        super().__init__(f"could not write {path}: {cause}")
        self.path, self.cause, self.then = path, cause, ""

    def __str__(self) -> str:
        return f"could not write {self.path}: {self.cause}" + (f". {self.then}" if self.then else "")

    @property
    def remedy(self) -> str:
        """What the user can do about the cause, as the start of a sentence."""
        if self.cause.startswith("the disk is full"):
            return "Free some space"
        if self.cause in _DENIED.values():
            return f"Make {self.path.parent} writable again"
        return "Mend that"


_FULL = (errno.ENOSPC, errno.EDQUOT)
#: Free space below which a write cut short is put down to a full disk.
_FULL_BELOW_BYTES = 1 << 20
_DENIED = {errno.EACCES: "permission denied", errno.EPERM: "permission denied",
           errno.EROFS: "the file system is read-only"}


def _existing(path: Path) -> Path:
    """``path``, or its nearest parent that exists."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _free_space(path: Path) -> str:
    """The space left on the file system of ``path`` (or its nearest existing parent), in words."""
    folder = _existing(path)
    try:
        return f"{shutil.disk_usage(folder).free / 2**20:.1f} MiB free on {folder}"
    except OSError:
        return "free space unknown"


def write_failure(path: Path, exc: BaseException) -> WriteError:
    """What went wrong writing ``path``, in words: the disk full, permission denied, a read-only file system, or
    the system's own reason. torch.save's C++ writer reports a full disk as "unexpected pos ..." and a refused open
    as "... strerror: Permission denied": these are read too. Call it before the partial file is removed, so that a
    full disk is still full."""
    for error in (exc, exc.__cause__, exc.__context__):
        if isinstance(error, OSError) and error.errno is not None:
            if error.errno in _FULL:
                return WriteError(path, f"the disk is full ({_free_space(path)})")
            if error.errno in _DENIED:
                return WriteError(path, _DENIED[error.errno])
            return WriteError(path, os.strerror(error.errno).lower())
    text = str(exc)
    reason = re.search(r"strerror: ([^.\n]+)", text)
    if reason:
        return WriteError(path, reason.group(1).strip().lower())
    with contextlib.suppress(OSError):
        if shutil.disk_usage(_existing(path)).free < _FULL_BELOW_BYTES:
            return WriteError(path, f"the disk is full ({_free_space(path)})")
    first = text.splitlines()[0] if text else type(exc).__name__
    return WriteError(path, f"the write was cut short ({first}; {_free_space(path)})")


@contextmanager
def writing(path: Path) -> Iterator[None]:
    """Turn an OSError of the block into the :class:`WriteError` of ``path``."""
    try:
        yield
    except OSError as exc:
        raise write_failure(path, exc) from exc


@contextmanager
def hold_directory(directory: Path, by: str) -> Iterator[None]:
    """Hold ``directory``'s lock for the block, or raise ConfigError naming its holder: two trainers (or two sweeps)
    writing one directory would interleave their checkpoints and logs. The lock is the kernel's (``flock``), so a
    process that dies, however it dies, leaves it free; the file keeps the last holder's pid for the message.
    A directory that cannot be made or written is a ConfigError too, before anything starts."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fh = (directory / LOCK).open("a+")
    except OSError as exc:
        cause = write_failure(directory / LOCK, exc).cause
        if isinstance(exc, (NotADirectoryError, FileExistsError)):
            cause = "a part of the path is a file, not a directory"
        raise ConfigError(f"{directory}: cannot be written ({cause}); pick another directory or make it "
                          "writable") from None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        fh.close()
        raise ConfigError(f"{directory} is in use by {holder}; stop it first (SIGINT or SIGTERM saves and stops it) "
                          f"or pick another directory") from None
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} ({by})\n")
        fh.flush()
        yield
    finally:
        fh.close()  # releases the lock


def lock_holder(directory: Path) -> str | None:
    """Who holds ``directory``'s lock ("pid 123 (marl_uav.train)"), or None when nobody does."""
    try:
        fh = (directory / LOCK).open("r")
    except OSError:  # no lock file (or none readable): nobody holds it
        return None
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return fh.read().strip() or "another process"
        fcntl.flock(fh, fcntl.LOCK_UN)
    return None


def write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """``write`` to a temporary file in the same folder, flush it to disk, then rename it to ``path``: a crash
    or an interrupt at any moment leaves the old file or the new one, never a part of either, and no temporary
    file behind. A write that fails raises the :class:`WriteError` of ``path``, which says why."""
    tmp = path.with_suffix(".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write(tmp)
        with tmp.open("rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        # A failed write (OSError, or torch.save's RuntimeError) is put in words while its partial file still fills
        # the disk; the old file stays as it was.
        failure = write_failure(path, exc) if isinstance(exc, (OSError, RuntimeError)) else None
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        if failure is not None:
            raise failure from exc
        raise
    with writing(path):
        folder = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(folder)  # the rename itself
        finally:
            os.close(folder)


def save_checkpoint(path: Path, payload: dict) -> None:
    """Write ``payload`` atomically."""
    write_atomically(path, lambda tmp: torch.save(payload, tmp))


def load_checkpoint(run_dir: Path, which: str = "latest") -> dict:
    """The run's ``latest`` checkpoint, or its ``best`` by validation return."""
    if which not in ("latest", "best"):
        raise ConfigError(f"checkpoint {which!r}: choose 'latest' or 'best'")
    path = run_dir / (CHECKPOINT if which == "latest" else BEST_CHECKPOINT)
    if not path.is_file():
        reason = ("the run stopped before its first episode ended" if which == "latest" else
                  "the run has not been validated yet (train.eval_every)")
        raise ConfigError(f"no checkpoint at {path}: {reason}")
    return _read_checkpoint(path)


#: What every checkpoint of CHECKPOINT_FORMAT holds (``seed``, ``experiment`` and ``best_validation`` came later
#: or may be None).
_REQUIRED = ("algo", "num_uavs", "episodes_done", "learner", "timing")


def _read_checkpoint(path: Path) -> dict:
    """``torch.load(path, weights_only=True)``; a file that is not a checkpoint of this format is a ConfigError."""
    if path.stat().st_size == 0:
        raise ConfigError(f"{path}: is empty (0 bytes), not a checkpoint; it was truncated after it was written, "
                          "or never written whole")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # torch's notes on pickle protocols of files that are no checkpoint
            checkpoint = torch.load(path, weights_only=True)
    except EOFError as exc:
        raise ConfigError(f"{path}: ends too early to be a checkpoint (a truncated file)") from exc
    except pickle.UnpicklingError as exc:
        # torch's message advises loading with weights_only=False, which would run whatever code the file holds:
        # that advice is not passed on.
        raise ConfigError(f"{path}: is not a checkpoint that marl_uav wrote: it holds something other than tensors "
                          "and plain values, or is corrupt") from exc
    except Exception as exc:  # noqa: BLE001 - a damaged file fails deep in torch's readers in many ways
        reason = str(exc).split(". ")[0].strip()
        if not reason or "weights_only" in reason:  # torch's wording about weights_only is not passed on
            reason = type(exc).__name__
        raise ConfigError(f"{path}: is corrupt or truncated, not a readable checkpoint ({reason})") from exc
    if not isinstance(checkpoint, dict):
        raise ConfigError(f"{path}: holds a {type(checkpoint).__name__}, not a marl_uav checkpoint")
    if checkpoint.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"{path}: checkpoint format {checkpoint.get('format')!r}; this version of marl_uav "
                          f"reads format {CHECKPOINT_FORMAT}")
    missing = [key for key in _REQUIRED if key not in checkpoint]
    if missing:
        raise ConfigError(f"{path}: not a whole checkpoint, it lacks {', '.join(missing)}")
    return checkpoint


def check_compatible(checkpoint: dict, experiment: Experiment, where: Path) -> None:
    """A checkpoint must match the experiment's algorithm, number of UAVs and seed."""
    algo, n = checkpoint["algo"], checkpoint["num_uavs"]
    if algo != experiment.algorithm or n != experiment.env.num_uavs:
        raise ConfigError(
            f"{where}: checkpoint is for {algo} with {n} UAV(s), but the run asks for "
            f"{experiment.algorithm} with {experiment.env.num_uavs}"
        )
    seed = checkpoint.get("seed", experiment.train.seed)  # checkpoints before the seed was saved have none
    if seed != experiment.train.seed:
        raise ConfigError(f"{where}: checkpoint was trained with seed {seed}, but the run asks for seed "
                          f"{experiment.train.seed}; a resumed run keeps its seed")


#: Train fields a resume may change: how long a run is, how often it is saved and validated, and on
#: how many threads; none of them changes what it learns.
RESUMABLE_CHANGES = ("episodes", "checkpoint_every", "eval_every", "eval_episodes", "torch_threads")


def trained_experiment(checkpoint: dict, run_dir: Path) -> Experiment:
    """The experiment the checkpoint was trained with (older checkpoints did not store it: then config.yaml's)."""
    if "experiment" not in checkpoint:
        return load_experiment(run_dir / "config.yaml")
    return experiment_from_sections(checkpoint["experiment"], f"{run_dir} (the checkpoint's experiment)")


def check_same_run(checkpoint: dict, experiment: Experiment, where: Path) -> None:
    """``experiment`` (config.yaml and any ``--set``) is the run the checkpoint was trained with: the same
    algorithm, number of UAVs and seed (:func:`check_compatible`), only :data:`RESUMABLE_CHANGES` may differ, and
    ``train.episodes`` not below what is already trained.

    This also catches a hand edit of config.yaml after the checkpoint was written."""
    check_compatible(checkpoint, experiment, where)
    stored = trained_experiment(checkpoint, where)
    old, new = stored.to_dict(), experiment.to_dict()
    old["train"]["algo"], new["train"]["algo"] = stored.algorithm, experiment.algorithm  # 'auto' is what it resolves to
    changed = [f"{section}.{key} = {new[section][key]!r} (the run has {old[section][key]!r})"
               for section in old for key in old[section]
               if old[section][key] != new[section][key] and not (section == "train" and key in RESUMABLE_CHANGES)]
    if changed:
        raise ConfigError(f"{where}: the checkpoint continues the run as it was trained, but config.yaml and --set "
                          f"would change {'; '.join(changed)}. Only train.{', train.'.join(RESUMABLE_CHANGES)} may "
                          "change; start a new run for the rest")
    done = int(checkpoint["episodes_done"])
    if experiment.train.episodes < done:
        raise ConfigError(f"{where}: episodes = {experiment.train.episodes}, but the run has already trained "
                          f"{done}")


def restore(learner: Learner, checkpoint: dict, where: Path) -> None:
    """Load the checkpoint's learner state; networks of other sizes are a clear error, not a traceback."""
    try:
        learner.load_state_dict(checkpoint["learner"])
    except (RuntimeError, ValueError, KeyError) as exc:
        raise ConfigError(f"{where}: the checkpoint does not fit the networks of config.yaml (was it edited?): "
                          f"{str(exc).splitlines()[0]}") from exc


def check_run_dir(run_dir: Path) -> None:
    """``run_dir`` must be a run directory of marl_uav.train (one with its config.yaml)."""
    if not run_dir.exists():
        raise ConfigError(f"{run_dir}: no such directory")
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: is a file, not a run directory of marl_uav.train")
    if not (run_dir / "config.yaml").is_file():
        raise ConfigError(f"{run_dir}: is not a run directory of marl_uav.train (it has no config.yaml)")


def load_trained(run_dir: Path, which: str = "latest") -> tuple[Experiment, Learner, dict]:
    """The experiment of ``run_dir``, its learner restored from a checkpoint (``latest`` or ``best``), and the
    checkpoint."""
    check_run_dir(run_dir)
    experiment = load_experiment(run_dir / "config.yaml")
    if which == "best" and not (run_dir / BEST_CHECKPOINT).is_file():
        raise ConfigError(_not_validated(run_dir, experiment))
    checkpoint = load_checkpoint(run_dir, which)
    check_same_run(checkpoint, experiment, run_dir)
    learner = make_learner(experiment.algorithm, experiment.make_env(), experiment.algo, experiment.train.seed)
    restore(learner, checkpoint, run_dir)
    return experiment, learner, checkpoint


def episodes_done(run_dir: Path) -> int:
    """Rows of the run's metrics.csv: its finished episodes (0 before the first, or without the file)."""
    try:
        with (run_dir / "metrics.csv").open() as fh:
            return max(sum(1 for _ in fh) - 1, 0)
    except OSError:
        return 0


def _not_validated(run_dir: Path, experiment: Experiment) -> str:
    """Why a run has no best.pt yet, and how to get one."""
    every = experiment.train.eval_every
    head = f"no checkpoint at {run_dir / BEST_CHECKPOINT}: the run has not been validated yet"
    if every == 0:
        return f"{head}: it never validates (train.eval_every = 0). Evaluate its final policy (--checkpoint latest)"
    return (f"{head}: it validates its policy every train.eval_every = {every} episodes and has trained "
            f"{episodes_done(run_dir)}. "
            f"Evaluate its final policy (--checkpoint latest, the default), or train it on until it validates (after "
            f"episode {every}): "
            f"python -m marl_uav.train --resume {run_dir} --episodes {max(every, experiment.train.episodes)}")


def restore_best(run_dir: Path, checkpoint: dict) -> None:
    """Write best.pt again if the checkpoint a resume starts from is the best validated one and best.pt does not
    hold it. The trainer writes a new best to latest.pt first and then, the same state, to best.pt, so an
    interrupt between the two writes leaves the best in latest.pt only."""
    best, done = checkpoint.get("best_validation"), int(checkpoint["episodes_done"])
    if best is None or int(best["episode"]) + 1 != done:
        return
    path = run_dir / BEST_CHECKPOINT
    if not path.is_file() or int(_read_checkpoint(path)["episodes_done"]) != done:
        save_checkpoint(path, checkpoint)
