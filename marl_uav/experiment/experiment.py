"""An experiment: the env, learner and run configs of one training run, and how YAML and ``--set`` make one.

A YAML file holds up to four sections, each validated into its frozen dataclass once, at load time:
``env`` (:class:`~marl_uav.config.EnvConfig`), ``moves`` (:class:`~marl_uav.envs.wrappers.MovesConfig`: what
an action means, the env wrapper every client of the run's env goes through), ``algo``
(:class:`~marl_uav.algos.DDPGConfig`) and ``train`` (:class:`TrainConfig`). ``extends: other.yaml`` merges a
base file underneath. Configs written before the moves were the env's (``algo.yaw_encoding: target``,
``algo.fit_slots`` and the like, in old run directories) load into the same experiment (:func:`moved_to_moves`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

from marl_uav.algos import DDPGConfig
from marl_uav.config import (
    ConfigError, EnvConfig, Validated, field_names, from_mapping, param, parse_value, read_sections, to_plain,
)
from marl_uav.envs import UAVNetworkEnv
from marl_uav.envs.wrappers import Moves, MovesConfig


@dataclass(frozen=True)
class TrainConfig(Validated):
    """How a run is driven (the learner's hyperparameters are in DDPGConfig)."""

    algo: Literal["auto", "moddpg", "maddpg"] = param("auto", "", "'auto': MODDPG for one UAV, MADDPG for more")
    episodes: int = param(1600, "", "episodes to train (the paper's 1600)")
    seed: int = param(0, "", "seed of the run: episode seeds and the learner's generators derive from it")
    checkpoint_every: int = param(1, "episodes", "write checkpoints/latest.pt after this many episodes")
    eval_every: int = param(50, "episodes", "validate the noiseless policy after this many episodes; the best "
                            "goes to checkpoints/best.pt (0 = never)")
    eval_episodes: int = param(20, "", "validation episodes per evaluation (seeds 20000+); 5 picked a policy that "
                               "stalls at the border in 3 episodes of 20 (docs/learning.md)")
    torch_threads: int = param(1, "", "torch.set_num_threads; 2 is 9 to 15 % faster on an idle 2-core machine, "
                               "many times slower beside any other work (docs/learning.md)")
    flush_denormal: bool = param(True, "", "treat float32 denormals as 0: late in training Adam's second moments "
                                 "fall into that range and make each update 2.6x slower (measured)")

    def _rules(self) -> list[tuple[str, bool, str]]:
        rules = [(n, getattr(self, n) >= 1, "must be >= 1") for n in ("episodes", "checkpoint_every", "torch_threads",
                                                                      "eval_episodes")]
        return [*rules, *[(n, getattr(self, n) >= 0, "must be >= 0") for n in ("eval_every", "seed")]]


@dataclass(frozen=True)
class Experiment:
    """The layers of a run, each validated on its own."""

    env: EnvConfig
    moves: MovesConfig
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

    def make_env(self, env: EnvConfig | None = None, **kwargs: Any) -> Moves:
        """The run's env (``env`` or its own config; ``kwargs`` to UAVNetworkEnv) in its moves wrapper: what its
        learner acts on."""
        return Moves(UAVNetworkEnv(env or self.env, **kwargs), self.moves)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        return {"env": to_plain(self.env), "moves": to_plain(self.moves), "algo": to_plain(self.algo),
                "train": to_plain(self.train)}


SECTION_TYPES = {"env": EnvConfig, "moves": MovesConfig, "algo": DDPGConfig, "train": TrainConfig}
#: The algo keys that are the moves' since the moves became an env wrapper (same names in ``moves``).
MOVED_KEYS = ("stop_at_target", "fit_slots", "stay_in_area", "heading_limit_deg")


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
    """Validate the ``env``, ``moves``, ``algo`` and ``train`` mappings into an :class:`Experiment`; errors name
    ``source``."""
    if sections.get("choices"):
        raise ConfigError(f"{source}: a 'choices' section configures the device-choosing learner "
                          "(marl_uav.experiment.choice_train), not a DDPG run")
    sections = moved_to_moves(sections)
    return Experiment(**{name: from_mapping(cls, sections.get(name, {}), source, name, (origins or {}).get(name))
                         for name, cls in SECTION_TYPES.items()})


def moved_to_moves(sections: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Sections of a config written before the moves were the env's, as they are written now: the ``algo`` keys of
    :data:`MOVED_KEYS` in ``moves``, and ``algo.yaw_encoding: target`` (the vector encoding of a yaw measured from
    the target's bearing) as ``algo.yaw_encoding: vector`` with ``moves.frame: target``."""
    out = {name: dict(values) for name, values in sections.items()}
    algo, moves = out.setdefault("algo", {}), out.setdefault("moves", {})
    for key in MOVED_KEYS:
        if key in algo:
            moves.setdefault(key, algo.pop(key))
    if algo.get("yaw_encoding") == "target":
        algo["yaw_encoding"] = "vector"
        moves.setdefault("frame", "target")
    return out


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
