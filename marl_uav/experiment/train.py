"""Train MODDPG (N = 1, the paper's learner) or MADDPG (N > 1) on the UAV network.

    python -m marl_uav.train --uavs 1
    python -m marl_uav.train --uavs 3 --algo maddpg --set share_parameters=true --episodes 400
    python -m marl_uav.train --resume runs/20261213-101500-moddpg-n1
    python -m marl_uav.train --uavs 3 --rerun spawn --rerun-every 20     # watch every 20th episode

A run directory holds ``config.yaml`` (the resolved experiment: ``env``, ``algo`` and ``train``
sections, loadable with ``--config``), ``metrics.csv`` (one row of SPEC section 4 metrics per
episode, the team's and, with N > 1, each UAV's as ``uav_i.served`` etc.; flushed as it goes),
``summary.json`` and ``checkpoints/latest.pt`` (written atomically after every
``checkpoint_every`` episodes; model, optimisers, replay, noise and RNG states).
Every ``eval_every`` episodes the noiseless policy plays ``eval_episodes`` validation episodes
(seeds 20000+, apart from the 10000+ of :mod:`marl_uav.experiment.evaluate` so that the choice does not grade
itself) on an env of its own; their means go to ``eval.csv`` and the best by return is kept in
``checkpoints/best.pt``. Validation draws nothing from the training's generators, so what is
learned is the same with it or without it.
``--resume`` continues from the checkpoint to the same result as an uninterrupted run, and may
only change ``train.episodes`` (to extend the run), ``checkpoint_every``, ``eval_every``,
``eval_episodes`` and ``torch_threads`` (config.yaml is checked against the experiment stored in the
checkpoint, so a hand edit is refused too); Ctrl-C, and SIGTERM from a job scheduler, stop cleanly
with the checkpoint of the last finished episode in ``latest.pt``. A file that cannot be written (a full
disk, a directory made unwritable) stops the run with one line naming it, the cause and the ``--resume``
command (exit status 1; the old ``latest.pt`` stays whole); an unwritable run directory, and a learner
too large for the machine's memory (:func:`check_memory`), are refused before the run starts (status 2).
``--rerun spawn | save PATH.rrd | connect [URL]`` logs every ``--rerun-every``-th episode to Rerun (:mod:`marl_uav.viz.rerun_logger`);
the logger only reads the env, so what is learned is the same with it or without it.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import csv
import functools
import json
import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

from marl_uav.algos import Learner, Transition, make_learner
from marl_uav.baselines import EpisodeObserver, evaluate
from marl_uav.config import ConfigError
from marl_uav.envs.wrappers import Moves
from marl_uav.experiment.checkpoint import (
    BEST_CHECKPOINT, CHECKPOINT, CHECKPOINT_FORMAT, LOCK, WriteError, check_run_dir, check_same_run, hold_directory,
    load_checkpoint, restore, restore_best, save_checkpoint, write_atomically, writing,
)
from marl_uav.experiment.experiment import Experiment, load_experiment
from marl_uav.experiment.lifeline import exit_with_parent
from marl_uav.metrics import TEAM_METRICS, UAV_METRICS, mean_std
from marl_uav.viz.cli import add_rerun_arguments, keep_serving, make_logger

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "paper.yaml"
VALIDATION_SEED = 20_000  # validation episodes use seeds 20000, 20001, ...
LAST_EPISODES = 100  # summary.json's last_episodes_mean: the team metrics' mean over the run's last 100 episodes


def episode_seed(run_seed: int, episode: int) -> int:
    """The env seed of episode ``episode`` of a run: independent streams per episode."""
    return int(np.random.SeedSequence([run_seed, episode]).generate_state(1)[0])


COLUMNS = ("episode", "steps", "learning_steps", "critic_loss", "actor_loss", "noise_sigma", "wall_s", *TEAM_METRICS)
EVAL_COLUMNS = ("episode", "learning_steps", *TEAM_METRICS)  # episode: the last one trained before it


def metrics_columns(agents: list[str]) -> tuple[str, ...]:
    """Columns of metrics.csv: the team's metrics, and with more than one UAV each UAV's as ``uav_i.metric``."""
    per_uav = [f"{agent}.{key}" for agent in agents for key in UAV_METRICS] if len(agents) > 1 else []
    return (*COLUMNS, *per_uav)


class _Pending:
    """A UAV's open transition: started when it acted, closed when it may act again."""

    __slots__ = ("obs", "action", "state", "joint_action", "reward", "discount")

    def __init__(self, obs: np.ndarray, action: np.ndarray, state: np.ndarray | None,
                 joint_action: np.ndarray | None) -> None:
        self.obs, self.action, self.state, self.joint_action = obs, action, state, joint_action
        self.reward = np.zeros(4)
        self.discount = 1.0


def run_episode(
    env: Moves, learner: Learner, seed: int, timing: dict[str, float],
    observer: EpisodeObserver | None = None, episode: int = 0,
) -> dict[str, Any]:
    """One training episode: act with exploration, store transitions (of the moves flown, as the moves wrapper
    reports them), learn every step."""
    agents = env.possible_agents
    gamma = learner.config.gamma
    central = learner.centralised
    learner.begin_episode()
    obs, infos = env.reset(seed=seed)
    if observer is not None:
        observer.reset(env, infos, episode)
    state = env.state() if central else None
    pending: dict[int, _Pending] = {}
    steps, losses = 0, []
    while env.agents:
        acting = [i for i, agent in enumerate(agents) if not infos[agent]["busy"]]
        began = time.perf_counter()
        next_obs, _, _, truncations, infos = env.step(learner.act(obs, explore=True))
        timing["env_s"] += time.perf_counter() - began
        joint = np.stack([infos[a]["move"] for a in agents]) if central else None
        for i in acting:
            pending[i] = _Pending(obs[agents[i]], infos[agents[i]]["move"], state, joint)
        if observer is not None:
            observer.step(env, infos)
        next_state = env.state() if central else None
        next_all = np.stack([next_obs[a] for a in agents]) if central else None
        for i, agent in enumerate(agents):
            if i not in pending:
                continue
            p = pending[i]
            p.reward += p.discount * infos[agent]["reward_vector"]
            p.discount *= gamma
            if not infos[agent]["busy"] or truncations[agent]:
                learner.store(i, Transition(p.obs, p.action, p.reward, next_obs[agent], p.discount, p.state,
                                            next_state, p.joint_action, next_all))
                del pending[i]
        began = time.perf_counter()
        loss = learner.update()
        if loss is not None:
            timing["update_s"] += time.perf_counter() - began
            timing["updates"] += 1
            losses.append(loss)
        obs, state = next_obs, next_state
        steps += 1
    learner.end_episode()
    timing["env_steps"] += steps
    summary = env.episode_summary()
    team = summary["team"]
    per_uav = {f"{a}.{k}": summary["per_uav"][a][k] for a in agents for k in UAV_METRICS} if len(agents) > 1 else {}
    return {
        "steps": steps,
        "critic_loss": float(np.mean([l["critic_loss"] for l in losses])) if losses else math.nan,
        "actor_loss": float(np.nanmean([l["actor_loss"] for l in losses])) if losses else math.nan,
        **{k: team[k] for k in TEAM_METRICS},
        **per_uav,
    }


def available_memory_bytes() -> int | None:
    """The memory the kernel can give this process without swapping (MemAvailable of /proc/meminfo); None where
    that is not known (not Linux)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def check_memory(experiment: Experiment, need: dict[str, int]) -> None:
    """Refuse, before its replay is allocated and most of its networks built, a run whose learner
    (:meth:`Learner.memory_bytes` ``need``) cannot fit in the memory available: the full replay twice (a checkpoint
    copies it while it is written) and the networks. A ConfigError that names the keys that set the size."""
    available = available_memory_bytes()
    total = 2 * need["replay"] + need["networks"]
    if available is None or total <= available:
        return
    gib = 2.0 ** 30
    replays = need["replays"]
    shared = "one replay shared by the UAVs" if replays == 1 else f"{replays} replays, one a UAV"
    raise ConfigError(
        f"the run needs about {total / gib:.1f} GiB of memory but this machine has {available / gib:.1f} GiB "
        f"available: the replay {need['replay'] / gib:.2f} GiB ({shared}, of algo.buffer_size = "
        f"{experiment.algo.buffer_size} transitions each, whose size grows with env.num_uavs = "
        f"{experiment.env.num_uavs} and env.num_devices = {experiment.env.num_devices}), twice while a checkpoint is "
        f"written, and the networks {need['networks'] / gib:.2f} GiB. Lower algo.buffer_size or env.num_uavs"
        + (", or share one replay (algo.share_parameters: true)" if replays > 1 and experiment.algorithm == "maddpg"
           else ""))


def _write_config(path: Path, experiment: Experiment) -> None:
    """The resolved experiment as YAML, atomically (a resume may extend ``train.episodes``)."""
    write_atomically(path, lambda tmp: tmp.write_text(yaml.safe_dump(experiment.to_dict(), sort_keys=False)))


class _CsvLog:
    """A CSV file of one row per event, flushed per row; on resume it keeps the rows of episodes < ``keep``
    (rewritten atomically, so that an interrupt then cannot lose the run's history)."""

    def __init__(self, path: Path, columns: tuple[str, ...], keep: int) -> None:
        kept = []
        if path.is_file():
            with path.open() as fh:
                kept = [row for row in csv.DictReader(fh) if int(row["episode"]) < keep]

        def write_kept(tmp: Path) -> None:
            with tmp.open("w", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=columns)
                writer.writeheader()
                writer.writerows(kept)

        write_atomically(path, write_kept)
        self.path = path
        with writing(path):
            self._file = path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=columns)

    def write(self, row: dict) -> None:
        with writing(self.path):
            self._writer.writerow(row)
            self._file.flush()

    def close(self) -> None:
        with contextlib.suppress(OSError):  # a row that a full disk refused is refused again: it was reported
            self._file.close()


def validate(env: Moves, learner: Learner, episodes: int) -> dict[str, float]:
    """Mean team metrics and return of the noiseless policy over the validation seeds; a preference-conditioned
    learner acts for the env's own weights (its next training episode draws a preference again)."""
    if learner.conditioned:
        learner.set_preference(env.config.weights)
    result = evaluate(env, lambda obs: learner.act(obs, explore=False), episodes, seed=VALIDATION_SEED)
    return {k: mean for k, (mean, _) in result["team"].items()}


def train(
    experiment: Experiment, run_dir: Path, *, resume: bool = False, progress: bool = True,
    observer: EpisodeObserver | None = None, observe_every: int = 1,
) -> dict:
    """Train ``experiment`` into ``run_dir`` (continuing its checkpoint if ``resume``); return the summary.

    ``observer`` (e.g. a Rerun logger) watches every ``observe_every``-th episode; it only reads.
    torch's thread count and denormal flushing are set for the whole process (``train.torch_threads``,
    ``train.flush_denormal``) and stay so after the run. The run holds ``run_dir``'s lock while it trains: a second
    trainer on the same directory stops with a ConfigError before it reads or writes anything there.
    """
    if observe_every < 1:
        raise ConfigError(f"observe_every = {observe_every}: must be >= 1")
    with hold_directory(run_dir, "marl_uav.train"):
        return _train(experiment, run_dir, resume, progress, observer, observe_every)


def _train(experiment: Experiment, run_dir: Path, resume: bool, progress: bool, observer: EpisodeObserver | None,
           observe_every: int) -> dict:
    torch.set_num_threads(experiment.train.torch_threads)
    torch.set_flush_denormal(experiment.train.flush_denormal)
    env = experiment.make_env()
    learner = make_learner(experiment.algorithm, env, experiment.algo, experiment.train.seed,
                           functools.partial(check_memory, experiment))
    # wall_s: the training episodes' time (metrics.csv's column); validation_s: the validations' beside it.
    timing = {"env_s": 0.0, "update_s": 0.0, "updates": 0, "env_steps": 0, "wall_s": 0.0, "validation_s": 0.0}
    start, best = 0, None
    if resume:
        checkpoint = load_checkpoint(run_dir)
        check_same_run(checkpoint, experiment, run_dir)
        start, best = int(checkpoint["episodes_done"]), checkpoint.get("best_validation")
        restore(learner, checkpoint, run_dir)
        timing.update(checkpoint["timing"])
        restore_best(run_dir, checkpoint)
    every = experiment.train.eval_every
    try:
        _write_config(run_dir / "config.yaml", experiment)
        metrics = _CsvLog(run_dir / "metrics.csv", metrics_columns(env.possible_agents), keep=start)
        # Opened also when validation is now off, so that rows of episodes this resume replays are dropped.
        keep_log = every or (run_dir / "eval.csv").is_file()
        validation = _CsvLog(run_dir / "eval.csv", EVAL_COLUMNS, keep=start) if keep_log else None
    except WriteError as exc:
        exc.then = _after_write_failure(exc, run_dir, start)
        raise
    validation_env = experiment.make_env() if every else None
    episodes = experiment.train.episodes
    bar = _Progress(episodes, start, progress)
    episode, saved = start, start  # saved: the episodes latest.pt holds
    unsaved: dict | None = None  # the last finished episode's checkpoint while latest.pt may not hold it

    def payload(done: int) -> dict:
        return {"format": CHECKPOINT_FORMAT, "algo": experiment.algorithm, "num_uavs": experiment.env.num_uavs,
                "seed": experiment.train.seed, "episodes_done": done, "experiment": experiment.to_dict(),
                "learner": learner.state_dict(),
                "timing": dict(timing), "best_validation": best}

    try:
        for episode in range(start, episodes):
            began = time.perf_counter()
            watch = observer if observer is not None and episode % observe_every == 0 else None
            result = run_episode(env, learner, episode_seed(experiment.train.seed, episode), timing, watch, episode)
            timing["wall_s"] += time.perf_counter() - began
            row = {"episode": episode, "learning_steps": learner.learning_steps, "noise_sigma": learner.noise.sigma,
                   "wall_s": timing["wall_s"], **result}
            metrics.write(row)
            done, improved = episode + 1, False
            if every and done % every == 0:
                began = time.perf_counter()
                scores = {"episode": episode, "learning_steps": learner.learning_steps,
                          **validate(validation_env, learner, experiment.train.eval_episodes)}
                timing["validation_s"] += time.perf_counter() - began
                scores = {k: scores[k] for k in EVAL_COLUMNS}
                validation.write(scores)
                if best is None or scores["return"] > best["return"]:
                    best, improved = scores, True
            # A new best is written to latest.pt and then to best.pt, so that a resume never starts behind the best
            # it knows of, and can write best.pt again from latest.pt if the interrupt fell between the two.
            if improved or done % experiment.train.checkpoint_every == 0 or done == episodes:
                # Until latest.pt is written, Ctrl-C writes this same checkpoint (nothing trains in between): an
                # interrupt during the write, or after its rename while the folder is synced, leaves this episode.
                state = unsaved = payload(done)
                save_checkpoint(run_dir / CHECKPOINT, state)
                saved, unsaved = done, None
                if improved:
                    save_checkpoint(run_dir / BEST_CHECKPOINT, state)
            else:
                unsaved = copy.deepcopy(payload(done))  # for Ctrl-C: a few ms, against seconds for an episode
            bar.update(row)
    except KeyboardInterrupt:
        bar.close()
        if unsaved is not None:
            save_checkpoint(run_dir / CHECKPOINT, unsaved)
            saved = unsaved["episodes_done"]
        if saved == 0:
            print(f"\ninterrupted in episode {episode}, before the first one ended; there is nothing to resume",
                  file=sys.stderr)
        else:
            print(f"\ninterrupted in episode {episode}; {run_dir / CHECKPOINT} holds the {saved} episodes "
                  f"finished. Continue with: python -m marl_uav.train --resume {run_dir}", file=sys.stderr)
        raise
    except WriteError as exc:
        bar.close()
        exc.then = _after_write_failure(exc, run_dir, saved)
        raise
    finally:
        metrics.close()
        if validation is not None:
            validation.close()
    bar.close()
    summary = _summary(run_dir, experiment, timing, best)
    try:
        with writing(run_dir / "summary.json"):
            (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    except WriteError as exc:
        exc.then = _after_write_failure(exc, run_dir, saved, ended=True)
        raise
    return summary


def _after_write_failure(exc: WriteError, run_dir: Path, saved: int, ended: bool = False) -> str:
    """What a write failure left and how to go on, for its message: the episodes latest.pt holds, the remedy and the
    command that continues the run."""
    if ended:
        return (f"The run itself finished and is saved in {run_dir / CHECKPOINT}. {exc.remedy}, then write the summary "
                f"again with: python -m marl_uav.train --resume {run_dir}")
    if saved == 0:
        return (f"No episode had been saved yet. {exc.remedy}, then start the run again in an empty directory "
                f"(remove {run_dir} first)")
    return (f"Nothing saved is lost: {run_dir / CHECKPOINT} holds the {saved} episode(s) finished before. "
            f"{exc.remedy}, then continue with: python -m marl_uav.train --resume {run_dir}")


def _summary(run_dir: Path, experiment: Experiment, timing: dict, best: dict | None) -> dict:
    with (run_dir / "metrics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    last = rows[-LAST_EPISODES:]
    return {
        "algo": experiment.algorithm,
        "num_uavs": experiment.env.num_uavs,
        "episodes": len(rows),
        "last_episodes": len(last),  # the training episodes last_episodes_mean is over: the last 100, or all
        "last_episodes_mean": {k: m for k, (m, _) in mean_std([{k: float(r[k]) for k in TEAM_METRICS}
                                                               for r in last]).items()},
        "best_validation": best,  # the validation means of checkpoints/best.pt (None without validation)
        "wall_s": timing["wall_s"],
        "validation_s": timing["validation_s"],
        "ms_per_update": 1e3 * timing["update_s"] / timing["updates"] if timing["updates"] else None,
        "env_steps_per_s": timing["env_steps"] / timing["env_s"] if timing["env_s"] else None,
        "train_steps_per_s": timing["env_steps"] / timing["wall_s"] if timing["wall_s"] else None,
    }


class _Progress:
    """A tqdm bar on stderr with served devices, flight power, return and time left (none when off)."""

    def __init__(self, total: int, initial: int, enabled: bool) -> None:
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, unit="ep", dynamic_ncols=True, file=sys.stderr)

    def update(self, row: dict) -> None:
        if self._bar is not None:
            self._bar.set_postfix(served=f"{row['served']:.0f}", power=f"{row['mean_flight_power_w']:.0f}W",
                                  ret=f"{row['return']:.3g}", refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C would be, so that the trainer saves and stops the same way."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated


def default_run_dir(experiment: Experiment) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{stamp}-{experiment.algorithm}-n{experiment.env.num_uavs}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m marl_uav.train", description=__doc__.split("\n")[0])
    parser.add_argument("--uavs", type=int, help="number of UAVs (env.num_uavs)")
    parser.add_argument("--algo", choices=["moddpg", "maddpg"], help="default: moddpg for 1 UAV, maddpg for more")
    parser.add_argument("--config", type=Path, help=f"experiment YAML (default {DEFAULT_CONFIG.name})")
    parser.add_argument("--episodes", type=int, help="episodes to train (default 1600)")
    parser.add_argument("--seed", type=int, help="run seed (default 0)")
    parser.add_argument("--out", type=Path, help="run directory (default runs/<timestamp>-<algo>-n<N>)")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="override a field, e.g. --set num_devices=50 --set algo.batch_size=128")
    parser.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_rerun_arguments(parser, training=True)
    args = parser.parse_args(argv)
    logger = None
    previous_sigterm = signal.signal(signal.SIGTERM, _raise_terminated)
    # Ctrl-C saves and stops even where SIGINT came in ignored (a parent started with nohup or `&`).
    previous_sigint = signal.signal(signal.SIGINT, signal.default_int_handler)
    exit_with_parent()  # a trainer of a sweep stops, saving, when the sweep dies (even by SIGKILL)
    try:
        if args.resume and (args.config or args.out):
            raise ConfigError("--resume uses the run's own config.yaml and directory; drop --config and --out")
        if args.resume:
            check_run_dir(args.resume)
        source = args.resume / "config.yaml" if args.resume else args.config or DEFAULT_CONFIG
        experiment = load_experiment(source, args.sets, uavs=args.uavs, algo=args.algo, episodes=args.episodes,
                                     seed=args.seed)
        run_dir = args.resume or args.out or default_run_dir(experiment)
        if not args.resume and run_dir.exists() and not run_dir.is_dir():
            raise ConfigError(f"--out {run_dir}: is a file, not a directory")
        if not args.resume and run_dir.exists() and any(p.name != LOCK for p in run_dir.iterdir()):
            raise ConfigError(f"{run_dir} exists and is not empty; pick another --out or --resume it")
        if args.rerun_every < 1:
            raise ConfigError(f"--rerun-every {args.rerun_every}: must be >= 1")
        if args.rerun:
            logger = make_logger(args.rerun, experiment.env, f"train {run_dir}")
        summary = train(experiment, run_dir, resume=bool(args.resume), progress=not args.no_progress,
                        observer=logger, observe_every=args.rerun_every)
        print(json.dumps({"run_dir": str(run_dir), **summary}, indent=2), flush=True)
        keep_serving(args.rerun, logger)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except WriteError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except Terminated:
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous_sigterm)
        signal.signal(signal.SIGINT, previous_sigint)
        if logger is not None:
            logger.close()
    return 0
