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
(seeds 20000+, apart from the 10000+ of :mod:`marl_uav.evaluate` so that the choice does not grade
itself) on an env of its own; their means go to ``eval.csv`` and the best by return is kept in
``checkpoints/best.pt``. Validation draws nothing from the training's generators, so what is
learned is the same with it or without it.
``--resume`` continues from the checkpoint to the same result as an uninterrupted run, and may
only change ``train.episodes`` (to extend the run), ``checkpoint_every``, ``eval_every``,
``eval_episodes`` and ``torch_threads`` (config.yaml is checked against the experiment stored in the
checkpoint, so a hand edit is refused too); Ctrl-C stops cleanly with the checkpoint of the last
finished episode in ``latest.pt``. ``--rerun spawn | save PATH.rrd | connect [URL]`` logs every
``--rerun-every``-th episode to Rerun (:mod:`marl_uav.viz.rerun_logger`); the logger only reads
the env, so what is learned is the same with it or without it.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import os
import pickle
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal, Mapping, Sequence

import numpy as np
import torch
import yaml

from marl_uav.algos import DDPGConfig, Learner, Transition, make_learner
from marl_uav.baselines import EpisodeObserver, evaluate
from marl_uav.config import (
    ConfigError, EnvConfig, Validated, field_names, from_mapping, param, parse_value, read_sections, to_plain,
)
from marl_uav.envs import UAVNetworkEnv
from marl_uav.metrics import TEAM_METRICS, UAV_METRICS
from marl_uav.viz.cli import add_rerun_arguments, make_logger

DEFAULT_CONFIG = Path(__file__).resolve().parent.parent / "configs" / "paper.yaml"
CHECKPOINT = Path("checkpoints") / "latest.pt"
BEST_CHECKPOINT = Path("checkpoints") / "best.pt"
VALIDATION_SEED = 20_000  # validation episodes use seeds 20000, 20001, ...
CHECKPOINT_FORMAT = 1


@dataclass(frozen=True)
class TrainConfig(Validated):
    """How a run is driven (the learner's hyperparameters are in DDPGConfig)."""

    algo: Literal["auto", "moddpg", "maddpg"] = param("auto", "", "'auto': MODDPG for one UAV, MADDPG for more")
    episodes: int = param(1600, "", "episodes to train (the paper's 1600)")
    seed: int = param(0, "", "seed of the run: episode seeds and the learner's generators derive from it")
    checkpoint_every: int = param(1, "episodes", "write checkpoints/latest.pt after this many episodes")
    eval_every: int = param(50, "episodes", "validate the noiseless policy after this many episodes; the best "
                            "goes to checkpoints/best.pt (0 = never)")
    eval_episodes: int = param(5, "", "validation episodes per evaluation (seeds 20000+)")
    torch_threads: int = param(1, "", "torch.set_num_threads; 2 is 9 to 15 % faster on an idle 2-core machine, "
                               "many times slower beside any other work (docs/learning.md)")
    flush_denormal: bool = param(True, "", "treat float32 denormals as 0: late in training Adam's second moments "
                                 "fall into that range and make each update 2.6x slower (measured)")

    def _rules(self) -> list[tuple[str, bool, str]]:
        rules = [(n, getattr(self, n) >= 1, "must be >= 1") for n in ("episodes", "checkpoint_every", "torch_threads",
                                                                      "eval_episodes")]
        return [*rules, ("eval_every", self.eval_every >= 0, "must be >= 0")]


@dataclass(frozen=True)
class Experiment:
    """The three layers of a run, each validated on its own."""

    env: EnvConfig
    algo: DDPGConfig
    train: TrainConfig

    def __post_init__(self) -> None:
        if self.algo.share_parameters and self.algorithm != "maddpg":
            raise ConfigError(f"algo.share_parameters = true with {self.algorithm}: parameter sharing is an option of "
                              "MADDPG; MODDPG gives each UAV its own actor and critic (set train.algo=maddpg)")

    @property
    def algorithm(self) -> str:
        if self.train.algo != "auto":
            return self.train.algo
        return "moddpg" if self.env.num_uavs == 1 else "maddpg"

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {"env": to_plain(self.env), "algo": to_plain(self.algo), "train": to_plain(self.train)}


SECTION_TYPES = {"env": EnvConfig, "algo": DDPGConfig, "train": TrainConfig}


def load_experiment(
    path: str | Path, sets: Sequence[str] = (), *, uavs: int | None = None, **train_overrides: Any
) -> Experiment:
    """Read the experiment in ``path``, apply ``--set key=value`` strings, ``uavs`` (env.num_uavs) and
    train overrides (``episodes=...``, as the CLI flags of the same names).

    A bad value names where it came from: the file, the ``--set`` item or the flag.
    """
    sections = read_sections(path)
    origins: dict[str, dict[str, str]] = {name: {} for name in SECTION_TYPES}

    def override(section: str, key: str, value: Any, origin: str) -> None:
        sections[section][key] = value
        origins[section][key] = origin

    for item in sets:
        override(*_parse_set(item), f"--set {item}")
    if uavs is not None:
        override("env", "num_uavs", uavs, f"--uavs {uavs}")
    for key, value in train_overrides.items():
        if value is not None:
            override("train", key, value, f"--{key} {value}")
    return experiment_from_sections(sections, str(path), origins)


def experiment_from_sections(
    sections: Mapping[str, Mapping[str, Any]], source: str, origins: Mapping[str, Mapping[str, str]] | None = None
) -> Experiment:
    """Validate the ``env``, ``algo`` and ``train`` mappings into an :class:`Experiment`; errors name ``source``."""
    return Experiment(**{name: from_mapping(cls, sections[name], source, name, (origins or {}).get(name))
                         for name, cls in SECTION_TYPES.items()})


def _parse_set(item: str) -> tuple[str, str, Any]:
    """``[section.]key=value`` -> (section, key, YAML-parsed value); a bare key must be unique."""
    if "=" not in item:
        raise ConfigError(f"--set {item!r}: expected key=value")
    name, raw = item.split("=", 1)
    if not raw.strip():
        raise ConfigError(f"--set {item!r}: needs a value after '='")
    value = parse_value(raw)
    if "." in name:
        section, key = name.split(".", 1)
        if section not in SECTION_TYPES:
            raise ConfigError(f"--set {item!r}: unknown section {section!r}; sections are {list(SECTION_TYPES)}")
        candidates = [section] if key in field_names(SECTION_TYPES[section]) else []
        elsewhere = [f"{s}.{key}" for s, cls in SECTION_TYPES.items() if s != section and key in field_names(cls)]
        if not candidates and elsewhere:
            raise ConfigError(f"--set {item!r}: {key!r} is not a field of {section}; did you mean {' or '.join(elsewhere)}?")
    else:
        key = name
        candidates = [s for s, cls in SECTION_TYPES.items() if key in field_names(cls)]
    if len(candidates) != 1:
        known = sorted(f"{s}.{f}" for s, cls in SECTION_TYPES.items() for f in field_names(cls))
        reason = "is ambiguous" if candidates else "is not a config field"
        raise ConfigError(f"--set {item!r}: {key!r} {reason}; fields are {known}")
    return candidates[0], key, value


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
    env: UAVNetworkEnv, learner: Learner, seed: int, timing: dict[str, float],
    observer: EpisodeObserver | None = None, episode: int = 0,
) -> dict[str, Any]:
    """One training episode: act with exploration, store transitions, learn every step."""
    agents = env.possible_agents
    gamma = learner.config.gamma
    central = learner.centralised
    obs, infos = env.reset(seed=seed)
    if observer is not None:
        observer.reset(env, infos, episode)
    state = env.state() if central else None
    pending: dict[int, _Pending] = {}
    steps, losses = 0, []
    while env.agents:
        actions = learner.act(obs, explore=True)
        joint = np.stack([actions[a] for a in agents]) if central else None
        for i, agent in enumerate(agents):
            if not infos[agent]["busy"]:
                pending[i] = _Pending(obs[agent], actions[agent], state, joint)
        began = time.perf_counter()
        next_obs, _, _, truncations, infos = env.step(actions)
        timing["env_s"] += time.perf_counter() - began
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
    timing["env_steps"] += steps
    summary = infos[agents[0]]["episode"]
    team = summary["team"]
    per_uav = {f"{a}.{k}": summary["per_uav"][a][k] for a in agents for k in UAV_METRICS} if len(agents) > 1 else {}
    return {
        "steps": steps,
        "critic_loss": float(np.mean([l["critic_loss"] for l in losses])) if losses else math.nan,
        "actor_loss": float(np.nanmean([l["actor_loss"] for l in losses])) if losses else math.nan,
        **{k: team[k] for k in TEAM_METRICS},
        **per_uav,
    }


def _write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """``write`` to a temporary file in the same folder, then rename it to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    write(tmp)
    os.replace(tmp, path)


def save_checkpoint(path: Path, payload: dict) -> None:
    """Write ``payload`` atomically."""
    _write_atomically(path, lambda tmp: torch.save(payload, tmp))


def _write_config(path: Path, experiment: Experiment) -> None:
    """The resolved experiment as YAML, atomically (a resume may extend ``train.episodes``)."""
    _write_atomically(path, lambda tmp: tmp.write_text(yaml.safe_dump(experiment.to_dict(), sort_keys=False)))


def load_checkpoint(run_dir: Path, which: str = "latest") -> dict:
    """The run's ``latest`` checkpoint, or its ``best`` by validation return."""
    if which not in ("latest", "best"):
        raise ConfigError(f"checkpoint {which!r}: choose 'latest' or 'best'")
    path = run_dir / (CHECKPOINT if which == "latest" else BEST_CHECKPOINT)
    if not path.is_file():
        reason = ("the run stopped before its first episode ended" if which == "latest" else
                  "the run has not been validated yet (train.eval_every)")
        raise ConfigError(f"no checkpoint at {path}: {reason}")
    checkpoint = _read_checkpoint(path)
    if checkpoint.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"{path}: checkpoint format {checkpoint.get('format')!r}; this version of marl_uav "
                          f"reads format {CHECKPOINT_FORMAT}")
    return checkpoint


def _read_checkpoint(path: Path) -> dict:
    """``torch.load(path, weights_only=True)``; a file that is not a checkpoint is a ConfigError."""
    try:
        return torch.load(path, weights_only=True)
    except (RuntimeError, EOFError, pickle.UnpicklingError) as exc:
        raise ConfigError(f"{path}: cannot be read as a checkpoint ({str(exc).splitlines()[0]})") from exc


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
    """``experiment`` (config.yaml and any ``--set``) is the run the checkpoint was trained with: only
    :data:`RESUMABLE_CHANGES` may differ, and ``train.episodes`` not below what is already trained.

    This also catches a hand edit of config.yaml after the checkpoint was written."""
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
    episodes_done = int(checkpoint["episodes_done"])
    if experiment.train.episodes < episodes_done:
        raise ConfigError(f"{where}: episodes = {experiment.train.episodes}, but the run has already trained "
                          f"{episodes_done}")


def restore(learner: Learner, checkpoint: dict, where: Path) -> None:
    """Load the checkpoint's learner state; networks of other sizes are a clear error, not a traceback."""
    try:
        learner.load_state_dict(checkpoint["learner"])
    except (RuntimeError, ValueError, KeyError) as exc:
        raise ConfigError(f"{where}: the checkpoint does not fit the networks of config.yaml (was it edited?): "
                          f"{str(exc).splitlines()[0]}") from exc


def load_trained(run_dir: Path, which: str = "latest") -> tuple[Experiment, Learner, dict]:
    """The experiment of ``run_dir``, its learner restored from a checkpoint (``latest`` or ``best``), and the
    checkpoint."""
    experiment = load_experiment(run_dir / "config.yaml")
    checkpoint = load_checkpoint(run_dir, which)
    check_compatible(checkpoint, experiment, run_dir)
    check_same_run(checkpoint, experiment, run_dir)
    learner = make_learner(experiment.algorithm, UAVNetworkEnv(experiment.env), experiment.algo, experiment.train.seed)
    restore(learner, checkpoint, run_dir)
    return experiment, learner, checkpoint


def _drop_best_ahead_of(run_dir: Path, start: int) -> None:
    """Remove a best.pt written after the checkpoint a resume starts from (an interrupt between the two
    writes): its episodes are replayed, and the replay writes it again if it is still the best."""
    path = run_dir / BEST_CHECKPOINT
    if path.is_file() and int(_read_checkpoint(path)["episodes_done"]) > start:
        path.unlink()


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

        _write_atomically(path, write_kept)
        self._file = path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=columns)

    def write(self, row: dict) -> None:
        self._writer.writerow(row)
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def validate(env: UAVNetworkEnv, learner: Learner, episodes: int) -> dict[str, float]:
    """Mean team metrics and return of the noiseless policy over the validation seeds."""
    result = evaluate(env, lambda obs: learner.act(obs, explore=False), episodes, seed=VALIDATION_SEED)
    return {k: mean for k, (mean, _) in result["team"].items()}


def train(
    experiment: Experiment, run_dir: Path, *, resume: bool = False, progress: bool = True,
    observer: EpisodeObserver | None = None, observe_every: int = 1,
) -> dict:
    """Train ``experiment`` into ``run_dir`` (continuing its checkpoint if ``resume``); return the summary.

    ``observer`` (e.g. a Rerun logger) watches every ``observe_every``-th episode; it only reads.
    torch's thread count and denormal flushing are set for the whole process (``train.torch_threads``,
    ``train.flush_denormal``) and stay so after the run.
    """
    if observe_every < 1:
        raise ConfigError(f"observe_every = {observe_every}: must be >= 1")
    torch.set_num_threads(experiment.train.torch_threads)
    torch.set_flush_denormal(experiment.train.flush_denormal)
    env = UAVNetworkEnv(experiment.env)
    learner = make_learner(experiment.algorithm, env, experiment.algo, experiment.train.seed)
    timing = {"env_s": 0.0, "update_s": 0.0, "updates": 0, "env_steps": 0, "wall_s": 0.0}
    start, best = 0, None
    if resume:
        checkpoint = load_checkpoint(run_dir)
        check_compatible(checkpoint, experiment, run_dir)
        start, best = int(checkpoint["episodes_done"]), checkpoint.get("best_validation")
        check_same_run(checkpoint, experiment, run_dir)
        restore(learner, checkpoint, run_dir)
        timing.update(checkpoint["timing"])
        _drop_best_ahead_of(run_dir, start)
    run_dir.mkdir(parents=True, exist_ok=True)
    _write_config(run_dir / "config.yaml", experiment)
    every = experiment.train.eval_every
    metrics = _CsvLog(run_dir / "metrics.csv", metrics_columns(env.possible_agents), keep=start)
    # Opened also when validation is now off, so that rows of episodes this resume replays are dropped.
    keep_log = every or (run_dir / "eval.csv").is_file()
    validation = _CsvLog(run_dir / "eval.csv", EVAL_COLUMNS, keep=start) if keep_log else None
    validation_env = UAVNetworkEnv(experiment.env) if every else None
    episodes = experiment.train.episodes
    bar = _Progress(episodes, start, progress)
    episode = start
    unsaved: dict | None = None  # with checkpoint_every > 1, a copy of the last finished episode's checkpoint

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
                scores = {"episode": episode, "learning_steps": learner.learning_steps,
                          **validate(validation_env, learner, experiment.train.eval_episodes)}
                scores = {k: scores[k] for k in EVAL_COLUMNS}
                validation.write(scores)
                if best is None or scores["return"] > best["return"]:
                    best, improved = scores, True
                    save_checkpoint(run_dir / BEST_CHECKPOINT, payload(done))
            # latest.pt follows every new best.pt, so that a resume never starts behind the best it knows of.
            if improved or done % experiment.train.checkpoint_every == 0 or done == episodes:
                unsaved = None  # cleared first: an interrupt during the write must not put an older copy back
                save_checkpoint(run_dir / CHECKPOINT, payload(done))
            else:
                unsaved = copy.deepcopy(payload(done))  # for Ctrl-C: a few ms, against seconds for an episode
            bar.update(row)
    except KeyboardInterrupt:
        bar.close()
        if unsaved is not None:
            save_checkpoint(run_dir / CHECKPOINT, unsaved)
        saved = int(load_checkpoint(run_dir)["episodes_done"]) if (run_dir / CHECKPOINT).is_file() else 0
        if saved == 0:
            print(f"\ninterrupted in episode {episode}, before the first one ended; there is nothing to resume",
                  file=sys.stderr)
        else:
            print(f"\ninterrupted in episode {episode}; {run_dir / CHECKPOINT} holds the {saved} episodes "
                  f"finished. Continue with: python -m marl_uav.train --resume {run_dir}", file=sys.stderr)
        raise
    finally:
        metrics.close()
        if validation is not None:
            validation.close()
    bar.close()
    summary = _summary(run_dir, experiment, timing, best)
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


def _summary(run_dir: Path, experiment: Experiment, timing: dict, best: dict | None) -> dict:
    with (run_dir / "metrics.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    last = rows[-100:]
    return {
        "algo": experiment.algorithm,
        "num_uavs": experiment.env.num_uavs,
        "episodes": len(rows),
        "last_100_mean": {k: float(np.mean([float(r[k]) for r in last])) for k in TEAM_METRICS},
        "best_validation": best,  # the validation means of checkpoints/best.pt (None without validation)
        "wall_s": timing["wall_s"],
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
    try:
        if args.resume and (args.config or args.out):
            raise ConfigError("--resume uses the run's own config.yaml and directory; drop --config and --out")
        source = args.resume / "config.yaml" if args.resume else args.config or DEFAULT_CONFIG
        experiment = load_experiment(source, args.sets, uavs=args.uavs, algo=args.algo, episodes=args.episodes,
                                     seed=args.seed)
        run_dir = args.resume or args.out or default_run_dir(experiment)
        if not args.resume and run_dir.exists() and any(run_dir.iterdir()):
            raise ConfigError(f"{run_dir} exists and is not empty; pick another --out or --resume it")
        if args.rerun_every < 1:
            raise ConfigError(f"--rerun-every {args.rerun_every}: must be >= 1")
        if args.rerun:
            logger = make_logger(args.rerun, experiment.env, f"train {run_dir}")
        summary = train(experiment, run_dir, resume=bool(args.resume), progress=not args.no_progress,
                        observer=logger, observe_every=args.rerun_every)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    finally:
        if logger is not None:
            logger.close()
    print(json.dumps({"run_dir": str(run_dir), **summary}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
