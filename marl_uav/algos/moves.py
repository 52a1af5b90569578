"""How a learner's commanded moves become the env's actions, and what its replay keeps of them.

Pure numpy over the UAVs' observations (the target's offset dx / X, dy / Y in entries 0 and 1, the
position x / X, y / Y in 2 and 3) and actions (speed fraction of V_max, yaw fraction of pi): the
target frame (``yaw_encoding: target``), the speed caps of ``stop_at_target`` and ``fit_slots``, and
``stay_in_area``'s projection onto the area. :class:`~marl_uav.algos.base.Learner` applies them in
``shape`` and undoes what it must in ``store``.
"""

from __future__ import annotations

import numpy as np

from marl_uav.envs.layouts import position_m, target_offset_m


def aim_at_chosen(obs: np.ndarray, scores: np.ndarray, candidates: slice) -> np.ndarray:
    """Observations whose target offset (entries 0 and 1) is that of the candidate each UAV's ``scores`` choose.

    Under association 'learned' the env takes a free UAV's target from its action's scores on the step it acts,
    before the move, while the observation's offset is to the target chosen on the step before; the moves are
    shaped towards the new one. The choice is the env's: the highest of the scores clipped to [-1, 1], the first
    (the nearer candidate) on a tie. ``candidates`` is where the observation holds the candidates' features (the
    env's ``observation_layout``), as many each, dx / X and dy / Y first, nearest first. (The env passes over a
    candidate another UAV has taken; this does not know of that.)"""
    scores = np.clip(scores, -1.0, 1.0)
    k = scores.shape[-1]
    features = obs[..., candidates]
    features = features.reshape(*obs.shape[:-1], k, features.shape[-1] // k)
    chosen = np.argmax(scores, axis=-1)[..., None, None]
    aimed = np.array(obs, copy=True)
    aimed[..., :2] = np.take_along_axis(features[..., :2], chosen, axis=-2)[..., 0, :]
    return aimed


def target_bearing(obs: np.ndarray, target_scale: tuple[float, float]) -> np.ndarray:
    """Bearing of each UAV's target as a fraction of pi, read from the observations' first two entries
    (dx / X, dy / Y, with ``target_scale`` = (X, Y) in metres); 0 at the target itself (atan2(0, 0))."""
    offset = target_offset_m(obs, target_scale)
    return np.arctan2(offset[..., 1], offset[..., 0]) / np.pi


def target_distance_m(obs: np.ndarray, target_scale: tuple[float, float]) -> np.ndarray:
    """Each UAV's horizontal distance to its target, from the observations' first two entries."""
    offset = target_offset_m(obs, target_scale)
    return np.hypot(offset[..., 0], offset[..., 1])


def target_reach(obs: np.ndarray, target_scale: tuple[float, float], slot_reach_m: float) -> np.ndarray:
    """The speed fraction (of V_max) that reaches each UAV's target in one slot: its distance / (V_max slot_s)."""
    return target_distance_m(obs, target_scale) / slot_reach_m


#: How far inside the D_dc disc a slot-fitted leg ends, so that the observation's float32 offset cannot leave it
#: just outside (and cost the leg one more slot).
DISC_MARGIN_M = 0.5


def disc_legs(obs: np.ndarray, target_scale: tuple[float, float], slot_reach_m: float,
              dc_radius_m: float) -> np.ndarray:
    """Each UAV's way to its target's D_dc disc (``DISC_MARGIN_M`` inside its edge), l, in units of one slot's
    reach at full speed R = V_max slot_s: l / R, so that a speed fraction v takes ceil(l / (R v)) whole slots
    to it; 0 or less inside the disc."""
    return (target_distance_m(obs, target_scale) - dc_radius_m + DISC_MARGIN_M) / slot_reach_m


def fit_to_slots(speed: np.ndarray, obs: np.ndarray, target_scale: tuple[float, float], slot_reach_m: float,
                 dc_radius_m: float) -> np.ndarray:
    """Each speed fraction lowered to the least that reaches the target's D_dc disc (``DISC_MARGIN_M`` inside its
    edge) in as many whole slots as the speed itself would: k = ceil(l / (v R)) slots for the l metres to the
    disc at R = V_max slot_s metres a slot per unit fraction v, flown at l / (k R). The UAV arrives on the same
    slot as at the commanded speed, flying slower (on less power) and stopping inside the disc's edge instead
    of over the device. Never above ``speed``; a UAV already within ``DISC_MARGIN_M`` of the disc flies at most the
    target's distance (the cap of :func:`target_reach`)."""
    legs = disc_legs(obs, target_scale, slot_reach_m, dc_radius_m)
    fitted = np.minimum(speed, target_reach(obs, target_scale, slot_reach_m))
    ahead = (legs > 0) & (speed > 0)
    fitted[ahead] = legs[ahead] / np.ceil(legs[ahead] / speed[ahead])
    return fitted


def slot_range_middle(speed: np.ndarray, obs: np.ndarray, target_scale: tuple[float, float], slot_reach_m: float,
                      dc_radius_m: float) -> np.ndarray:
    """Each slot-fitted speed (:func:`fit_to_slots`'s l / (k R)) replaced by the middle of the commanded speeds
    that fly it, [l / (k R), l / ((k - 1) R)) up to V_max (the fraction 1); other speeds unchanged. What the
    replay keeps under ``fit_slots``: an actor that learned to command the fitted speed itself would sit on
    the lower edge of its range, where a command a hair lower costs the leg one more slot."""
    legs = np.maximum(disc_legs(obs, target_scale, slot_reach_m, dc_radius_m), 0.0)
    speed = np.asarray(speed, dtype=np.float64)
    slots = np.round(np.divide(legs, speed, out=np.zeros_like(speed), where=speed > 0))
    fitted = (slots >= 1) & np.isclose(speed * slots, legs, rtol=1e-6, atol=0.0)
    low = np.divide(legs, slots, out=np.zeros_like(speed), where=fitted)
    high = np.minimum(np.divide(legs, slots - 1, out=np.ones_like(speed), where=fitted & (slots > 1)), 1.0)
    return np.where(fitted, (low + high) / 2, speed)


#: How far inside the area's edge a projected move ends: the observation's float32 position is off by up to
#: ~1e-5 m (400 m x 6e-8), and a move that the learner ends on the edge itself could end outside in the env.
AREA_MARGIN_M = 0.01


def project_into_area(obs: np.ndarray, actions: np.ndarray, area_m: tuple[float, float],
                      slot_reach_m: float) -> np.ndarray:
    """Each UAV's move (``actions`` (..., A): speed fraction, world-frame yaw fraction) with its end point
    projected onto the area (``area_m`` = (X, Y), less ``AREA_MARGIN_M`` each side), from its position in the
    observations' entries 2 and 3 (x / X, y / Y): a move that would leave slides along the edge instead, one that
    stays is unchanged. Returns the speed and yaw of the projected move, which the env never rejects."""
    width, height = area_m
    start = position_m(obs, area_m)
    x0, y0 = start[..., 0], start[..., 1]
    step_m = actions[..., 0] * slot_reach_m
    yaw = actions[..., 1] * np.pi
    x_end, y_end = x0 + step_m * np.cos(yaw), y0 + step_m * np.sin(yaw)
    margin = AREA_MARGIN_M
    x, y = np.clip(x_end, margin, width - margin), np.clip(y_end, margin, height - margin)
    projected = np.array(actions, dtype=np.float64)
    out = (x != x_end) | (y != y_end)  # the moves that would end within the margin of the edge or beyond
    dx, dy = x[out] - x0[out], y[out] - y0[out]
    moved = np.hypot(dx, dy)
    projected[out, 0] = np.clip(moved / slot_reach_m, 0.0, 1.0)
    projected[out, 1] = np.where(moved > 0, np.arctan2(dy, dx) / np.pi, projected[out, 1])
    return projected


def turn_yaw(actions: np.ndarray, by: np.ndarray) -> np.ndarray:
    """``actions`` (..., A) with the yaw fraction (index 1) turned by ``by`` (a fraction of pi), wrapped into
    [-1, 1)."""
    turned = np.array(actions, dtype=np.float64)
    turned[..., 1] = np.remainder(turned[..., 1] + by + 1.0, 2.0) - 1.0
    return turned
