"""The ``ages`` option: each device's age of information and the age of the oldest packet in its buffer.

One object chosen at construction (:func:`make_ages`); :class:`NoAges` (the default) tracks nothing. :class:`Ages`
keeps, per device,

- the **age of information** A_j(t) = t - u_j, where u_j is the end of its last completed upload (0 at the
  mission's start): how old the freshest data the UAVs hold from it is, at the latest (an upload ends when the
  hover's upload of Q_j / R seconds ends, its end moved by co-channel interference where that applies);
- the **buffer age** B_j(t) = t - g_j while its buffer holds data, where g_j is the generation time of the oldest
  packet in it: the packets of a slot (or of a jump over hovers) are stamped with its start, the initial buffers
  with 0, and a hover empties the buffer at its start (SPEC section 1), after which the next arrival is the oldest;
  0 while empty. A hover over an empty buffer delivers nothing and leaves A_j as it is.

Both grow by one second a second and drop at an event (an upload's end, a buffer emptied), so their time integrals
and peaks are kept exactly at the events, and nothing is done per slot: the age price of a step is the difference
of the integral's closed form between its start and its end (:meth:`Ages.integral_s2`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from marl_uav.metrics import jain_index


class NoAges:
    """No ages tracked (the default)."""

    on = False

    def reset(self, backlog_packets: NDArray[np.float64], num_uavs: int) -> None:
        """A new episode starts."""


class Ages(NoAges):
    """The devices' ages of one episode; the module docstring is the manual."""

    on = True

    def reset(self, backlog_packets: NDArray[np.float64], num_uavs: int) -> None:
        j = len(backlog_packets)
        self._j = j
        self._last_s = np.zeros(j)  # u_j: the end of each device's last completed upload
        self._closed_s2 = np.zeros(j)  # the integral of A_j over its closed intervals (between uploads)
        self._peak_s = np.zeros(j)  # the largest A_j reached at an upload's end
        self._sum_last = 0.0  # sum of u_j
        self._sum_last2 = 0.0  # sum of u_j ** 2
        self._sum_closed = 0.0
        self.uploading = [-1] * num_uavs  # the device each UAV's upload in progress is from (-1: none)
        self._born_s = np.where(backlog_packets > 0, 0.0, math.nan)  # g_j, NaN while the buffer is empty
        self._buffer_closed_s2 = np.zeros(j)
        self._buffer_peak_s = np.zeros(j)
        self.awaiting = set(np.flatnonzero(backlog_packets <= 0).tolist())  # empty buffers awaiting a packet

    # --- the events -----------------------------------------------------------------------------------------------
    def arrived(self, t_s: float, arrivals: NDArray[np.float64]) -> None:
        """Packets ``arrivals`` (J,) arrive in the interval starting at ``t_s``: an empty buffer's first is stamped
        ``t_s``. (Only the empty buffers are looked at.)"""
        got = [d for d in self.awaiting if arrivals[d] > 0]
        for d in got:
            self._born_s[d] = t_s
            self.awaiting.discard(d)

    def emptied(self, uavs: list[int], devices: list[int], t_s: float) -> None:
        """Hovers of ``uavs`` over ``devices`` start at ``t_s``: each device's buffer is emptied into its upload. A
        hover over an empty buffer uploads nothing, so its end is no update (the device's age goes on)."""
        for i, d in zip(uavs, devices):
            born = self._born_s[d]
            self.uploading[i] = -1
            if born == born:  # not NaN: the buffer held data
                self.uploading[i] = d
                held = t_s - born
                self._buffer_closed_s2[d] += held * held / 2
                self._buffer_peak_s[d] = max(self._buffer_peak_s[d], held)
                self._born_s[d] = math.nan
            self.awaiting.add(d)

    def uploaded(self, i: int, end_s: float) -> None:
        """UAV i's upload (if it had one in progress) ended at ``end_s``: its device's age drops to 0 then."""
        d = self.uploading[i]
        if d < 0:
            return
        self.uploading[i] = -1
        last = float(self._last_s[d])
        gap = end_s - last
        self._closed_s2[d] += gap * gap / 2
        self._sum_closed += gap * gap / 2
        self._peak_s[d] = max(self._peak_s[d], gap)
        self._sum_last += end_s - last
        self._sum_last2 += end_s * end_s - last * last
        self._last_s[d] = end_s

    # --- what the objective and the metrics read ------------------------------------------------------------------
    def integral_s2(self, t_s: float) -> float:
        """Sum over devices of the integral of A_j from 0 to ``t_s`` (s^2): the closed intervals, and the open one,
        sum_j (t - u_j)^2 / 2 = (J t^2 - 2 t sum u_j + sum u_j^2) / 2."""
        return self._sum_closed + (self._j * t_s * t_s - 2 * t_s * self._sum_last + self._sum_last2) / 2

    def per_device(self, t_s: float) -> dict[str, NDArray[np.float64]]:
        """Per device at ``t_s``: the time-average and the peak of its age of information and of its buffer age
        (s), and both ages now."""
        open_s = t_s - self._last_s
        buffered = ~np.isnan(self._born_s)
        held_s = np.where(buffered, t_s - np.nan_to_num(self._born_s), 0.0)
        span = max(t_s, 1e-12)
        return {
            "mean_age_s": (self._closed_s2 + open_s * open_s / 2) / span,
            "peak_age_s": np.maximum(self._peak_s, open_s),
            "age_s": open_s,
            "mean_buffer_age_s": (self._buffer_closed_s2 + held_s * held_s / 2) / span,
            "peak_buffer_age_s": np.maximum(self._buffer_peak_s, held_s),
            "buffer_age_s": held_s,
        }

    def summary(self, t_s: float) -> dict[str, float]:
        """The team's: the devices' mean time-average age of information and its peak over devices and time, Jain's
        fairness of the devices' time-average ages, and the same two for the buffer age."""
        ages = self.per_device(t_s)
        return {"mean_age_s": float(ages["mean_age_s"].mean()), "peak_age_s": float(ages["peak_age_s"].max()),
                "age_fairness": jain_index(ages["mean_age_s"]),
                "mean_buffer_age_s": float(ages["mean_buffer_age_s"].mean()),
                "peak_buffer_age_s": float(ages["peak_buffer_age_s"].max())}


def make_ages(on: bool) -> NoAges:
    """The object of ``config.ages``."""
    return Ages() if on else NoAges()

