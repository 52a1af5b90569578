"""The hovers: who is busy until when, starting a hover (upload, charge, reward) and, under co-channel interference,
the uplinks in progress that move its end.

A free UAV that ends a slot within D_dc of its target hovers until the target's buffer is uploaded (hover time
Q / R, eqs 3.12-3.14), and meanwhile charges every other device within D_eh (eqs 3.15-3.17): fly-hover-communicate,
SPEC section 1. :class:`Hovers` holds each UAV's hover state for one episode and starts hovers from the positions
and buffers the env hands it; with ``interference: co_channel`` it follows the uplinks (:mod:`.uplinks`) and
revises the hovers whose end moves; with ``channel_choice: learned`` the action's channel scores pick each hover's
uplink channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from marl_uav.config import EnvConfig
from marl_uav.envs.flight import LevelFlight
from marl_uav.envs.uplinks import GainMatrix, Uplink, Uplinks
from marl_uav.metrics import EpisodeStats
from marl_uav.physics import buffer_packets, data_bits, lost_packets, received_power_w


@dataclass(frozen=True, eq=False)  # eq=False: it holds an array, whose == is elementwise
class HoverStart:
    """A hover that started on the last step: the device uploading, its rate, how long, whom it charges."""

    device: int
    rate_bps: float
    duration_s: float
    charged: NDArray[np.int64]  # indices of the devices this hover charges (the target excluded)
    channel: int = 0  # the uplink's channel


class Hovers:
    """Each UAV's hover in one episode: ``busy``, ``end_s`` (when its upload ends), the power it charges at and its
    uplink ``channel`` (lists of N, the env's UAV-level state), and the uplinks in progress (co-channel)."""

    def __init__(self, config: EnvConfig, flight: LevelFlight, gain: Callable[..., Any],
                 rate_bps: Callable[[Any], Any], harvest_w: Callable[[Any], Any], hover_power_w: float,
                 channel_scores: slice | None) -> None:
        self.config, self._flight = config, flight
        self._gain, self._rate_bps, self._harvest_w = gain, rate_bps, harvest_w
        self._p_hov_w = hover_power_w
        self._channel_scores = channel_scores
        self._co_channel = config.interference == "co_channel"
        self.reset(config.num_uavs, None)

    def reset(self, n: int, gain_matrix: GainMatrix | None) -> None:
        """No UAV hovers; UAV i's channel is i mod C; ``gain_matrix`` rates co-channel uplinks at the positions of the
        moment."""
        self.busy = [False] * n
        self.end_s = [0.0] * n
        self.charge_uw = [0.0] * n  # harvested power of each UAV's hover, summed over the devices it charges
        self.rate_bps = [0.0] * n  # upload rate of each UAV's (last) hover at its start
        self.device = [-1] * n  # the device of each UAV's (last) hover
        self.channel = [i % self.config.num_channels for i in range(n)]  # channel of each UAV's (last) uplink
        self.uplinks = (Uplinks(gain_matrix, self._rate_bps, self.config.uplink_power_w)
                        if self._co_channel and gain_matrix is not None else None)

    def advance(self, until_s: float, stats: EpisodeStats) -> None:
        """Co-channel: the uplinks that end by ``until_s`` end, and the hovers whose end that moves are revised."""
        if self.uplinks is not None:
            self.revise(self.uplinks.advance(until_s), stats)

    def start(self, t_s: float, uavs: list[int], targets_list: list[int], uav_xy: NDArray[np.float64],
              altitudes_m: list[float], device_x: NDArray[np.float64], device_y: NDArray[np.float64],
              backlog: NDArray[np.float64], actions: list, rows: list[list[float]], hovers: list,
              stats: EpisodeStats) -> int:
        """Start the hovers of ``uavs`` (over ``targets_list``, at ``uav_xy``) at ``t_s``: each uploads its target's
        buffer (emptied in ``backlog``), charges the devices within D_eh, completes its reward row and its
        :class:`HoverStart`, and is counted in ``stats``. Returns how many of the emptied buffers were full.

        One gain call serves the uploads and the charging: a hover is the costliest thing a step does, and a
        numpy call on its few numbers costs more than their arithmetic."""
        cfg = self.config
        k = len(uavs)
        targets = np.array(targets_list)
        heights = self._flight.heights(altitudes_m, uavs)
        if self._channel_scores is not None:
            for i in uavs:
                self.channel[i] = int(np.argmax(actions[i][self._channel_scores]))
        cap = cfg.buffer_capacity_packets
        waiting = backlog[targets]
        bits = data_bits(buffer_packets(waiting, cap), cap, cfg.full_buffer_bits)

        # Squared horizontal distances from each hovering UAV to every device: its target's gives the upload
        # rate, and every other device within D_eh is charged for the hover's own duration.
        d2 = device_x - uav_xy[:, :1]
        d2 *= d2
        dy2 = device_y - uav_xy[:, 1:]
        dy2 *= dy2
        d2 += dy2
        charged = d2 <= cfg.eh_radius_m ** 2
        for a, target in enumerate(targets_list):
            charged[a, target] = False
        hover_idx, devices = np.nonzero(charged)
        links = np.concatenate((np.arange(k), hover_idx))  # the k uploads, then the charging links
        h2, h = self._flight.per_link(heights, links)
        gain = self._gain(np.sqrt(d2[links, np.concatenate((targets, devices))] + h2), altitude_m=h)
        if self.uplinks is not None:  # co-channel: rated against the uplinks in progress on the same channel
            moves = self.uplinks.start(t_s, uavs, targets_list, [self.channel[i] for i in uavs], bits.tolist())
            self.revise({m: v for m, v in moves.items() if m not in uavs}, stats)
            rate = np.array([self.uplinks.active[i].rate_bps for i in uavs])
        else:
            rate = self._rate_bps(gain[:k])
        duration = bits / rate  # with co-channel the tracker's end is t + Q / R too: exactly Q / R for a hover alone
        lost = lost_packets(waiting, cap)
        backlog[targets] = 0.0
        stats.device_bits[targets] += bits  # targets are distinct (exclusive)
        p_h_uw = 1e6 * self._harvest_w(received_power_w(gain[k:], cfg.downlink_power_w))
        n_eh = np.bincount(hover_idx, minlength=k)
        sum_p_h_uw = np.bincount(hover_idx, weights=p_h_uw, minlength=k)

        first = 0  # np.nonzero lists the charged devices hover by hover: hover k's are devices[first:first + n_k]
        for i, device, r, t_k, q, n_k, p_uw, lost_k in zip(
            uavs, targets.tolist(), rate.tolist(), duration.tolist(), bits.tolist(), n_eh.tolist(),
            sum_p_h_uw.tolist(), lost.tolist(),
        ):
            self.busy[i] = True
            self.end_s[i] = t_s + t_k
            self.charge_uw[i] = p_uw
            self.rate_bps[i] = r
            self.device[i] = device
            rows[i][0] = r / cfg.bandwidth_hz
            rows[i][1] = n_k + p_uw
            if cfg.include_hover_energy:
                rows[i][2] -= self._p_hov_w * t_k / cfg.slot_s
            rows[i][3] += cfg.aux_hover_bonus
            stats.served_device(i, r, cfg.bandwidth_hz, q, p_uw * t_k, n_k, lost_k)
            hovers[i] = HoverStart(device, r, t_k, devices[first:first + n_k], self.channel[i])
            first += n_k
        return int(np.count_nonzero(waiting >= cap))

    def ground(self, i: int, until_s: float, t_s: float, stats: EpisodeStats) -> None:
        """UAV i is on the ground from ``t_s`` until ``until_s`` (on a base; ``math.inf``: lost, batteries.py): busy,
        uploading and charging nothing; an uplink it had in progress stops (co-channel: its channel is re-rated)."""
        self.busy[i] = True
        self.end_s[i] = until_s
        self.rate_bps[i] = self.charge_uw[i] = 0.0
        if self.uplinks is not None:
            self.revise(self.uplinks.drop(i, t_s), stats)

    def ahead(self, i: int, t_s: float) -> tuple[float, float]:
        """Of UAV i's hover, the bits still to upload and the uJ still to harvest after ``t_s`` (0 once it ended, and
        on the ground): at the rate of the moment under co-channel interference, else at the hover's own rate."""
        left_s = self.end_s[i] - t_s
        if left_s <= 0.0 or left_s == math.inf:
            return 0.0, 0.0
        if self.uplinks is not None:
            uplink = self.uplinks.active.get(i)
            bits = 0.0 if uplink is None else max(uplink.bits_left - uplink.rate_bps * (t_s - uplink.since_s), 0.0)
        else:
            bits = self.rate_bps[i] * left_s
        return bits, self.charge_uw[i] * left_s

    def revise(self, moves: Mapping[int, tuple[Uplink, float]], stats: EpisodeStats) -> None:
        """Co-channel: hovers whose end moved (from the old end to ``uplink.end_s``) as other uplinks on their
        channel started or ended. Their charging lasts the new duration, and the rate metrics become the hover's
        mean rate Q / duration; the reward r_dc stays the rate at the start, the only one known when it is given."""
        for i, (uplink, old) in moves.items():
            new, q, began = uplink.end_s, uplink.bits, uplink.start_s
            self.end_s[i] = new
            # An empty buffer's hover has no rate to revise (and a zero duration).
            change = None if q == 0.0 else q / (new - began) - q / (old - began)
            stats.hover_revised(i, self.charge_uw[i] * (new - old), change, self.config.bandwidth_hz)
