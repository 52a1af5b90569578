"""The map of a :class:`~marl_uav.viz.scene.Scene` drawn into an RGB ``uint8`` array, numpy only.

This is the env's ``render_mode="rgb_array"`` frame, for Gymnasium's and PettingZoo's video
tools. The picture matches the Rerun map view: the area's border; devices coloured by lambda class
and sized by buffer fill (squares for mobile devices, a red ring for a full buffer); per UAV its
D_eh ring (light), D_dc ring, a line to its target and a dot (with a black ring while it hovers).
The origin is at the top left and y grows downwards, as in Rerun's 2D views (which cannot flip y),
so the frame and the Rerun map are the same picture.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from marl_uav.viz.scene import BASE_COLOR, FULL_COLOR, LOST_COLOR, Scene, rate_class_colors, uav_colors

MARGIN_PX = 8
BACKGROUND = np.array([255, 255, 255], np.uint8)
BORDER = np.array([60, 60, 60], np.uint8)
BLACK = np.array([0, 0, 0], np.uint8)
UAV_RADIUS_PX = 5
HOVER_RING_PX = 8


def pixels_per_m(area_m: tuple[float, float], size_px: int) -> float:
    """The frame's scale: the area's longer side spans ``size_px`` less the margins."""
    return (size_px - 2 * MARGIN_PX) / max(area_m)


def frame_shape(area_m: tuple[float, float], size_px: int) -> tuple[int, int]:
    """(height, width) in pixels of a frame whose longer side is ``size_px``."""
    width_m, height_m = area_m
    scale = pixels_per_m(area_m, size_px)
    return round(height_m * scale) + 2 * MARGIN_PX, round(width_m * scale) + 2 * MARGIN_PX


def world_to_pixel(xy_m: NDArray[np.float64], area_m: tuple[float, float], size_px: int) -> NDArray[np.float64]:
    """(..., 2) positions in metres -> (..., 2) (column, row) pixel coordinates, y = 0 on the top row."""
    return MARGIN_PX + np.asarray(xy_m, dtype=np.float64) * pixels_per_m(area_m, size_px)


def draw_frame(scene: Scene, size_px: int = 512) -> NDArray[np.uint8]:
    """The map of ``scene`` as an (H, W, 3) uint8 image whose longer side is ``size_px``."""
    if size_px < 4 * MARGIN_PX:
        raise ValueError(f"size_px={size_px}: a frame needs at least {4 * MARGIN_PX} pixels")
    height_px, width_px = frame_shape(scene.area_m, size_px)
    img = np.empty((height_px, width_px, 3), np.uint8)
    img[:] = BACKGROUND
    scale = pixels_per_m(scene.area_m, size_px)
    (x0, y0), (x1, y1) = world_to_pixel(np.array([[0.0, 0.0], scene.area_m]), scene.area_m, size_px).round().astype(int)
    img[y0 : y1 + 1, [x0, x1]] = BORDER
    img[[y0, y1], x0 : x1 + 1] = BORDER

    if scene.bases_m is not None:  # the charging bases: grey squares of the landing radius
        for cx, cy in world_to_pixel(scene.bases_m, scene.area_m, size_px):
            _square(img, cx, cy, max(scene.base_radius_m * scale, 3.0), BASE_COLOR)

    uav_px = world_to_pixel(scene.uav_xy_m, scene.area_m, size_px)
    target_px = world_to_pixel(scene.target_xy_m, scene.area_m, size_px)
    colors = uav_colors(len(uav_px))
    for (cx, cy), (tx, ty), color in zip(uav_px, target_px, colors):
        light = (color.astype(np.int32) + 2 * BACKGROUND) // 3
        _ring(img, cx, cy, scene.eh_radius_m * scale, light.astype(np.uint8))
        _ring(img, cx, cy, scene.dc_radius_m * scale, color)
        _segment(img, cx, cy, tx, ty, color)

    device_px = world_to_pixel(scene.device_xy_m, scene.area_m, size_px)
    radii = 2.0 + 3.0 * np.clip(scene.buffer_fill, 0.0, 1.0)
    for (cx, cy), r, color, mobile, full in zip(
        device_px, radii, rate_class_colors(scene.rate_class), scene.mobile, scene.full
    ):
        if full:
            _ring(img, cx, cy, r + 2.0, FULL_COLOR, width=1.5)
        (_square if mobile else _disc)(img, cx, cy, r, color)

    lost = scene.lost if scene.lost is not None else np.zeros(len(uav_px), dtype=bool)
    for (cx, cy), color, busy, down in zip(uav_px, colors, scene.busy, lost):
        if busy and not down:
            _ring(img, cx, cy, HOVER_RING_PX, BLACK, width=1.5)
        _disc(img, cx, cy, UAV_RADIUS_PX + 1, BLACK)
        _disc(img, cx, cy, UAV_RADIUS_PX, LOST_COLOR if down else color)
    return img


def _window(img: NDArray[np.uint8], cx: float, cy: float, reach: float):
    """Row and column index grids of the pixels within ``reach`` of (cx, cy), clipped to the image."""
    r0, r1 = max(int(math.floor(cy - reach)), 0), min(int(math.ceil(cy + reach)) + 1, img.shape[0])
    c0, c1 = max(int(math.floor(cx - reach)), 0), min(int(math.ceil(cx + reach)) + 1, img.shape[1])
    rows, cols = np.ogrid[r0:r1, c0:c1]
    return (slice(r0, r1), slice(c0, c1)), rows - cy, cols - cx


def _disc(img: NDArray[np.uint8], cx: float, cy: float, r: float, color: NDArray[np.uint8]) -> None:
    box, dy, dx = _window(img, cx, cy, r)
    img[box][dx * dx + dy * dy <= r * r] = color


def _ring(img: NDArray[np.uint8], cx: float, cy: float, r: float, color: NDArray[np.uint8], width: float = 1.0) -> None:
    box, dy, dx = _window(img, cx, cy, r + width)
    distance = np.sqrt(dx * dx + dy * dy)
    img[box][np.abs(distance - r) <= width / 2] = color


def _square(img: NDArray[np.uint8], cx: float, cy: float, half: float, color: NDArray[np.uint8]) -> None:
    box, dy, dx = _window(img, cx, cy, half)
    img[box][(np.abs(dx) <= half) & (np.abs(dy) <= half)] = color


def _segment(img: NDArray[np.uint8], x0: float, y0: float, x1: float, y1: float, color: NDArray[np.uint8]) -> None:
    steps = int(math.ceil(max(abs(x1 - x0), abs(y1 - y0)))) + 1
    cols = np.linspace(x0, x1, steps).round().astype(int)
    rows = np.linspace(y0, y1, steps).round().astype(int)
    inside = (rows >= 0) & (rows < img.shape[0]) & (cols >= 0) & (cols < img.shape[1])
    img[rows[inside], cols[inside]] = color
