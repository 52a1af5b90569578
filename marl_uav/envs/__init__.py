"""Environments: the N-UAV PettingZoo ParallelEnv, and PettingZoo's ``parallel_env`` / ``env`` constructors."""

from marl_uav.envs.uav_network import (
    REJECTED_MOVES_SCALE,
    HoverStart,
    UAVNetworkEnv,
    action_layout,
    env,
    observation_layout,
    parallel_env,
)

__all__ = ["REJECTED_MOVES_SCALE", "HoverStart", "UAVNetworkEnv", "action_layout", "env", "observation_layout",
           "parallel_env"]
