"""Where each part of an action and of an observation sits, and the one place that reads them back.

The env builds its spaces from these layouts, and every client (the baselines, the learners' moves, the
evaluation's flight recorder, the studies) reads an observation's target offset or position through
:func:`target_offset_m` and :func:`position_m`, never by its entries' numbers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from marl_uav.config import EnvConfig

#: The first entries of every observation: the target's offset (dx / X, dy / Y), then the UAV's position (x / X,
#: y / Y), both as fractions of the area's width X and height Y.
TARGET_OFFSET, POSITION = slice(0, 2), slice(2, 4)
#: What each 'learned'-association candidate's five features are (:func:`candidate_features`).
CANDIDATE_FIELDS = ("dx", "dy", "fill", "rate", "targeted")


def _stack(parts: list[tuple[str, int]]) -> dict[str, slice]:
    layout, end = {}, 0
    for name, size in parts:
        if size:
            layout[name] = slice(end, end + size)
            end += size
    return layout


def action_layout(config: EnvConfig) -> dict[str, slice]:
    """Where each part of an action sits: ``speed``, ``yaw``, then ``climb`` (3-D), ``targets`` (K candidate
    scores, 'learned' association) and ``channels`` (C channel scores, 'learned' channel choice), each only with
    its option."""
    return _stack([("speed", 1), ("yaw", 1), ("climb", int(config.flight == "3d")),
                   ("targets", config.candidates_k * (config.association == "learned")),
                   ("channels", config.num_channels * (config.channel_choice == "learned"))])


def action_bounds(config: EnvConfig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The action box: the speed fraction in [0, 1], every other part in [-1, 1]."""
    dim = max(part.stop for part in action_layout(config).values())
    return np.array([0.0] + [-1.0] * (dim - 1)), np.ones(dim)


def observation_layout(config: EnvConfig) -> dict[str, slice]:
    """Where each part of an observation sits: ``own`` (6 floats, 7 in 3-D), ``others`` (2 or 3 per other UAV),
    ``candidates`` (5 per candidate) and ``channel_load`` (C), each only where it applies."""
    flight_3d = config.flight == "3d"
    return _stack([("own", 7 if flight_3d else 6), ("others", (3 if flight_3d else 2) * (config.num_uavs - 1)),
                   ("candidates", 5 * config.candidates_k * (config.association == "learned")),
                   ("channel_load", config.num_channels * (config.channel_choice == "learned"))])


def target_offset_m(obs: NDArray, area_m: tuple[float, float]) -> NDArray:
    """(..., 2) each observation's offset (dx, dy) in metres from the UAV to its target; ``area_m`` = (X, Y).
    In the observations' own precision (float32 as the env hands them out; pass them as float64 for double)."""
    return np.stack([obs[..., 0] * area_m[0], obs[..., 1] * area_m[1]], axis=-1)


def candidate_features(obs: NDArray, config: EnvConfig) -> NDArray:
    """(..., K, 5) 'learned' association: each candidate's features, nearest first, in the order of
    :data:`CANDIDATE_FIELDS` (offsets as fractions of the area, buffer fill and rate as fractions of their
    maxima, 1 where another UAV targets it)."""
    part = obs[..., observation_layout(config)["candidates"]]
    return part.reshape(*obs.shape[:-1], config.candidates_k, len(CANDIDATE_FIELDS))


def position_m(obs: NDArray, area_m: tuple[float, float]) -> NDArray:
    """(..., 2) each observation's UAV position (x, y) in metres; ``area_m`` = (X, Y); in the observations' own
    precision, as :func:`target_offset_m`."""
    return np.stack([obs[..., 2] * area_m[0], obs[..., 3] * area_m[1]], axis=-1)
