"""Environments: the N-UAV PettingZoo ParallelEnv."""

from marl_uav.envs.uav_network import REJECTED_MOVES_SCALE, UAVNetworkEnv

__all__ = ["REJECTED_MOVES_SCALE", "UAVNetworkEnv"]
