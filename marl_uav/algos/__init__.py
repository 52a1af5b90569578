"""Learners: MODDPG and MADDPG on one DDPG core (with TD3's options)."""

from pettingzoo import ParallelEnv

from marl_uav.algos.base import EnvSpec, Learner, MemoryCheck, Transition
from marl_uav.algos.ddpg import DDPGConfig, DDPGCore
from marl_uav.algos.maddpg import MADDPG
from marl_uav.algos.moddpg import MODDPG

ALGORITHMS: dict[str, type[Learner]] = {"moddpg": MODDPG, "maddpg": MADDPG}


def make_learner(name: str, env: ParallelEnv, config: DDPGConfig, seed: int,
                 check_memory: MemoryCheck | None = None) -> Learner:
    """The learner ``name`` ('moddpg' or 'maddpg') for ``env``'s agents and spaces; ``check_memory`` may refuse it
    from its memory estimate before most of it is built (:meth:`Learner.memory_bytes`)."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; choose from {sorted(ALGORITHMS)}")
    return ALGORITHMS[name](EnvSpec.of(env), config, seed, check_memory)


__all__ = ["ALGORITHMS", "DDPGConfig", "DDPGCore", "EnvSpec", "Learner", "MADDPG", "MemoryCheck", "MODDPG", "Transition", "make_learner"]
