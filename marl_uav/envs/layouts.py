"""Where each part of an action and of an observation sits, and the one place that reads them back.

The env builds its spaces from these layouts, and every client (the baselines, the learners' moves, the
evaluation's flight recorder, the studies) reads an observation's target offset or position through
:func:`target_offset_m` and :func:`position_m`, never by its entries' numbers.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from marl_uav.config import EnvConfig

#: N_f is divided by this in observations and the state (the paper's normaliser).
REJECTED_MOVES_SCALE = 400.0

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
    ``candidates`` (5 per candidate), ``channel_load`` (C) and ``battery`` (the level's fraction and the offset to
    the nearest base, as fractions of (X, Y)), each only where it applies."""
    flight_3d = config.flight == "3d"
    return _stack([("own", 7 if flight_3d else 6), ("others", (3 if flight_3d else 2) * (config.num_uavs - 1)),
                   ("candidates", 5 * config.candidates_k * (config.association == "learned")),
                   ("channel_load", config.num_channels * (config.channel_choice == "learned")),
                   ("battery", 3 * config.batteries)])


def observation_bounds(config: EnvConfig) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The observation box: offsets and relative positions in [-1, 1], the own position, N_d / J, the height,
    the candidates' fill, rate and targeted flag and the channel loads in [0, 1], N_f / 400 up to its most."""
    layout = observation_layout(config)
    dim = max(part.stop for part in layout.values())
    low, high = np.full(dim, -1.0, dtype=np.float32), np.ones(dim, dtype=np.float32)
    low[2:6] = 0.0
    high[4] = _most_rejected(config)
    if config.flight == "3d":
        low[6] = 0.0
    if "candidates" in layout:  # [dx/X, dy/Y, L/L_max, lambda/lambda_max, targeted]: the last three in [0, 1]
        block = layout["candidates"]
        low[block][np.arange(block.stop - block.start) % len(CANDIDATE_FIELDS) >= 2] = 0.0
    if "channel_load" in layout:
        low[layout["channel_load"]] = 0.0
    if "battery" in layout:
        low[layout["battery"].start] = 0.0
    return low, high


def state_bounds(config: EnvConfig) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The global state's box: for each UAV [x/X, y/Y, target_x/X, target_y/Y, busy, N_f/400] (and h / h_max in
    3-D, and with batteries the battery part of the observations), then N_d / J, every device's L_j / L_max and
    min(t / T, 1)."""
    per_uav_high = [1, 1, 1, 1, 1, _most_rejected(config)] + [1] * (config.flight == "3d") + [1, 1, 1] * config.batteries
    per_uav_low = [0] * (len(per_uav_high) - 2) + [-1, -1] if config.batteries else [0] * len(per_uav_high)
    n, j = config.num_uavs, config.num_devices
    return (np.array(per_uav_low * n + [0] * (j + 2), np.float32),
            np.array(per_uav_high * n + [1] * (j + 2), np.float32))


def _most_rejected(config: EnvConfig) -> float:
    """The largest N_f / 400: every slot of the mission a rejected move."""
    return math.ceil(config.mission_s / config.slot_s) / REJECTED_MOVES_SCALE


def target_offset_m(obs: NDArray, area_m: tuple[float, float]) -> NDArray:
    """(..., 2) each observation's offset (dx, dy) in metres from the UAV to its target; ``area_m`` = (X, Y).
    In the observations' own precision (float32 as the env hands them out; pass them as float64 for double)."""
    return obs[..., TARGET_OFFSET] * np.asarray(area_m, dtype=obs.dtype)


def candidate_features(obs: NDArray, config: EnvConfig) -> NDArray:
    """(..., K, 5) 'learned' association: each candidate's features, nearest first, in the order of
    :data:`CANDIDATE_FIELDS` (offsets as fractions of the area, buffer fill and rate as fractions of their
    maxima, 1 where another UAV targets it)."""
    part = obs[..., observation_layout(config)["candidates"]]
    return part.reshape(*obs.shape[:-1], config.candidates_k, len(CANDIDATE_FIELDS))


def position_m(obs: NDArray, area_m: tuple[float, float]) -> NDArray:
    """(..., 2) each observation's UAV position (x, y) in metres; ``area_m`` = (X, Y); in the observations' own
    precision, as :func:`target_offset_m`."""
    return obs[..., POSITION] * np.asarray(area_m, dtype=obs.dtype)
