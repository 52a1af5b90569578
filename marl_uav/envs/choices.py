"""Choices: a PettingZoo ``ParallelEnv`` wrapper in which each UAV chooses its next device and its speed, once a leg.

Choices
=======

``Choices(env, ChoicesConfig(...))`` wraps a :class:`~marl_uav.envs.UAVNetworkEnv` with association 'learned'.
A UAV *decides* when it is free and has no device to fly to: at reset, and when its hover ends. It then chooses
one of its K candidates (the env's K nearest devices) and one of the ``speeds_mps``; the wrapper flies it straight
at that device at that speed, stopping on it, slot after slot, until it hovers there, and the UAV decides again
when the hover ends. One ``step`` runs the env's slots until some UAV decides (or the mission ends), so a step
is a decision epoch of a semi-Markov decision process: ``infos[agent]["elapsed_s"]`` is the mission time it took.

Action space (per agent)
    ``Discrete(K S)``: action ``k S + s`` flies to candidate k (nearest first) at ``speeds_mps[s]``; with batteries
    (``battery_j``) one more, ``K S`` (*home*), flies straight to the nearest base at V_MR and lands there, and the UAV
    decides again once it has taken off full. Only the
    agents that decide on a step act on it (``infos[agent]["deciding"]``, and the observation's mask); the
    others' actions are ignored. A candidate another UAV holds, or one an agent earlier in agent order chose on
    the same step, is passed over for the nearest free candidate; ``infos[agent]["choice"]`` is the action
    flown (-1 when no candidate was free and the env's fallback, the nearest untargeted device, was flown to).

Observation space (per agent)
    ``Dict(observation=Box, action_mask=Box(0, 1, (K S,), int8))`` (PettingZoo's masking convention): the mask
    is 0 for the candidates another UAV holds (all 1 when every candidate is held) and, with batteries, for every
    leg the battery cannot fly and still get home: the leg at its speed, a full buffer's hover and the way home
    from the hover's end, up to D_dc off the device (:class:`~marl_uav.envs.batteries.WayHome`, its margin included),
    must fit in what it holds; home is masked only while the battery is full (and some leg is left). The estimate
    ignores interference (a co-channel hover lasts longer), climbing and the devices' moves, which the margin covers. The observation is ``[own (3, 6 with batteries), candidates (K x 9), other UAVs ((N - 1) x 6)]``,
    flat; ``wrapper.observation_shapes`` gives the three parts' shapes, so a policy can read them as sets:

    - own: ``[x/X, y/Y, time left / T]``, then with batteries ``[level / battery_j, (base_x - x)/X, (base_y - y)/Y]``
      to the nearest base;
    - each candidate, nearest first: ``[dx/X, dy/Y, d/diagonal, L/L_max, lambda/lambda_max, fill on arrival,
      bits a second, slots to its disc / 10, held]``: the fill it will have when a UAV at V_max arrives (arrivals
      during the flight, capped at L_max), the data-greedy planner's bits per second of UAV time for it at V_max
      (:func:`bits_a_second`) over the overhead rate, (d - D_dc) / (V_max dt), and 1 if another UAV holds it;
    - each other UAV, in agent order: ``[dx/X, dy/Y, its target's dx/X, dy/Y (from this UAV), busy, hover
      time left / full-buffer upload time]``.

Rewards
    Each agent's env rewards summed over the slots of the step (``infos[agent]["reward_vector"]``: the vectors'
    sum). Train on the env's ``objective: data``: the paper's reward pays hovers, which a chooser farms.

Everything else (the state, ``episode_summary``, the env's attributes) is the env's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo.utils import BaseParallelWrapper

from marl_uav.config import ConfigError, EnvConfig, Validated, param
from marl_uav.envs.batteries import WayHome, nearest_base_offset_m
from marl_uav.envs.uav_network import UAVNetworkEnv
from marl_uav.physics import PowerCurve, channel_gain, uplink_rate_bps

OWN_FEATURES = 3
CANDIDATE_FEATURES = 9
#: Where the data-greedy planner's score sits among a candidate's features.
GREEDY_SCORE = 6
OTHER_FEATURES = 6
#: The own features a battery adds: its level's fraction and the offset to the nearest base.
BATTERY_FEATURES = 3
_STOP_SHORT_M = 1e-3
#: What a UAV is doing, where ``_device`` holds no device: deciding, hovering (it decides once free), flying home.
_DECIDE, _HOVERING, _HOME = -1, -2, -3


def own_features(config: EnvConfig) -> int:
    """How many own features a :class:`Choices` observation starts with under ``config``."""
    return OWN_FEATURES + BATTERY_FEATURES * config.batteries


def straight_arrival(distance_m: NDArray, speed_mps: float, slot_s: float, dc_radius_m: float) -> tuple[NDArray, NDArray]:
    """(flight seconds, horizontal offset in m at which the hover starts) of a UAV flying straight at a device
    ``distance_m`` away at ``speed_mps``, stopping on it: it hovers at the end of the first slot that ends within
    D_dc of the device (SPEC section 1), so a device up to D_dc + V dt away is reached in one slot, at the disc's
    edge rather than overhead."""
    slots = np.maximum(np.ceil((distance_m - dc_radius_m) / (speed_mps * slot_s) - 1e-9), 1.0)
    return slots * slot_s, np.maximum(distance_m - speed_mps * slots * slot_s, 0.0)


def upload_rate_bps(offset_m: NDArray, config: EnvConfig) -> NDArray:
    """The uplink rate (eq 3.12, no interference) to a UAV at ``altitude_m`` hovering ``offset_m`` off its device."""
    gain = channel_gain(np.sqrt(offset_m * offset_m + config.altitude_m ** 2), **config.channel_kwargs())
    return uplink_rate_bps(gain, **config.rate_kwargs())


def overhead_rate_bps(config: EnvConfig) -> float:
    """The uplink rate from directly below the UAV at ``altitude_m``: the best any hover can get (SPEC section 1)."""
    return float(upload_rate_bps(np.zeros(()), config))


def bits_a_second(distance_m: NDArray, fill: NDArray, rate_pps: NDArray, speed_mps: float,
                  config: EnvConfig) -> tuple[NDArray, NDArray]:
    """(bits a second of UAV time, buffer fill on arrival) of flying to devices ``distance_m`` away whose buffers
    hold ``fill`` (of L_max) and grow at ``rate_pps``: the bits on arrival over the flight (:func:`straight_arrival`),
    the upload at the rate of the arrival point and half a slot (a UAV is freed at a slot's end). The data-greedy
    planner's score."""
    cap = config.buffer_capacity_packets
    flight_s, offset_m = straight_arrival(distance_m, speed_mps, config.slot_s, config.dc_radius_m)
    arrival_fill = np.minimum(fill + rate_pps * flight_s / cap, 1.0)
    bits = arrival_fill * config.full_buffer_bits
    return bits / (flight_s + bits / upload_rate_bps(offset_m, config) + 0.5 * config.slot_s), arrival_fill


@dataclass(frozen=True)
class ChoicesConfig(Validated):
    """The speeds a UAV may choose for a leg (:class:`Choices`)."""

    speeds_mps: tuple[float, ...] = param((14.0, 18.0, 20.0), "m/s", "the cruise speeds a UAV chooses among for "
                                          "its flight to the next device (each in (0, max_speed_mps])")

    def _rules(self) -> list[tuple[str, bool, str]]:
        return [("speeds_mps", len(self.speeds_mps) >= 1 and all(v > 0 for v in self.speeds_mps),
                 "must be one or more speeds > 0")]


class Choices(BaseParallelWrapper):
    """Each UAV chooses its next device among its candidates, and its speed; the module docstring is the manual."""

    def __init__(self, env: UAVNetworkEnv, config: ChoicesConfig | None = None) -> None:
        super().__init__(env)
        cfg = env.config
        self.choices = config = config or ChoicesConfig()
        if cfg.association != "learned":
            raise ConfigError(f"association = {cfg.association!r}: Choices needs association 'learned' (the env "
                              "takes each UAV's device from the action's candidate scores)", "association")
        too_fast = [v for v in config.speeds_mps if v > cfg.max_speed_mps]
        if too_fast:
            raise ConfigError(f"speeds_mps = {list(config.speeds_mps)}: {too_fast} exceed max_speed_mps "
                              f"({cfg.max_speed_mps})", "speeds_mps")
        self.config = cfg
        n, k, s = cfg.num_uavs, cfg.candidates_k, len(config.speeds_mps)
        self._k, self._s = k, s
        self._layout = env.action_layout
        self._dim = max(part.stop for part in self._layout.values())
        self.home = cfg.batteries  # the home action exists
        own = own_features(cfg)
        self.observation_shapes = {"own": (own,), "candidates": (k, CANDIDATE_FEATURES),
                                   "others": (n - 1, OTHER_FEATURES)}
        size = own + k * CANDIDATE_FEATURES + (n - 1) * OTHER_FEATURES
        actions = k * s + self.home
        box = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        mask = spaces.Box(0, 1, shape=(actions,), dtype=np.int8)
        self.observation_spaces = {a: spaces.Dict({"observation": box, "action_mask": mask})
                                   for a in env.possible_agents}
        self.action_spaces = {a: spaces.Discrete(actions) for a in env.possible_agents}
        if self.home:
            self.way_home = WayHome(cfg)
            self._far_first = np.linspace(-1.0, 1.0, k)  # candidate scores that rank the farthest first
            curve = PowerCurve(cfg.max_speed_mps, **cfg.rotor_kwargs())
            # A leg's slots cost at most max(P(v), P_hov) each: its last, shorter, slot flies slower than v.
            self._slot_j = np.array([max(curve.at_fraction(v / cfg.max_speed_mps), cfg.hover_power_w) * cfg.slot_s
                                     for v in config.speeds_mps])
        self._top_rate_bps = overhead_rate_bps(cfg)
        self._max_rate_pps = max(max(cfg.arrival_rates_pps), 1e-12)
        self.slots_stepped = 0  # env steps run since construction: the env's sample throughput counts these

    def observation_space(self, agent: str) -> spaces.Dict:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        self.env.reset(seed=seed, options=options)
        n = self.config.num_uavs
        self._device = [_DECIDE] * n  # the device each UAV flies to, or _DECIDE, _HOVERING, _HOME
        self._fallback = [False] * n  # flying to the env's fallback device, which need not be a candidate
        self._speed = [0.0] * n
        self._t = 0.0
        deciding = [True] * n
        infos = {a: self._info(deciding[i], -1, 0.0, np.zeros(4)) for i, a in enumerate(self.possible_agents)}
        return self._observe(deciding), infos

    def step(self, actions: Mapping[str, Any]):
        env, cfg = self.env, self.config
        agents = self.possible_agents
        n = cfg.num_uavs
        flown = self._commit(actions)
        rewards = np.zeros(n)
        vectors = np.zeros((n, 4))
        t0 = env.mission_time_s
        while True:
            candidates = env.candidates
            deciding = self._deciding(candidates)
            if any(deciding):
                break
            _, step_rewards, _, _, infos = env.step(self._env_actions(candidates))
            self.slots_stepped += 1
            for i, a in enumerate(agents):
                rewards[i] += step_rewards[a]
                vectors[i] += infos[a]["reward_vector"]
                if infos[a]["hover_device"] >= 0:
                    self._device[i] = _HOVERING  # it decides once its hover ends
            if _HOME in self._device:  # landed (or already off again, full): it decides once free
                landed, fractions = env.landed, env.battery_fractions
                for i, device in enumerate(self._device):
                    if device == _HOME and (landed[i] or fractions[i] >= 1.0):
                        self._device[i] = _DECIDE
            if not env.agents:
                deciding = [False] * n
                break
        elapsed = env.mission_time_s - t0
        over = not env.agents
        obs = self._observe(deciding)
        infos = {a: self._info(deciding[i], flown[i], elapsed, vectors[i]) for i, a in enumerate(agents)}
        return (obs, dict(zip(agents, rewards.tolist())), dict.fromkeys(agents, False), dict.fromkeys(agents, over),
                infos)

    # ------------------------------------------------------------------ internals
    def _info(self, deciding: bool, choice: int, elapsed_s: float, vector: NDArray) -> dict[str, Any]:
        return {"deciding": deciding, "choice": choice, "elapsed_s": elapsed_s,
                "reward_vector": np.asarray(vector, dtype=np.float32)}

    def _deciding(self, candidates: NDArray[np.int64]) -> list[bool]:
        """Which UAVs decide now: free, with no device to fly to (or one that left their ``candidates``)."""
        busy = self.env.busy.tolist()
        out = []
        for i, device in enumerate(self._device):
            if busy[i] or device == _HOME:
                out.append(False)
            elif device < 0:
                out.append(True)
            else:
                out.append(not self._fallback[i] and device not in candidates[i])
        return out

    def _commit(self, actions: Mapping[str, Any]) -> list[int]:
        """Take each deciding agent's choice, in agent order; returns each agent's action flown (-1: none)."""
        env = self.env
        candidates = env.candidates
        deciding = self._deciding(candidates)
        targets = env.targets.tolist()
        held = {t for i, t in enumerate(targets) if not deciding[i] and t >= 0}  # a grounded UAV holds none (-1)
        flown = [-1] * len(deciding)
        for i, agent in enumerate(self.possible_agents):
            if not deciding[i]:
                continue
            if agent not in actions:
                raise ValueError(f"{agent} decides on this step: actions must hold its choice")
            action = int(actions[agent])
            if not 0 <= action < self._k * self._s + self.home:
                raise ValueError(f"action of {agent} = {action}: must be in [0, {self._k * self._s + self.home})")
            if action == self._k * self._s:  # home
                self._device[i], self._fallback[i], flown[i] = _HOME, False, action
                self._speed[i] = self.way_home.speed_mps
                continue
            k, s = divmod(action, self._s)
            row = candidates[i].tolist()
            if row[k] in held:
                k = next((j for j, d in enumerate(row) if d not in held), -1)
            if k < 0:  # every candidate held: the env's fallback, the nearest untargeted device
                free = np.ones(self.config.num_devices, dtype=bool)
                free[list(held)] = False
                gap = env.device_positions_m - env.uav_positions_m[i]
                d2 = np.where(free, (gap * gap).sum(axis=1), np.inf)
                self._device[i] = int(np.argmin(d2))
            else:
                self._device[i] = row[k]
                flown[i] = k * self._s + s
            self._fallback[i] = k < 0
            held.add(self._device[i])
            self._speed[i] = self.choices.speeds_mps[s]
        return flown

    def _env_actions(self, candidates: NDArray[np.int64]) -> dict[str, NDArray[np.float64]]:
        """Each free UAV flies straight at its device at its speed, stopping on it, its scores choosing it among
        its ``candidates``."""
        env, cfg = self.env, self.config
        pos, dev = env.uav_positions_m, env.device_positions_m
        scores = self._layout["targets"]
        channels = self._layout.get("channels")
        actions = {}
        home = nearest_base_offset_m(pos, env.base_positions_m) if self.home else None
        for i, agent in enumerate(self.possible_agents):
            action = np.zeros(self._dim)
            device = self._device[i]
            if device == _HOME:  # to the base, stopping on it, then at speed 0 it lands
                dx, dy = home[i].tolist()
                distance = math.hypot(dx, dy)
                speed = 0.0 if distance <= cfg.base_radius_m / 2 else min(self._speed[i], distance / cfg.slot_s)
                action[0] = speed / cfg.max_speed_mps
                action[1] = math.atan2(dy, dx) / math.pi
                action[scores] = self._far_first  # the farthest free candidate as the env's target: none met on the way
            elif device >= 0:
                dx, dy = (dev[device] - pos[i]).tolist()
                speed = min(self._speed[i], max(math.hypot(dx, dy) - _STOP_SHORT_M, 0.0) / cfg.slot_s)
                action[0] = speed / cfg.max_speed_mps
                action[1] = math.atan2(dy, dx) / math.pi
                action[scores] = np.where(candidates[i] == device, 1.0, -1.0)
            if channels is not None:
                action[channels.start + i % cfg.num_channels] = 1.0
            actions[agent] = action
        return actions

    def _observe(self, deciding: list[bool]) -> dict[str, dict[str, NDArray]]:
        """Every agent's observation and mask (module docstring), from the env's state."""
        env, cfg = self.env, self.config
        n = cfg.num_uavs
        area = np.array([cfg.area_width_m, cfg.area_height_m])
        pos = env.uav_positions_m
        dev = env.device_positions_m
        cap = cfg.buffer_capacity_packets
        candidates = env.candidates  # (N, K)
        targets = env.targets
        busy = env.busy
        t = env.mission_time_s
        gap = dev[candidates] - pos[:, None, :]  # (N, K, 2)
        distance_m = np.sqrt((gap * gap).sum(axis=2))
        fill = env.buffers_packets[candidates] / cap  # buffers_packets is already capped at L_max
        rate = env.arrival_rates_pps[candidates]
        earned_bps, arrival_fill = bits_a_second(distance_m, fill, rate, cfg.max_speed_mps, cfg)
        slots_to_disc = np.maximum(distance_m - cfg.dc_radius_m, 0.0) / (cfg.max_speed_mps * cfg.slot_s)
        slot = np.arange(n - 1)
        others = slot[None, :] + (slot[None, :] >= np.arange(n)[:, None])  # (N, N - 1): row i skips i
        others_targets = targets[others]
        held = (candidates[:, :, None] == others_targets[:, None, :]).any(axis=2)
        candidate_part = np.stack([gap[..., 0] / area[0], gap[..., 1] / area[1],
                                   distance_m / math.hypot(*area), fill, rate / self._max_rate_pps, arrival_fill,
                                   earned_bps / self._top_rate_bps, slots_to_disc / 10.0, held.astype(np.float64)],
                                  axis=2)
        own = [pos / area, np.full((n, 1), max(1.0 - t / cfg.mission_s, 0.0))]
        if self.home:
            fractions = env.battery_fractions
            own += [fractions[:, None], nearest_base_offset_m(pos, env.base_positions_m) / area]
        parts = [np.concatenate(own, axis=1), candidate_part.reshape(n, -1)]
        if n > 1:
            full_upload_s = cfg.full_buffer_bits / self._top_rate_bps
            hovering = busy & ~env.landed & ~env.lost if self.home else busy  # a grounded UAV has no hover left
            left_s = np.where(hovering, np.maximum(env.hover_end_s - t, 0.0), 0.0) / full_upload_s
            target_xy = np.where(others_targets[..., None] >= 0, dev[others_targets], pos[others])  # grounded: none
            other_part = np.concatenate([(pos[others] - pos[:, None, :]) / area,
                                         (target_xy - pos[:, None, :]) / area,
                                         busy[others].astype(np.float64)[..., None], left_s[others][..., None]], axis=2)
            parts.append(other_part.reshape(n, -1))
        flat = np.concatenate(parts, axis=1).astype(np.float32)
        free = ~held
        free[~free.any(axis=1)] = True  # every candidate held: any choice falls back alike
        masks = np.repeat(free, self._s, axis=1)
        if self.home:
            masks &= self._affordable(distance_m, dev[candidates], fractions * cfg.battery_j)
            # A full battery has no need of home, unless no leg is left either (a battery too small for any).
            masks = np.concatenate([masks, ((fractions < 1.0) | ~masks.any(axis=1))[:, None]], axis=1)
        masks = masks.astype(np.int8)
        return {a: {"observation": flat[i], "action_mask": masks[i]} for i, a in enumerate(self.possible_agents)}

    def _affordable(self, distance_m: NDArray, device_xy_m: NDArray, level_j: NDArray) -> NDArray[np.bool_]:
        """(N, K S): whether each UAV's battery (``level_j`` (N,)) holds each leg to its candidates (``distance_m``,
        ``device_xy_m`` (N, K, ...)) at each speed, a full buffer's hover there and the way home from the device."""
        cfg = self.config
        bases = self.env.base_positions_m
        gap = device_xy_m[:, :, None, :] - bases[None, None, :, :]
        # From where the hover ends: up to D_dc from the device.
        home_j = self.way_home.energy_j(np.sqrt((gap * gap).sum(axis=3)).min(axis=2) + cfg.dc_radius_m)  # (N, K)
        need = []
        for v, slot_j in zip(self.choices.speeds_mps, self._slot_j.tolist()):
            flight_s, offset_m = straight_arrival(distance_m, v, cfg.slot_s, cfg.dc_radius_m)
            hover_s = cfg.full_buffer_bits / upload_rate_bps(offset_m, cfg) + cfg.slot_s
            need.append(flight_s / cfg.slot_s * slot_j + hover_s * cfg.hover_power_w + home_j)
        return np.stack(need, axis=2).reshape(len(level_j), -1) <= level_j[:, None]
