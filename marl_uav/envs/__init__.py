"""Environments: the N-UAV PettingZoo ParallelEnv, and PettingZoo's ``parallel_env`` / ``env`` constructors."""

from marl_uav.envs.layouts import (
    action_bounds, action_layout, candidate_features, observation_layout, position_m, target_offset_m,
)
from marl_uav.envs.uav_network import REJECTED_MOVES_SCALE, HoverStart, UAVNetworkEnv, env, parallel_env

__all__ = ["REJECTED_MOVES_SCALE", "HoverStart", "UAVNetworkEnv", "action_bounds", "action_layout",
           "candidate_features", "env",
           "observation_layout", "parallel_env", "position_m", "target_offset_m"]
