"""Environments: the N-UAV PettingZoo ParallelEnv, and PettingZoo's ``parallel_env`` / ``env`` constructors.

The step runs in the array core (batched.py: :class:`BatchedUAVNetwork`, B missions at once, with the target
rules, the hovers and the objectives; its numba kernels in kernels.py); the PettingZoo env (uav_network.py) is its
one-mission face, with the API, the spaces and the views; torchrl_batched.py is the core as a TorchRL env. Beside
them: layouts.py (where each part of an action and an observation sits), uplinks.py (co-channel uplinks over a
hover), batteries.py and ages.py (each mission's batteries and bases, and its devices' ages), mo_gymnasium.py (the
MO-Gymnasium adapter), wrappers.py (the moves, :class:`Moves` and, over the core's B missions, :class:`BatchedMoves`: what an action means for every client) and
choices.py (the wrapper in which each UAV chooses its next device, :class:`Choices`).
"""

from marl_uav.envs.layouts import (
    REJECTED_MOVES_SCALE, action_bounds, action_layout, candidate_features, observation_bounds, observation_layout,
    position_m, state_bounds, target_offset_m,
)
from marl_uav.envs.batched import BatchedUAVNetwork, HoverStart
from marl_uav.envs.uav_network import UAVNetworkEnv, env, parallel_env
from marl_uav.envs.wrappers import BatchedMoves, Moves, MovesConfig
from marl_uav.envs.choices import Choices, ChoicesConfig

__all__ = ["REJECTED_MOVES_SCALE", "BatchedMoves", "BatchedUAVNetwork", "Choices", "ChoicesConfig", "HoverStart", "Moves", "MovesConfig", "UAVNetworkEnv", "action_bounds", "action_layout",
           "candidate_features", "env", "observation_bounds", "observation_layout", "parallel_env", "position_m",
           "state_bounds", "target_offset_m"]
