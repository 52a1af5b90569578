"""The array core's numba kernels: the slot (flight, traffic, arrival checks, near collisions, rewards and
observations, fused into one pass over the missions) and the events' (releases, target assignment and the learned
choice, the hovers' links and bookkeeping, the jump, the candidates' features).

They work on the packed state of :class:`~marl_uav.envs.BatchedUAVNetwork` (the column layout below, which the
class names by views) and read the config's constants from one :class:`_Slot`. Pure arithmetic only: the
channel, rate and harvesting formulas stay numpy calls in the class (docs/batched.md says why). Compiled on first
use and cached beside this file. Private to the core: batched.py is their one caller.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import numba
import numpy as np

from marl_uav.envs.layouts import REJECTED_MOVES_SCALE
from marl_uav.metrics import PER_UAV_FIELDS

_EPS_S = 1e-9
_EPS_M = 1e-9
#: Columns of the per-UAV totals (B, N, F): :data:`marl_uav.metrics.PER_UAV_FIELDS` in order.
_F = {name: k for k, name in enumerate(PER_UAV_FIELDS)}
_FLIGHT_S, _FLIGHT_J = _F["flight_time_s"], _F["flight_energy_j"]
_HOVER_S, _HOVER_J = _F["hover_time_s"], _F["hover_energy_j"]
_REJECTED, _CLOSE = _F["rejected_moves"], _F["near_collisions"]
_DATA_BITS, _HARVESTED, _RETURN = _F["data_bits"], _F["harvested_energy_uj"], _F["return"]
_SERVED, _SUM_RATE, _RATE_SUM = _F["served"], _F["sum_rate"], _F["rate_sum_bps"]
_CHARGED, _PACKETS_LOST = _F["charged_devices"], _F["packets_lost"]

_jit = partial(numba.njit, cache=True, nogil=True, error_model="numpy")
#: The per-mission parts of the slot, inlined into the kernels that loop over missions: a call would pass a dozen
#: arrays, each with a reference count to raise and drop, on every mission of every slot.
_inline = partial(_jit, inline="always")

# Columns of the packed per-UAV arrays (B, N, .): the class names each as a view (``self.pos``, ``self.busy``, ...),
# and the kernels take the packed arrays, so that a call passes a few arrays rather than dozens.
_X, _Y, _ALT, _TX, _TY, _X0, _Y0, _END, _CARRY, _POWER, _RATE, _CHARGE, _HRATE, _HDUR = range(14)
_NREJ, _TARGET, _CHANNEL, _DEVICE, _NEAR, _HDEV, _HCHARGED = range(7)
_BUSY, _BUSY0, _GROUNDED, _ARRIVED, _LANDING, _LOST = range(6)
# Columns of the packed per-mission arrays (B, .).
_T, _NEXT_MOVE, _OVERFLOW, _TEAM_RETURN = range(4)
_NFULL, _CYCLES, _PAIRS, _BLOCK_ROW, _STAGE, _OVER = range(6)
#: Where a mission is in a step (``_STAGE``): to be flown; flown (its clock not yet run); its block of arrivals
#: spent; run to the point where its mobile devices step; checked with events left to the step's Python;
#: finished; or reset on this step (it starts on the next).
_TO_FLY, _FLOWN, _TO_REFILL, _TO_MOVE, _EVENTS, _FINISHED, _FRESH = range(7)


class _Slot(NamedTuple):
    """The config's constants the slot kernels read (units as in EnvConfig)."""

    dt: float
    max_speed: float
    width: float
    height: float
    p_hov: float
    three_d: bool
    climb_mps: float
    low_m: float
    high_m: float
    weight_n: float
    segment: bool
    dc_r2: float
    base_r2: float
    dist_coef: float
    rej_coef: float
    safety2: float
    collision_coef: float
    capacity: float
    interval_s: float
    mission_s: float
    max_cycles: int  # 0: none
    overflow_coef: float
    team_reward: bool
    data: bool
    w0: float
    w1: float
    w2: float
    w3: float
    num_devices: int
    channel_load: bool
    load_at: int
    num_channels: int
    co_channel: bool  # uplinks in progress advance in the step's Python between the flight and the traffic
    ages: bool  # ages stamp an empty buffer's first packet there too
    batteries: bool  # a battery empty at the slot's end is an event (the UAV is lost)
    capacity_j: float
    finishable: bool  # a mission without events may be paid and observed in the kernel


@_jit
def _clip_actions(joint, low, high, out):
    """``joint`` (B, N, A) clipped to the box [low, high] (A,) into ``out``, as ``np.minimum(np.maximum(joint, low),
    high)`` does it; returns b * N + i of the first action with a value that is not finite (then ``out`` is
    unfinished), or -1."""
    for b in range(joint.shape[0]):
        for i in range(joint.shape[1]):
            for a in range(joint.shape[2]):
                x = joint[b, i, a]
                if not np.isfinite(x):
                    return b * joint.shape[1] + i
                x = x if x >= low[a] else low[a]
                out[b, i, a] = x if x <= high[a] else high[a]
    return -1


@_inline
def _fly_mission(b, uf, ui, ub, totals, action, table_w, c):
    """Step 1 for mission b: every free UAV flies ``speed * V_max`` along ``yaw * pi`` for ``dt`` (plus its carry,
    the time since its upload ended under 'exact' release), climbing in 3-D (action[2]), or stays at hover power if
    that would leave the area; busy UAVs hover the slot (grounded ones draw nothing). Writes the positions, N_f,
    the power (W) and the flight and hover totals."""
    intervals = len(table_w) - 1
    for i in range(ub.shape[1]):
        ub[b, i, _BUSY0] = ub[b, i, _BUSY]
        uf[b, i, _X0] = uf[b, i, _X]
        uf[b, i, _Y0] = uf[b, i, _Y]
        ui[b, i, _HDEV] = -1
        ui[b, i, _HCHARGED] = 0
        uf[b, i, _HRATE] = uf[b, i, _HDUR] = 0.0
        if ub[b, i, _BUSY]:
            if not ub[b, i, _GROUNDED]:
                totals[b, i, _HOVER_S] += c.dt
                totals[b, i, _HOVER_J] += c.p_hov * c.dt
            uf[b, i, _POWER] = 0.0
            continue
        carry = uf[b, i, _CARRY]
        flown_s = c.dt + carry if carry else c.dt
        uf[b, i, _CARRY] = 0.0
        v = action[b, i, 0]
        step_m = v * c.max_speed * flown_s
        heading = action[b, i, 1] * np.pi
        x = uf[b, i, _X] + step_m * np.cos(heading)
        y = uf[b, i, _Y] + step_m * np.sin(heading)
        if -_EPS_M <= x <= c.width + _EPS_M and -_EPS_M <= y <= c.height + _EPS_M:
            uf[b, i, _X] = min(max(x, 0.0), c.width)
            uf[b, i, _Y] = min(max(y, 0.0), c.height)
            ui[b, i, _NREJ] = 0
            at = v * intervals
            k = min(int(at), intervals - 1)
            lo = table_w[k]
            p = lo + (at - k) * (table_w[k + 1] - lo)
            if c.three_d:  # the climb, clipped to the bounds, costs W V_z going up (Zeng et al. 2019)
                h0 = uf[b, i, _ALT]
                h = min(max(h0 + action[b, i, 2] * c.climb_mps * flown_s, c.low_m), c.high_m)
                uf[b, i, _ALT] = h
                p = p + c.weight_n * max((h - h0) / flown_s, 0.0)
        else:
            ui[b, i, _NREJ] += 1
            p = c.p_hov
            totals[b, i, _REJECTED] += 1
        uf[b, i, _POWER] = p
        totals[b, i, _FLIGHT_S] += flown_s
        totals[b, i, _FLIGHT_J] += p * flown_s


@_inline
def _arrivals_mission(b, mf, mi, blocks, backlog, duration_s, capacity):
    """Mission b's slot of traffic: the next row of its block of arrivals joins its backlog; N_d is counted again and
    the clock runs ``duration_s``."""
    r = mi[b, _BLOCK_ROW]
    count = 0
    for j in range(backlog.shape[1]):
        backlog[b, j] += blocks[b, r, j]
        if backlog[b, j] >= capacity:
            count += 1
    mi[b, _BLOCK_ROW] = r + 1
    mi[b, _NFULL] = count
    mf[b, _T] += duration_s


@_inline
def _check_mission(b, uf, ui, ub, rows, action, bases, c):
    """Step 3 for mission b: a free UAV within D_dc of its target at the slot's end (or, ``segment``, anywhere on
    its path, where it then stops) arrives, unless it ended the slot at speed 0 on a base (batteries): then it
    lands. Each free UAV's reward row gets ``-P`` and the distance and rejection terms."""
    for i in range(ub.shape[1]):
        ub[b, i, _ARRIVED] = ub[b, i, _LANDING] = False
        rows[b, i, 0] = rows[b, i, 1] = rows[b, i, 2] = rows[b, i, 3] = 0.0
        if ub[b, i, _BUSY0]:
            continue
        x, y = uf[b, i, _X], uf[b, i, _Y]
        tx, ty = uf[b, i, _TX], uf[b, i, _TY]
        if c.segment:
            x0, y0 = uf[b, i, _X0], uf[b, i, _Y0]
            px, py = x - x0, y - y0
            length2 = px * px + py * py
            frac = min(max(((tx - x0) * px + (ty - y0) * py) / length2, 0.0), 1.0) if length2 > 0 else 0.0
            cx, cy = x0 + frac * px, y0 + frac * py
            if (tx - cx) ** 2 + (ty - cy) ** 2 <= c.dc_r2:
                uf[b, i, _X], uf[b, i, _Y] = cx, cy
                x, y = cx, cy
        gx, gy = tx - x, ty - y
        on_base = False
        if action[b, i, 0] == 0.0:
            for k in range(bases.shape[0]):
                bx, by = bases[k, 0] - x, bases[k, 1] - y
                if bx * bx + by * by <= c.base_r2:
                    on_base = True
        if on_base:
            ub[b, i, _LANDING] = True
        else:
            ub[b, i, _ARRIVED] = gx * gx + gy * gy <= c.dc_r2
        rows[b, i, 2] = -uf[b, i, _POWER]
        rows[b, i, 3] = -c.dist_coef * (abs(gx) / c.width + abs(gy) / c.height) - c.rej_coef * ui[b, i, _NREJ]


@_inline
def _collide_mission(b, uf, ui, ub, mi, rows, totals, c):
    """Step 4 for mission b: near collisions at the slot's end (3-D distance in 3-D) between UAVs not on the
    ground, counted for both UAVs of a pair (the team counts pairs once) and paid in r_aux by the UAVs that
    acted."""
    n = ub.shape[1]
    total = 0
    for i in range(n):
        count = 0
        for k in range(n):
            if k != i and not ub[b, i, _GROUNDED] and not ub[b, k, _GROUNDED]:
                dx = uf[b, i, _X] - uf[b, k, _X]
                dy = uf[b, i, _Y] - uf[b, k, _Y]
                d2 = dx * dx + dy * dy
                if c.three_d:
                    dz = uf[b, i, _ALT] - uf[b, k, _ALT]
                    d2 = d2 + dz * dz
                if d2 < c.safety2:
                    count += 1
        ui[b, i, _NEAR] = count
        total += count
        if count:
            totals[b, i, _CLOSE] += count
            if not ub[b, i, _BUSY0]:
                rows[b, i, 3] -= c.collision_coef * count
    mi[b, _PAIRS] += total // 2


@_inline
def _pay_mission(b, uf, ui, ub, mf, mi, rows, scalars, totals, paid, extra, has_extra, ahead, own_ahead, c):
    """Step 7's reward for mission b, by its objective (docs/model.md): under 'paper' the shared ``-5 N_d`` to the UAVs
    that acted; under 'data' each UAV's Mbit sent, uJ harvested and kJ spent since the last step, less its near
    collisions on a step it acted (``ahead``: the bits of a hover still to send, unless ``own_ahead``: its rate
    times its time left). Then ``extra`` (a lost UAV's penalty, the age price) on r[3], the scalars ``w . r``, the
    team's (with ``team_reward`` every UAV's row) and the returns."""
    n = ub.shape[1]
    t = mf[b, _T]
    acted = 0
    shared = -c.overflow_coef * mi[b, _NFULL]
    for i in range(n):
        if not ub[b, i, _BUSY0]:
            acted += 1
    if c.data:
        for i in range(n):
            left_s = uf[b, i, _END] - t
            going = left_s > 0.0 and left_s != np.inf
            bits_ahead = 0.0
            uj_ahead = 0.0
            if going:
                bits_ahead = uf[b, i, _RATE] * left_s if own_ahead else ahead[b, i]
                uj_ahead = uf[b, i, _CHARGE] * left_s
            bits = totals[b, i, _DATA_BITS] - bits_ahead
            uj = totals[b, i, _HARVESTED] - uj_ahead
            joules = totals[b, i, _FLIGHT_J] + totals[b, i, _HOVER_J]
            collisions = ui[b, i, _NEAR] if n > 1 and not ub[b, i, _BUSY0] else 0
            rows[b, i, 0] = (bits - paid[b, i, 0]) * 1e-6
            rows[b, i, 1] = uj - paid[b, i, 1]
            rows[b, i, 2] = (paid[b, i, 2] - joules) * 1e-3
            rows[b, i, 3] = -float(collisions)
            paid[b, i, 0], paid[b, i, 1], paid[b, i, 2] = bits, uj, joules
    else:
        for i in range(n):
            if not ub[b, i, _BUSY0]:
                rows[b, i, 3] += shared
    if has_extra:
        for i in range(n):
            rows[b, i, 3] += extra[b, i]
    team = 0.0
    for i in range(n):
        s = c.w0 * rows[b, i, 0] + c.w1 * rows[b, i, 1] + c.w2 * rows[b, i, 2] + c.w3 * rows[b, i, 3]
        scalars[b, i] = s
        team += s
        totals[b, i, _RETURN] += s
    if not c.data:
        team = team - c.w3 * (max(acted, 1) - 1) * shared
    mf[b, _TEAM_RETURN] += team
    if c.team_reward:
        for col in range(4):
            total = 0.0
            for i in range(n):
                total += rows[b, i, col]
            rows[b, 0, col] = total
        if not c.data:
            rows[b, 0, 3] -= (max(acted, 1) - 1) * shared
        for i in range(n):
            scalars[b, i] = team
            for col in range(4):
                rows[b, i, col] = rows[b, 0, col]


@_inline
def _observe_mission(b, uf, ui, ub, mi, obs, vectors, rows, c):
    """Mission b's observations (UAVNetworkEnv's layout, layouts.py) in float32: ``[dx/X, dy/Y, x/X, y/Y, N_f/400,
    N_d/J]`` (and ``h / altitude_max_m`` in 3-D), each other UAV's offset over (X, Y) (and its height difference
    over ``altitude_max_m``), with learned channels each channel's hovering UAVs / N from ``load_at``; and its
    reward rows as float32 ``vectors``. The candidates' and the batteries' parts are written by the class."""
    n = ub.shape[1]
    sx, sy = 1.0 / c.width, 1.0 / c.height
    nd = mi[b, _NFULL] / c.num_devices
    for i in range(n):
        x, y = uf[b, i, _X], uf[b, i, _Y]
        obs[b, i, 0] = (uf[b, i, _TX] - x) * sx
        obs[b, i, 1] = (uf[b, i, _TY] - y) * sy
        obs[b, i, 2] = x * sx
        obs[b, i, 3] = y * sy
        obs[b, i, 4] = ui[b, i, _NREJ] / REJECTED_MOVES_SCALE
        obs[b, i, 5] = nd
        at = 6
        if c.three_d:
            obs[b, i, 6] = uf[b, i, _ALT] / c.high_m
            at = 7
        for k in range(n):
            if k != i:
                obs[b, i, at] = (uf[b, k, _X] - x) / c.width
                obs[b, i, at + 1] = (uf[b, k, _Y] - y) / c.height
                at += 2
                if c.three_d:
                    obs[b, i, at] = (uf[b, k, _ALT] - uf[b, i, _ALT]) / c.high_m
                    at += 1
        if c.channel_load:
            for ch in range(c.num_channels):
                load = 0
                for k in range(n):
                    if ub[b, k, _BUSY] and ui[b, k, _CHANNEL] == ch:
                        load += 1
                obs[b, i, c.load_at + ch] = load / n
        for col in range(4):
            vectors[b, i, col] = rows[b, i, col]


@_inline
def _finish_mission(b, uf, ui, ub, mf, mi, rows, scalars, vectors, obs, totals, paid, extra, has_extra, ahead,
                    own_ahead, slot_full, jumped_full, c):
    """Step 7 for mission b: the overflow of the slot (and of a jump), the step count, truncation, the reward and the
    observations."""
    mf[b, _OVERFLOW] += slot_full + jumped_full
    mi[b, _CYCLES] += 1
    over = mf[b, _T] >= c.mission_s - _EPS_S or (c.max_cycles > 0 and mi[b, _CYCLES] >= c.max_cycles)
    mi[b, _OVER] = over
    if over:  # 'exact' release: time left unflown at the end was spent hovering
        for i in range(ub.shape[1]):
            carry = uf[b, i, _CARRY]
            if carry:
                totals[b, i, _HOVER_S] += carry
                totals[b, i, _HOVER_J] += c.p_hov * carry
                uf[b, i, _CARRY] = 0.0
    _pay_mission(b, uf, ui, ub, mf, mi, rows, scalars, totals, paid, extra, has_extra, ahead, own_ahead, c)
    _observe_mission(b, uf, ui, ub, mi, obs, vectors, rows, c)


@_jit
def _slot(missions, uf, ui, ub, mf, mi, totals, action, table_w, blocks, backlog, rows, scalars, vectors, obs, paid,
          bases, active, ended, dev_xy, moves, move_row, drawn_j, c):
    """A slot of ``missions`` (their ``_STAGE`` says where each starts; a finished one starts a new step, a fresh
    one waits for the next): flight; the slot's traffic; the arrival checks and near collisions; and, for a
    mission with no event to handle (no hover starting or ending, no landing, loss or extra reward;
    ``c.finishable``), its overflow, truncation, reward and observations. A mission stops where the step's Python
    must act: after the flight (co-channel uplinks or ages), where its block of arrivals or of its mobile devices'
    steps is spent, or at its events. Returns how many stopped, and how many ended."""
    stopped = 0
    finished = 0
    for b in missions:
        if not active[b]:
            continue
        stage = mi[b, _STAGE]
        if stage == _FRESH:
            mi[b, _STAGE] = _FINISHED
            continue
        if stage == _FINISHED:
            stage = _TO_FLY
            mi[b, _OVER] = 0
        if stage == _TO_FLY:
            _fly_mission(b, uf, ui, ub, totals, action, table_w, c)
            stage = _FLOWN
            wait = False
            if c.co_channel:  # a hovering UAV may have an uplink in progress
                for i in range(ub.shape[1]):
                    if ub[b, i, _BUSY] and not ub[b, i, _GROUNDED]:
                        wait = True
            if c.ages and not wait:  # an empty buffer awaits its first packet
                for j in range(backlog.shape[1]):
                    if backlog[b, j] == 0.0:
                        wait = True
                        break
            if wait:
                mi[b, _STAGE] = _FLOWN
                stopped += 1
                continue
        if stage == _FLOWN and mi[b, _BLOCK_ROW] == blocks.shape[1]:
            mi[b, _STAGE] = _TO_REFILL
            stopped += 1
            continue
        if stage == _FLOWN or stage == _TO_REFILL:
            _arrivals_mission(b, mf, mi, blocks, backlog, c.dt, c.capacity)
            stage = _TO_MOVE
        if stage == _TO_MOVE and not _move_mission(b, uf, ui, ub, mf, dev_xy, moves, move_row, c):
            mi[b, _STAGE] = _TO_MOVE
            stopped += 1
            continue
        _check_mission(b, uf, ui, ub, rows, action, bases, c)
        if ub.shape[1] > 1:
            _collide_mission(b, uf, ui, ub, mi, rows, totals, c)
        events = not c.finishable
        for i in range(ub.shape[1]):
            if ub[b, i, _ARRIVED] or ub[b, i, _LANDING] or (
                    ub[b, i, _BUSY0] and uf[b, i, _END] <= mf[b, _T] + _EPS_S):
                events = True
            if c.batteries and not ub[b, i, _GROUNDED]:  # batteries.py's level, empty within a microjoule
                level = c.capacity_j - (totals[b, i, _FLIGHT_J] + totals[b, i, _HOVER_J] - drawn_j[b, i])
                if level <= 1e-6:
                    events = True
        if events:
            mi[b, _STAGE] = _EVENTS
            stopped += 1
            continue
        _finish_mission(b, uf, ui, ub, mf, mi, rows, scalars, vectors, obs, totals, paid, paid[:, :, 0], False,
                        paid[:, :, 0], True, float(mi[b, _NFULL]), 0.0, c)
        mi[b, _STAGE] = _FINISHED
        if mi[b, _OVER]:
            active[b] = False
            ended[b] = True
            finished += 1
    return stopped, finished


@_jit
def _add_arrivals(missions, mf, mi, blocks, backlog, duration_s, capacity):
    """A slot of traffic for each of ``missions`` (a jump of exactly one slot)."""
    for b in missions:
        _arrivals_mission(b, mf, mi, blocks, backlog, duration_s, capacity)


@_jit
def _finish(missions, uf, ui, ub, mf, mi, rows, scalars, vectors, obs, totals, paid, extra, has_extra, ahead,
            own_ahead, slot_full, jumped_full, active, ended, c):
    """Step 7 for the ``missions`` whose events the step's Python handled. Returns how many ended."""
    finished = 0
    for b in missions:
        _finish_mission(b, uf, ui, ub, mf, mi, rows, scalars, vectors, obs, totals, paid, extra, has_extra[b], ahead,
                        own_ahead, slot_full[b], jumped_full[b], c)
        mi[b, _STAGE] = _FINISHED
        if mi[b, _OVER]:
            active[b] = False
            ended[b] = True
            finished += 1
    return finished


@_inline
def _locate_mission(b, uf, ui, ub, dev_xy):
    """Mission b's target positions; a grounded UAV (target -1) sees its own position as its target's."""
    for i in range(ub.shape[1]):
        if ub[b, i, _GROUNDED]:
            uf[b, i, _TX], uf[b, i, _TY] = uf[b, i, _X], uf[b, i, _Y]
        else:
            target = ui[b, i, _TARGET]
            uf[b, i, _TX], uf[b, i, _TY] = dev_xy[b, target, 0], dev_xy[b, target, 1]


@_inline
def _move_mission(b, uf, ui, ub, mf, dev_xy, moves, move_row, c):
    """Mission b's mobile devices (the first ``moves.shape[2]``) take the steps due by its clock, each clipped to the
    area (physics.mobility.walk_m), and targets follow their devices. False where its block of steps is spent
    first: the step's Python draws the next, and this goes on from there."""
    while mf[b, _NEXT_MOVE] <= mf[b, _T] + _EPS_S:
        if moves.shape[2]:
            r = move_row[b]
            if r == moves.shape[1]:
                return False
            for d in range(moves.shape[2]):
                dev_xy[b, d, 0] = min(max(dev_xy[b, d, 0] + moves[b, r, d, 0], 0.0), c.width)
                dev_xy[b, d, 1] = min(max(dev_xy[b, d, 1] + moves[b, r, d, 1], 0.0), c.height)
            move_row[b] = r + 1
            _locate_mission(b, uf, ui, ub, dev_xy)
        mf[b, _NEXT_MOVE] += c.interval_s
    return True


@_jit
def _move(missions, uf, ui, ub, mf, dev_xy, moves, move_row, spent, c):
    """The due steps of the mobile devices of ``missions``; ``spent[b]`` says where a block ran out first. Returns
    how many ran out."""
    out = 0
    for b in missions:
        spent[b] = not _move_mission(b, uf, ui, ub, mf, dev_xy, moves, move_row, c)
        out += spent[b]
    return out


@_jit
def _locate(missions, uf, ui, ub, dev_xy):
    """Each UAV's target position in ``missions``."""
    for b in missions:
        _locate_mission(b, uf, ui, ub, dev_xy)


@_jit
def _release_mission(b, uf, ub, mf, released, exact, p_hov, totals):
    """Mission b's releases (``released[b]``: who): a busy UAV whose upload (or stay on a base) has ended by now is
    free (step 5: those busy at the slot's start, ``exact`` telling 'exact' release; a jump: any, without carry).
    Under 'exact' release a UAV off a base flies its next move from its upload's end (the carry, counted as flight
    rather than hover). A grounded UAV freed here was on a base (a lost one never ends); the step's Python takes it
    off (batteries.py)."""
    t = mf[b, _T]
    column = _BUSY0 if exact >= 0 else _BUSY
    for i in range(ub.shape[1]):
        released[b, i] = ub[b, i, column] and uf[b, i, _END] <= t + _EPS_S
        if not released[b, i]:
            continue
        ub[b, i, _BUSY] = False
        idle_s = t - uf[b, i, _END]
        if exact > 0 and idle_s > _EPS_S and not ub[b, i, _GROUNDED]:
            uf[b, i, _CARRY] = idle_s
            totals[b, i, _HOVER_S] += -idle_s
            totals[b, i, _HOVER_J] += p_hov * -idle_s


@_jit
def _releases(missions, uf, ub, mf, released, exact, p_hov, totals):
    for b in missions:
        _release_mission(b, uf, ub, mf, released, exact, p_hov, totals)


@_jit
def _assign_mission(b, freed, uf, ui, ub, backlog, lam, dev_xy, served, rule, capacity):
    """Give mission b's ``freed`` UAVs untargeted devices by the association's ``rule``, in agent order
    (docs/model.md): 0 'priority', the untargeted device of highest lambda L / L_max; 1 'nearest', the nearest
    untargeted device not served in the round (any untargeted one once all are); 2 'learned', the nearest
    untargeted device, for a UAV that holds none (a released one keeps its served device)."""
    n, j = ub.shape[1], backlog.shape[1]
    picking = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if freed[b, i] and (rule != 2 or ui[b, i, _TARGET] < 0):
            picking[i] = True
            ui[b, i, _TARGET] = -1
    if not picking.any():
        return
    taken = np.zeros(j, dtype=np.bool_)
    for i in range(n):
        if ui[b, i, _TARGET] >= 0:
            taken[ui[b, i, _TARGET]] = True
    if rule == 0:
        score = np.empty(j)
        for d in range(j):
            score[d] = -np.inf if taken[d] else lam[b, d] * min(backlog[b, d], capacity) / capacity
        for i in range(n):
            if picking[i]:
                choice = np.argmax(score)
                ui[b, i, _TARGET] = choice
                score[choice] = -np.inf
    else:
        d2 = np.empty(j)
        for i in range(n):
            if not picking[i]:
                continue
            open_unserved = False
            for d in range(j):
                gx = dev_xy[b, d, 0] - uf[b, i, _X]
                gy = dev_xy[b, d, 1] - uf[b, i, _Y]
                d2[d] = np.inf if taken[d] else gx * gx + gy * gy
                if rule == 1 and not taken[d] and not served[b, d]:
                    open_unserved = True
            if open_unserved:
                for d in range(j):
                    if served[b, d]:
                        d2[d] = np.inf
            choice = np.argmin(d2)
            ui[b, i, _TARGET] = choice
            taken[choice] = True
    _locate_mission(b, uf, ui, ub, dev_xy)


@_jit
def _assign(missions, freed, uf, ui, ub, backlog, lam, dev_xy, served, rule, capacity):
    for b in missions:
        _assign_mission(b, freed, uf, ui, ub, backlog, lam, dev_xy, served, rule, capacity)


@_jit
def _hover_links(hb, hi, uf, ui, dev_xy, eh_r2, level_h2, three_d, dist, link_hover, link_device):
    """The links of the hovers of UAVs ``hi`` in missions ``hb`` that start now: ``dist[:k]`` the
    3-D distance of each upload (to its target), then one entry per charging link (each hover's devices within
    D_eh but its target, in device order) with its hover in ``link_hover`` and its device in ``link_device``.
    Returns the number of charging links."""
    k = len(hb)
    m = 0
    for a in range(k):
        b, i = hb[a], hi[a]
        ux, uy = uf[b, i, _X], uf[b, i, _Y]
        h2 = uf[b, i, _ALT] * uf[b, i, _ALT] if three_d else level_h2
        target = ui[b, i, _TARGET]
        dx, dy = dev_xy[b, target, 0] - ux, dev_xy[b, target, 1] - uy
        dist[a] = np.sqrt(dx * dx + dy * dy + h2)
    for a in range(k):
        b, i = hb[a], hi[a]
        ux, uy = uf[b, i, _X], uf[b, i, _Y]
        h2 = uf[b, i, _ALT] * uf[b, i, _ALT] if three_d else level_h2
        target = ui[b, i, _TARGET]
        for d in range(dev_xy.shape[1]):
            dx, dy = dev_xy[b, d, 0] - ux, dev_xy[b, d, 1] - uy
            d2 = dx * dx + dy * dy
            if d != target and d2 <= eh_r2:
                link_hover[m], link_device[m] = a, d
                dist[k + m] = np.sqrt(d2 + h2)
                m += 1
    return m


@_jit
def _hover_book(hb, hi, uf, ui, ub, mf, mi, backlog, device_bits, totals, rows, bits, rate, p_h_uw, link_hover,
                num_links, bandwidth_hz, p_hov, dt, hover_energy, bonus, capacity):
    """The hovers of UAVs ``hi`` in missions ``hb`` start (given each upload's ``bits`` and ``rate``
    and each charging link's harvested power ``p_h_uw``): each empties its target's buffer, is busy until
    ``t + bits / rate``, completes its reward row (r_dc, r_eh, the hover energy with ``hover_energy``, the bonus)
    and its info, and is counted in the totals."""
    k = len(hb)
    n_eh = np.zeros(k, dtype=np.int64)
    sum_p_uw = np.zeros(k)
    for m in range(num_links):
        n_eh[link_hover[m]] += 1
        sum_p_uw[link_hover[m]] += p_h_uw[m]
    for a in range(k):
        b, i = hb[a], hi[a]
        target = ui[b, i, _TARGET]
        waiting = backlog[b, target]
        r, q = rate[a], bits[a]
        duration = q / r
        backlog[b, target] = 0.0
        device_bits[b, target] += q
        ub[b, i, _BUSY] = True
        uf[b, i, _END] = mf[b, _T] + duration
        uf[b, i, _RATE] = r
        uf[b, i, _CHARGE] = sum_p_uw[a]
        ui[b, i, _DEVICE] = target
        rows[b, i, 0] = r / bandwidth_hz
        rows[b, i, 1] = n_eh[a] + sum_p_uw[a]
        if hover_energy:
            rows[b, i, 2] -= p_hov * duration / dt
        rows[b, i, 3] += bonus
        totals[b, i, _SERVED] += 1
        totals[b, i, _SUM_RATE] += r / bandwidth_hz
        totals[b, i, _RATE_SUM] += r
        totals[b, i, _DATA_BITS] += q
        totals[b, i, _HARVESTED] += sum_p_uw[a] * duration
        totals[b, i, _CHARGED] += n_eh[a]
        totals[b, i, _PACKETS_LOST] += max(waiting - capacity, 0.0)
        if waiting >= capacity:
            mi[b, _NFULL] -= 1
        ui[b, i, _HDEV] = target
        uf[b, i, _HRATE] = r
        uf[b, i, _HDUR] = duration
        ui[b, i, _HCHARGED] = n_eh[a]


@_jit
def _choose_targets(missions, free, action, first, last, candidates, scores, uf, ui, dev_xy, chosen, taken, apply):
    """'learned': each ``free`` UAV of ``missions``, in agent order, takes the highest-scoring (``action[..., first:
    last]``) of the candidates it observed that no other UAV targets (a busy UAV's, or one taken earlier on this
    step); if all are taken, the nearest untargeted device; a tie goes to the nearer candidate. ``chosen`` gets the
    choices (the others keep their targets); with ``apply`` they are taken, with the scores the UAVs gave."""
    n, k = chosen.shape[1], candidates.shape[2]
    for b in missions:
        taken[:] = False
        for i in range(n):
            chosen[b, i] = ui[b, i, _TARGET]
            if not free[b, i] and ui[b, i, _TARGET] >= 0:
                taken[ui[b, i, _TARGET]] = True
        for i in range(n):
            if not free[b, i]:
                continue
            mine = action[b, i, first:last]
            choice = candidates[b, i, np.argmax(mine)]
            if taken[choice]:  # rarely: rank them all, ties nearer first
                choice = -1
                for r in np.argsort(-mine, kind="mergesort"):
                    if not taken[candidates[b, i, r]]:
                        choice = candidates[b, i, r]
                        break
                if choice < 0:  # every candidate taken: the nearest untargeted device
                    best = np.inf
                    for d in range(dev_xy.shape[1]):
                        if not taken[d]:
                            gx, gy = dev_xy[b, d, 0] - uf[b, i, _X], dev_xy[b, d, 1] - uf[b, i, _Y]
                            d2 = gx * gx + gy * gy
                            if d2 < best:
                                best, choice = d2, d
            chosen[b, i] = choice
            taken[choice] = True
            if apply:
                for r in range(k):
                    scores[b, i, r] = mine[r]
                if choice != ui[b, i, _TARGET]:
                    ui[b, i, _TARGET] = choice
                    uf[b, i, _TX], uf[b, i, _TY] = dev_xy[b, choice, 0], dev_xy[b, choice, 1]


@_jit
def _write_candidates(missions, near, uf, ui, dev_xy, backlog, lam, max_rate, capacity, width, height, obs, at,
                      candidates):
    """'learned': each UAV's K candidates ``near`` (row m of ``near`` is mission ``missions[m]``), kept for the next
    step's choice, and their features in its observation from ``at``: [dx/X, dy/Y, L/L_max, lambda/lambda_max,
    targeted by another UAV] each (a UAV's own target is not "by another")."""
    n, k = near.shape[1], near.shape[2]
    for m in range(len(missions)):
        b = missions[m]
        for i in range(n):
            for r in range(k):
                d = near[m, i, r]
                candidates[b, i, r] = d
                at_r = at + 5 * r
                obs[b, i, at_r] = (dev_xy[b, d, 0] - uf[b, i, _X]) / width
                obs[b, i, at_r + 1] = (dev_xy[b, d, 1] - uf[b, i, _Y]) / height
                obs[b, i, at_r + 2] = min(backlog[b, d], capacity) / capacity
                obs[b, i, at_r + 3] = lam[b, d] / max_rate
                targeted = 0.0
                if d != ui[b, i, _TARGET]:
                    for o in range(n):
                        if ui[b, o, _TARGET] == d:
                            targeted = 1.0
                obs[b, i, at_r + 4] = targeted


@_jit
def _jump_begin(missions, uf, mf, totals, jumps, p_hov):
    """Step 6 without batteries: each of ``missions`` (all its UAVs busy) jumps to its earliest hover end, hovering
    all of its UAVs that long (``jumps``: the jumps, s)."""
    for m in range(len(missions)):
        b = missions[m]
        until = np.inf
        for i in range(uf.shape[1]):
            until = min(until, uf[b, i, _END])
        jump = until - mf[b, _T]
        jumps[m] = jump
        for i in range(uf.shape[1]):
            totals[b, i, _HOVER_S] += jump
            totals[b, i, _HOVER_J] += p_hov * jump


@_jit
def _jump_traffic(missions, arrivals, spans, backlog, mf, mi, capacity):
    """The arrivals (drawn for the jump's length) of each of ``missions`` join its backlog; N_d is counted again
    and the clock runs the jump."""
    for m in range(len(missions)):
        b = missions[m]
        count = 0
        for j in range(backlog.shape[1]):
            backlog[b, j] = backlog[b, j] + arrivals[m, j]
            if backlog[b, j] >= capacity:
                count += 1
        mi[b, _NFULL] = count
        mf[b, _T] += spans[m]


@_jit
def _observe(missions, uf, ui, ub, mi, obs, vectors, rows, c):
    """Observations (and float32 reward rows) of ``missions``: after a reset."""
    for b in missions:
        _observe_mission(b, uf, ui, ub, mi, obs, vectors, rows, c)
