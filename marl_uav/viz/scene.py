"""What the views draw: a snapshot of an episode, handed over by the env as plain data.

Both the env's ``rgb_array`` frame (:mod:`marl_uav.viz.raster`) and the Rerun logger
(:mod:`marl_uav.viz.rerun_logger`) draw a :class:`Scene` that the env makes (``env.scene()``), so the two
pictures agree, neither computes any physics, and nothing in viz imports the env: positions, buffers,
targets, hovers and running totals are the env's own numbers. The colours of the lambda classes and of the
UAVs are defined here, once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

#: RGB of the lambda classes, slowest to fastest (a colour-blind-safe sequential ramp).
RATE_CLASS_COLORS = np.array(
    [[68, 119, 170], [102, 204, 238], [204, 187, 68], [238, 102, 119], [170, 51, 119], [34, 136, 51]], np.uint8
)
#: RGB of a device whose rate is none of the config's classes (set through ``reset`` options).
OTHER_RATE_COLOR = np.array([150, 150, 150], np.uint8)
#: RGB of UAV i is UAV_COLORS[i % len(UAV_COLORS)].
UAV_COLORS = np.array(
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75],
     [227, 119, 194], [127, 127, 127], [188, 189, 34], [23, 190, 207]], np.uint8
)
#: RGB of the marks of a full buffer.
FULL_COLOR = np.array([220, 20, 20], np.uint8)
#: RGB of a charging base, and of a lost UAV.
BASE_COLOR = np.array([120, 120, 120], np.uint8)
LOST_COLOR = np.array([40, 40, 40], np.uint8)


def uav_colors(num_uavs: int) -> NDArray[np.uint8]:
    """(N, 3) RGB colour of each UAV."""
    return UAV_COLORS[np.arange(num_uavs) % len(UAV_COLORS)]


def rate_class_colors(rate_class: NDArray[np.int64]) -> NDArray[np.uint8]:
    """(J, 3) RGB of each device's lambda class (grey where ``rate_class`` is -1)."""
    colors = RATE_CLASS_COLORS[np.clip(rate_class, 0, None) % len(RATE_CLASS_COLORS)]
    colors[rate_class < 0] = OTHER_RATE_COLOR
    return colors


class StartedHover(Protocol):
    """A hover that started on the last step, as the env records it (:class:`marl_uav.envs.HoverStart`)."""

    device: int
    rate_bps: float
    duration_s: float
    charged: NDArray[np.int64]
    channel: int


@dataclass(frozen=True)
class Scene:
    """One moment of an episode, in metres, seconds and fractions (no pixels, no viewer)."""

    area_m: tuple[float, float]
    mission_time_s: float
    device_xy_m: NDArray[np.float64]  # (J, 2)
    buffer_fill: NDArray[np.float64]  # (J,) L_j / L_max in [0, 1]
    rate_class: NDArray[np.int64]  # (J,) index into the config's arrival_rates_pps, -1 if none
    mobile: NDArray[np.bool_]  # (J,)
    uav_xy_m: NDArray[np.float64]  # (N, 2)
    altitude_m: NDArray[np.float64]  # (N,)
    target: NDArray[np.int64]  # (N,) target device of each UAV
    busy: NDArray[np.bool_]  # (N,) hovering
    hover_end_s: NDArray[np.float64]  # (N,) when each busy UAV's upload ends (stale for free UAVs)
    channel: NDArray[np.int64]  # (N,) channel of each UAV's current (or last) uplink
    started_hovers: Mapping[str, StartedHover]  # the hovers that started on the last step, by agent
    #: Each UAV's running totals of the episode (:data:`marl_uav.metrics.PER_UAV_FIELDS`), (N,) each.
    uav_totals: Mapping[str, NDArray[np.float64]]
    overflow: float  # the sum over slots so far of the devices with a full buffer
    ended: bool  # the episode has ended (every agent truncated)
    dc_radius_m: float
    eh_radius_m: float
    #: ('learned' association) the devices each UAV observed as candidates (N, K), nearest first, and the scores
    #: it last gave them; None otherwise.
    candidates: NDArray[np.int64] | None = None
    candidate_scores: NDArray[np.float64] | None = None
    #: (batteries) the charging bases (B, 2), each UAV's battery level as a fraction (N,), whether it is landed on
    #: a base or lost (N,), and the radius a UAV lands within; None otherwise.
    bases_m: NDArray[np.float64] | None = None
    battery_fraction: NDArray[np.float64] | None = None
    landed: NDArray[np.bool_] | None = None
    lost: NDArray[np.bool_] | None = None
    base_radius_m: float = 0.0
    #: (ages) each device's age of information now (J,), in s; None otherwise.
    device_age_s: NDArray[np.float64] | None = None

    @property
    def full(self) -> NDArray[np.bool_]:
        """(J,) devices whose buffer is full (they lose packets)."""
        return self.buffer_fill >= 1.0

    @property
    def target_xy_m(self) -> NDArray[np.float64]:
        """(N, 2) position of each UAV's target; a UAV without one (grounded, target -1) its own."""
        return np.where(self.target[:, None] >= 0, self.device_xy_m[self.target], self.uav_xy_m)


def rate_classes(rates_pps: NDArray[np.float64], classes_pps: tuple[float, ...]) -> NDArray[np.int64]:
    """Index of each rate among the sorted distinct ``classes_pps``; -1 for a rate outside them."""
    levels = np.unique(np.asarray(classes_pps, dtype=np.float64))
    index = np.clip(np.searchsorted(levels, rates_pps), 0, len(levels) - 1)
    return np.where(np.isclose(levels[index], rates_pps), index, -1).astype(np.int64)
