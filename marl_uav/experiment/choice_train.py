"""Training the device-choosing learner (:mod:`marl_uav.algos.choice_ppo`) as a run: a config, a run directory,
progress, checkpoints, resumption.

A config (``configs/association.yaml``) holds four sections, each validated into its frozen dataclass at load
time: ``env`` (:class:`~marl_uav.config.EnvConfig`, association 'learned'), ``choices``
(:class:`~marl_uav.envs.choices.ChoicesConfig`), ``algo`` (:class:`~marl_uav.algos.choice_ppo.ChoicePPOConfig`)
and ``train`` (:class:`ChoiceTrainConfig`). :func:`train_choices` trains for ``train.minutes`` of wall clock,
validates the greedy policy every ``eval_every`` updates on seeds 20000+ (never the evaluation seeds 10000+),
writes ``curve.csv`` (one row a validation) and ``latest.pt`` after every update, and resumes from them.
"""

from __future__ import annotations

import csv
import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import torch
import yaml

from marl_uav.algos.choice_ppo import ChoicePPOConfig, ChooserNet, collect, evaluate_policy, make_net, update
from marl_uav.config import ConfigError, EnvConfig, Validated, from_mapping, param, parse_value, read_sections, to_plain
from marl_uav.envs import UAVNetworkEnv
from marl_uav.envs.choices import Choices, ChoicesConfig

VALIDATION_SEED = 20_000
CURVE_FIELDS = ("update", "wall_s", "env_steps", "decisions", "episodes", "val_data_mbit", "val_return",
                "val_energy_per_mbit_j", "val_near_collisions", "train_data_mbit", "entropy")
#: The curve's columns on an env with batteries (and ages): the UAVs lost and the mean age on validation.
MISSION_FIELDS = ("val_uavs_lost", "val_mean_age_s", "train_uavs_lost")


@dataclass(frozen=True)
class ChoiceTrainConfig(Validated):
    """How a run of the choice learner is driven."""

    minutes: float = param(20.0, "min", "wall-clock budget of the training (checkpoints and validation included)")
    seed: int = param(0, "", "seed of the run: the network, the sampling and the episode seeds derive from it")
    eval_every: int = param(20, "updates", "validate the greedy policy after this many updates")
    eval_episodes: int = param(5, "", "validation episodes (seeds 20000+)")
    train_uavs: tuple[int, ...] = param((), "", "train on a mix of these N (each rollout's episodes spread over "
                                        "them); empty: env.num_uavs alone")
    torch_threads: int = param(1, "", "torch.set_num_threads")

    def _rules(self) -> list[tuple[str, bool, str]]:
        return [("minutes", self.minutes > 0, "must be > 0"), ("seed", self.seed >= 0, "must be >= 0"),
                ("eval_every", self.eval_every >= 1, "must be >= 1"),
                ("eval_episodes", self.eval_episodes >= 1, "must be >= 1"),
                ("train_uavs", all(n >= 1 for n in self.train_uavs), "must be numbers of UAVs >= 1"),
                ("torch_threads", self.torch_threads >= 1, "must be >= 1")]


SECTION_TYPES = {"env": EnvConfig, "choices": ChoicesConfig, "algo": ChoicePPOConfig, "train": ChoiceTrainConfig}


@dataclass(frozen=True)
class ChoiceExperiment:
    """The layers of a run of the choice learner."""

    env: EnvConfig
    choices: ChoicesConfig
    algo: ChoicePPOConfig
    train: ChoiceTrainConfig

    def make_env(self, num_uavs: int | None = None, **overrides: Any) -> Choices:
        """The run's env (with ``num_uavs`` UAVs, or the config's), wrapped in its choices."""
        env = self.env if num_uavs is None else self.env.replace(num_uavs=num_uavs)
        return Choices(UAVNetworkEnv(env.replace(**overrides) if overrides else env), self.choices)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {name: to_plain(getattr(self, name)) for name in SECTION_TYPES}


def load_choice_experiment(path: str | Path, sets: Sequence[str] = ()) -> ChoiceExperiment:
    """Read ``path`` (a file or a preset's name) and apply ``section.key=value`` strings; every value is validated."""
    sections = read_sections(path)
    for item in sets:
        key, _, value = item.partition("=")
        section, _, name = key.partition(".")
        if section not in SECTION_TYPES or not name or not _:
            raise ConfigError(f"--set {item!r}: expected section.key=value with a section of {list(SECTION_TYPES)}")
        sections[section][name] = parse_value(value)
    return experiment_from_sections(sections, str(path))


def experiment_from_sections(sections: Mapping[str, Mapping[str, Any]], source: str) -> ChoiceExperiment:
    """Validate the four sections; a DDPG ``moves`` section has no place here."""
    if sections.get("moves"):
        raise ConfigError(f"{source}: a 'moves' section shapes the DDPG learners' actions; the choice learner's "
                          "actions are set by 'choices'")
    return ChoiceExperiment(**{name: from_mapping(cls, sections.get(name, {}), source, name)
                               for name, cls in SECTION_TYPES.items()})


def _env_sizes(experiment: ChoiceExperiment) -> list[int]:
    return list(experiment.train.train_uavs) or [experiment.env.num_uavs]


def load_net(run_dir: Path, experiment: ChoiceExperiment | None = None) -> ChooserNet:
    """The policy a run wrote last (``latest.pt``)."""
    experiment = experiment or read_experiment(run_dir)
    net = make_net(len(experiment.choices.speeds_mps), experiment.algo, experiment.train.seed, experiment.env)
    net.load_state_dict(torch.load(run_dir / "latest.pt", weights_only=True)["net"])
    return net


def read_experiment(run_dir: Path) -> ChoiceExperiment:
    """The experiment a run directory was trained with."""
    with (run_dir / "config.yaml").open() as fh:
        return experiment_from_sections(yaml.safe_load(fh), str(run_dir / "config.yaml"))


def train_choices(experiment: ChoiceExperiment, run_dir: Path, progress: Callable[[str], None] = print) -> dict:
    """Train (or resume) the run in ``run_dir`` until ``train.minutes`` of wall clock are spent; returns the last
    checkpoint's bookkeeping (updates, wall_s, env_steps, decisions, episodes)."""
    cfg, train = experiment.algo, experiment.train
    run_dir.mkdir(parents=True, exist_ok=True)
    config_file = run_dir / "config.yaml"
    if config_file.exists():
        written = read_experiment(run_dir)
        if dataclasses.replace(written, train=written.train.replace(minutes=train.minutes)) != experiment:
            raise ConfigError(f"{run_dir} holds a run of another config: resume it with its own (train.minutes may "
                              "grow), or use a new dir")
    else:
        config_file.write_text(yaml.safe_dump(experiment.to_dict(), sort_keys=False))
    torch.set_num_threads(train.torch_threads)
    net = make_net(len(experiment.choices.speeds_mps), cfg, train.seed, experiment.env)
    optimizer = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    generator = torch.Generator().manual_seed(train.seed)
    seeds = np.random.default_rng(train.seed)
    book = {"updates": 0, "wall_s": 0.0, "env_steps": 0, "decisions": 0, "episodes": 0}
    checkpoint = run_dir / "latest.pt"
    if checkpoint.exists():
        state = torch.load(checkpoint, weights_only=True)
        net.load_state_dict(state["net"])
        optimizer.load_state_dict(state["optimizer"])
        generator.set_state(state["generator"])
        seeds.bit_generator.state = state["seeds"]
        book = state["book"]
        progress(f"resuming {run_dir} at update {book['updates']} ({book['wall_s'] / 60:.1f} min trained)")
    sizes = _env_sizes(experiment)
    envs = [experiment.make_env(sizes[i % len(sizes)]) for i in range(cfg.episodes_per_update)]
    validation = range(VALIDATION_SEED, VALIDATION_SEED + train.eval_episodes)
    curve = run_dir / "curve.csv"
    fields = CURVE_FIELDS + MISSION_FIELDS * experiment.env.batteries
    if not curve.exists():
        with curve.open("w", newline="") as fh:
            csv.writer(fh).writerow(fields)
    start = time.perf_counter() - book["wall_s"]
    while book["wall_s"] < train.minutes * 60:
        rollout = collect(net, envs, seeds.integers(0, 2**31, size=len(envs)).tolist(), cfg, generator)
        stats = update(net, optimizer, rollout.batch, cfg, generator)
        book["updates"] += 1
        book["env_steps"] += rollout.env_steps
        book["decisions"] += rollout.decisions
        book["episodes"] += len(envs)
        book["wall_s"] = time.perf_counter() - start
        done = book["wall_s"] >= train.minutes * 60
        if book["updates"] % train.eval_every == 0 or done:
            val = evaluate_policy(net, experiment.make_env, validation)
            row = {**{k: book[k] for k in ("updates", "wall_s", "env_steps", "decisions", "episodes")},
                   "val_data_mbit": _mean(val, "data_collected_mbit"), "val_return": _mean(val, "return"),
                   "val_energy_per_mbit_j": _mean(val, "energy_per_mbit_j"),
                   "val_near_collisions": _mean(val, "near_collisions"),
                   "train_data_mbit": _mean(rollout.summaries, "data_collected_mbit"), "entropy": stats["entropy"]}
            lost = ""
            if experiment.env.batteries:
                row |= {"val_uavs_lost": _mean(val, "uavs_lost"), "train_uavs_lost": _mean(rollout.summaries, "uavs_lost"),
                        "val_mean_age_s": _mean(val, "mean_age_s") if experiment.env.ages else float("nan")}
                lost = f", UAVs lost {row['val_uavs_lost']:.2f} (training {row['train_uavs_lost']:.2f})"
            with curve.open("a", newline="") as fh:
                csv.writer(fh).writerow([row["updates" if k == "update" else k] for k in fields])
            progress(f"{run_dir.name}: update {book['updates']}, {book['wall_s'] / 60:.1f} min, validation "
                     f"{row['val_data_mbit']:.0f} Mbit, return {row['val_return']:.0f}, entropy {stats['entropy']:.2f}"
                     + lost)
        _save(checkpoint, {"net": net.state_dict(), "optimizer": optimizer.state_dict(),
                           "generator": generator.get_state(), "seeds": seeds.bit_generator.state, "book": book})
    return book


def _mean(summaries: list[dict], key: str) -> float:
    values = [s[key] for s in summaries if s[key] == s[key]]
    return float(np.mean(values)) if values else float("nan")


def _save(path: Path, state: dict) -> None:
    """Write atomically: an interrupted run keeps its previous checkpoint."""
    tmp = path.with_suffix(".tmp")
    torch.save(state, tmp)
    tmp.replace(path)


def read_curve(run_dir: Path) -> list[dict[str, float]]:
    """``curve.csv`` as rows of floats."""
    with (run_dir / "curve.csv").open() as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m marl_uav.experiment.choice_train CONFIG RUN_DIR [--set section.key=value ...]``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m marl_uav.experiment.choice_train", description=main.__doc__)
    parser.add_argument("config", help="a YAML file or a preset's name (configs/association.yaml)")
    parser.add_argument("run_dir", type=Path, help="where the run's config, curve and checkpoint go (resumed if there)")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="SECTION.KEY=VALUE")
    args = parser.parse_args(argv)
    try:
        experiment = load_choice_experiment(args.config, args.sets)
        train_choices(experiment, args.run_dir)
    except ConfigError as exc:
        print(f"error: {exc}")
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
