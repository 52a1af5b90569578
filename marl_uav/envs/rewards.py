"""What a step pays each UAV: one objective per ``objective`` (docs/model.md), chosen once at construction.

'paper' is the thesis' reward (SPEC section 2): the vector ``[r_dc, r_eh, r_ec, r_aux]`` that the step builds as it
goes (the hover terms when a hover starts, the distance and rejection terms on arrival, the collision term), to which
:meth:`PaperReward.finish` adds the shared overflow term ``-5 N_d``. It pays a hover its rate and +500 whatever the
buffer holds, so a policy that may choose its devices can farm it with many hovers of little data.

'data' pays for what the mission is for, as it happens. Each UAV's vector on a step is

    ``[Mbit uploaded in the step, uJ harvested in it, -kJ of propulsion and hover energy in it, -near collisions]``

read off running totals: an upload pays the bits sent within the step (a hover that straddles two slots pays each
its own part), the devices a hover charges pay the energy they harvest within the step, and the UAV pays every
joule it spends, hovering included. Hovering over an empty buffer pays nothing and costs a slot of hover power.
The near collisions count the other UAVs within the safety distance at the end of a slot in which the UAV acted
(as the paper's ``r_aux``). The scalar is ``data_weights . r`` in Mbit: the data less a price on energy.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

from marl_uav.config import EnvConfig
from marl_uav.envs.hovers import Hovers
from marl_uav.metrics import EpisodeStats

Rows = list[list[float]]


class Paid(NamedTuple):
    """A step's rewards: the vectors and scalars handed out (with ``team_reward`` the team's to every UAV), each
    UAV's own ``w . r`` and the team's (the episode's returns sum these)."""

    rows: Rows
    scalars: list[float]
    own: list[float]
    team: float


class PaperReward:
    """The thesis' reward: completes the rows the step built with the shared overflow term."""

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.weights = config.weights

    def reset(self, num_uavs: int) -> None:
        """A new episode starts."""

    def finish(self, rows: Rows, busy: Sequence[bool], n_full: int, close: Sequence[int] | None, t_s: float,
               hovers: Hovers, stats: EpisodeStats, extra: Sequence[float] | None = None) -> Paid:
        """The step's rows and scalars as handed out, each UAV's own ``w . r`` and the team's. The overflow term ``-5 N_d`` goes to every
        UAV that acted (at least one did: the clock never stops with every UAV busy, unless every UAV is on the
        ground); the team's counts it once, and with ``team_reward`` every UAV gets the team's row. ``extra`` is
        added to each UAV's r[3] (a lost UAV's penalty, batteries.py)."""
        cfg = self.config
        n = len(rows)
        shared = -cfg.aux_overflow_coef * n_full
        acted = n - sum(busy)
        for i in range(n):
            if not busy[i]:
                rows[i][3] += shared
        if extra is not None:
            for i, value in enumerate(extra):
                rows[i][3] += value
        w_dc, w_eh, w_ec, w_aux = self.weights
        scalars = [w_dc * r[0] + w_eh * r[1] + w_ec * r[2] + w_aux * r[3] for r in rows]  # each UAV's own w . r
        team_scalar = sum(scalars) - w_aux * (max(acted, 1) - 1) * shared
        if cfg.team_reward:
            team_row = [sum(col) for col in zip(*rows)]
            team_row[3] -= (max(acted, 1) - 1) * shared
            return Paid([team_row] * n, [team_scalar] * n, scalars, team_scalar)
        return Paid(rows, scalars, scalars, team_scalar)


class DataReward:
    """Pays each UAV the data it uploads, the energy its hovers harvest and the energy it spends within the step."""

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.weights = config.data_weights

    def reset(self, num_uavs: int) -> None:
        """A new episode starts: nothing paid yet."""
        self._paid = [(0.0, 0.0, 0.0)] * num_uavs  # each UAV's [bits, uJ, J] paid so far

    def finish(self, rows: Rows, busy: Sequence[bool], n_full: int, close: Sequence[int] | None, t_s: float,
               hovers: Hovers, stats: EpisodeStats, extra: Sequence[float] | None = None) -> Paid:
        """The step's rows and scalars as handed out (the paper's ``rows`` are not read), each UAV's own ``w . r``
        and the team's (their sum; with ``team_reward`` every UAV gets the team's row). ``extra`` is added to each
        UAV's r[3] (a lost UAV's penalty, the age price)."""
        totals = stats.per_uav
        data, harvest = totals["data_bits"], totals["harvested_energy_uj"]
        flight, hover = totals["flight_energy_j"], totals["hover_energy_j"]
        new_rows, paid = [], []
        for i, (bits_paid, uj_paid, j_paid) in enumerate(self._paid):
            bits_ahead, uj_ahead = hovers.ahead(i, t_s)  # of the hover in progress: not sent (harvested) yet
            bits, uj, joules = data[i] - bits_ahead, harvest[i] - uj_ahead, flight[i] + hover[i]
            collisions = close[i] if close is not None and not busy[i] else 0
            new_rows.append([(bits - bits_paid) * 1e-6, uj - uj_paid, (j_paid - joules) * 1e-3, -float(collisions)])
            paid.append((bits, uj, joules))
        if extra is not None:
            for row, value in zip(new_rows, extra):
                row[3] += value
        self._paid = paid
        w_mbit, w_uj, w_kj, w_close = self.weights
        scalars = [w_mbit * r[0] + w_uj * r[1] + w_kj * r[2] + w_close * r[3] for r in new_rows]
        team_scalar = sum(scalars)
        if self.config.team_reward:
            team_row = [sum(col) for col in zip(*new_rows)]
            return Paid([team_row] * len(new_rows), [team_scalar] * len(new_rows), scalars, team_scalar)
        return Paid(new_rows, scalars, scalars, team_scalar)


def make_reward(config: EnvConfig) -> PaperReward | DataReward:
    """The objective of ``config.objective``."""
    return DataReward(config) if config.objective == "data" else PaperReward(config)
