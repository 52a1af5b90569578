"""Environments: the N-UAV PettingZoo ParallelEnv, and PettingZoo's ``parallel_env`` / ``env`` constructors.

The env (uav_network.py) keeps the API, the spaces, reset and step; each subsystem beside it has a module of its
own: layouts.py (where each part of an action and an observation sits), targets.py (the association's target
rules), uplinks.py (co-channel uplinks over a hover), mo_gymnasium.py (the MO-Gymnasium adapter); wrappers.py holds
the moves (:class:`Moves`), the wrapper that decides what an action means for every client; rewards.py the
objectives; choices.py the wrapper in which each UAV chooses its next device (:class:`Choices`); batched.py runs B
missions at once (:class:`BatchedUAVNetwork`).
"""

from marl_uav.envs.layouts import (
    REJECTED_MOVES_SCALE, action_bounds, action_layout, candidate_features, observation_bounds, observation_layout,
    position_m, state_bounds, target_offset_m,
)
from marl_uav.envs.uav_network import HoverStart, UAVNetworkEnv, env, parallel_env
from marl_uav.envs.batched import BatchedUAVNetwork
from marl_uav.envs.wrappers import Moves, MovesConfig
from marl_uav.envs.choices import Choices, ChoicesConfig

__all__ = ["REJECTED_MOVES_SCALE", "BatchedUAVNetwork", "Choices", "ChoicesConfig", "HoverStart", "Moves", "MovesConfig", "UAVNetworkEnv", "action_bounds", "action_layout",
           "candidate_features", "env", "observation_bounds", "observation_layout", "parallel_env", "position_m",
           "state_bounds", "target_offset_m"]
