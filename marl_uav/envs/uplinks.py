"""Uplinks in progress under co-channel interference, each followed over its whole duration.

With ``interference: co_channel`` the devices that upload at the same time on the same channel
interfere: the rate of uplink k is W log2(1 + P_u g_kk / (sigma^2 + sum_m P_u g_mk)) (eq 3.12 with
the interference term), where g_mk is the gain from device m to UAV k. That sum changes whenever an
uplink on the channel starts or ends, so a hover's rate is piecewise constant and its end moves.
:class:`Uplinks` keeps every uplink's bits still to send and, at each start or end on a channel,
re-rates the uplinks of that channel and moves their projected ends. An uplink that is alone on its
channel keeps the rate of its start, so at N = 1 a hover lasts exactly Q / R.

The gains are evaluated at each change with the positions of that moment (a hovering UAV stands
still; a mobile device that steps during a hover is seen at its new place from the next change).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

#: gains(uavs, devices) -> (k, k) matrix whose [a, b] is the gain from device ``devices[b]`` to UAV
#: ``uavs[a]``: the env's channel model at the current positions.
GainMatrix = Callable[[list[int], list[int]], NDArray[np.float64]]
_EPS_S = 1e-9


@dataclass
class Uplink:
    """One device uploading to one hovering UAV."""

    uav: int
    device: int
    channel: int
    bits: float  # the whole upload, Q_j
    start_s: float
    bits_left: float
    rate_bps: float
    since_s: float  # bits_left counts from here
    end_s: float  # projected end at the current rate


class Uplinks:
    """The uplinks in progress, by UAV; ``rate(gain, interference)`` is the rate model (eq 3.12)."""

    def __init__(self, gains: GainMatrix, rate: Callable[..., NDArray[np.float64]], uplink_power_w: float) -> None:
        self._gains = gains
        self._rate = rate
        self._power_w = uplink_power_w
        self.active: dict[int, Uplink] = {}

    def start(self, now_s: float, uavs: list[int], devices: list[int], channels: list[int],
              bits: list[float]) -> dict[int, tuple[Uplink, float]]:
        """Start these uploads at ``now_s``; re-rate their channels. Returns, for every uplink whose end
        moved or was set, ``uav -> (uplink, old_end_s)`` (old = the start for a new one; the new end is
        ``uplink.end_s``)."""
        for uav, device, channel, q in zip(uavs, devices, channels, bits):
            self.active[uav] = Uplink(uav, device, channel, q, now_s, q, 0.0, now_s, now_s)
        return self._rerate(now_s, set(channels))

    def advance(self, until_s: float) -> dict[int, tuple[Uplink, float]]:
        """Run the uploads up to ``until_s``: end those that finish, in time order, re-rating their channel
        each time. Returns ``uav -> (uplink, old_end_s)`` of the uplinks whose end moved (the end before the
        first move; ``uplink.end_s`` is the last). An uplink ends at its ``end_s``, which the env reads."""
        moves: dict[int, tuple[Uplink, float]] = {}
        while self.active:
            first = min(self.active.values(), key=lambda u: u.end_s)
            if first.end_s > until_s + _EPS_S:
                break
            del self.active[first.uav]
            for uav, (uplink, old) in self._rerate(first.end_s, {first.channel}).items():
                moves.setdefault(uav, (uplink, old))
        return moves

    def drop(self, uav: int, now_s: float) -> dict[int, tuple[Uplink, float]]:
        """The uplink of ``uav`` (if any) stops at ``now_s`` (its UAV is lost); its channel is re-rated. Returns the
        moves as :meth:`advance` does."""
        uplink = self.active.pop(uav, None)
        return {} if uplink is None else self._rerate(now_s, {uplink.channel})

    def load(self, num_channels: int) -> list[int]:
        """Uplinks in progress on each channel."""
        counts = [0] * num_channels
        for u in self.active.values():
            counts[u.channel] += 1
        return counts

    def _rerate(self, now_s: float, channels: set[int]) -> dict[int, tuple[Uplink, float]]:
        moves = {}
        for channel in channels:
            group = [u for u in self.active.values() if u.channel == channel]
            if not group:
                continue
            g = self._gains([u.uav for u in group], [u.device for u in group])
            own = np.diagonal(g).copy()
            rates = self._rate(own, interference_w=self._power_w * (g.sum(axis=1) - own)).tolist()
            for u, rate in zip(group, rates):
                if rate == u.rate_bps:
                    continue  # nothing changed for it: keep its end exact (a lone uplink: Q / R)
                u.bits_left -= u.rate_bps * (now_s - u.since_s)
                u.since_s, u.rate_bps = now_s, rate
                old = u.end_s
                u.end_s = now_s + u.bits_left / rate if now_s > u.start_s else u.start_s + u.bits / rate
                moves[u.uav] = (u, old)
        return moves
