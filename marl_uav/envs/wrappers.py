"""Moves: a PettingZoo ``ParallelEnv`` wrapper that decides what a client's action means before the env flies it.

Moves
=====

``Moves(env, MovesConfig(...))`` wraps a :class:`~marl_uav.envs.UAVNetworkEnv`; every client (our learners,
TorchRL, RLlib, SuperSuit, a user's own loop) steps the wrapper and gets the same moves. With the default
config it hands every action on unchanged. Its options, each applied in this order to every UAV's action:

``frame: target``
    The action's yaw is measured from the bearing of the UAV's target (a fraction of pi): 0 flies straight at
    it. The target is the one the env flies this step's move to (``env.chosen_targets``: under association
    'learned' the candidate the action's scores choose, one another UAV holds passed over).
``heading_limit_deg`` (frame target only)
    The yaw part of the action space is ``[-limit, limit]`` / 180 (out-of-box yaws are clipped); 0 removes
    the yaw part from the action: the UAV flies straight at its target and a client chooses its speed (and
    the env's other parts) alone.
``stop_at_target``
    A speed that would fly past the target in the slot is cut to the one that reaches it.
``fit_slots``
    Each speed is lowered to the least that reaches the target's ``D_dc`` disc (0.5 m inside its edge) in as
    many whole slots as the speed itself would: the UAV arrives on the same slot on less power.
``stay_in_area``
    A move that would leave the area ends 1 cm inside its edge instead (it slides along the edge), so that the
    env rejects none.

Action space (per agent)
    The env's box (``env.action_layout``), with the yaw part bounded by the heading limit or, at a limit of 0,
    removed; ``wrapper.action_layout`` names the wrapper's own slices. Observations, rewards, the state and
    every other attribute are the env's.

Infos
    ``infos[agent]["move"]`` (float64, the env's action width: speed, yaw, then the env's other parts): the
    move the env was handed, expressed in this wrapper's frame (the yaw from the target's bearing under
    ``frame: target``, so a slide along the edge shows as a turn), and under ``fit_slots`` with the middle of
    the speeds that fly the same whole-slot leg instead of the lower edge a learner would otherwise sit on.
    It is what a learner stores as its action: the command that flies what was flown. Zeros at reset, so that
    reset's and every step's infos have the same keys.

Everything is computed from the observation the client saw (float32, as the env hands it out), so a learner
reading the same observation computes the same move. The moves are pure numpy functions over arrays of UAVs
(:func:`fit_to_slots`, :func:`project_into_area`, ...), usable on their own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Mapping, Sequence

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo.utils import BaseParallelWrapper

from marl_uav.config import EnvConfig, Validated, param
from marl_uav.envs.batched import BatchedUAVNetwork
from marl_uav.envs.layouts import TARGET_OFFSET, action_layout, candidate_features, position_m, target_offset_m
from marl_uav.envs.uav_network import UAVNetworkEnv

Frame = Literal["world", "target"]


@dataclass(frozen=True)
class MovesConfig(Validated):
    """What an action means before the env flies it (:class:`Moves`); the defaults hand it on unchanged."""

    frame: Frame = param("world", "", "the action's yaw: 'world' (the env's, the paper's) or 'target' (measured "
                         "from the bearing of the UAV's target: 0 flies straight at it)")
    heading_limit_deg: float = param(180.0, "deg", "with frame 'target': the yaw's bound, at most this far off the "
                                     "target's bearing; 0 removes the yaw from the action (straight at the "
                                     "target, the speed alone chosen); 180 = any heading")
    stop_at_target: bool = param(False, "", "cut each speed that would fly past the target in the slot to the one "
                                 "that reaches it (as the straight line does)")
    fit_slots: bool = param(False, "", "lower each speed to the least that reaches the target's D_dc disc (0.5 m "
                            "inside its edge) in as many whole slots as the speed would: it arrives on the same "
                            "slot on less power (replaces stop_at_target's cap); infos' move keeps the middle of "
                            "the speeds that fly the same leg")
    stay_in_area: bool = param(False, "", "a move that would leave the area ends 1 cm inside its edge instead (its "
                               "end point projected onto the area), so that the env rejects none (a rejected move "
                               "leaves the observation all but unchanged, and a deterministic policy repeats it)")

    def _rules(self) -> list[tuple[str, bool, str]]:
        return [
            ("heading_limit_deg", 0 <= self.heading_limit_deg <= 180, "must be in [0, 180]"),
            ("heading_limit_deg", self.heading_limit_deg == 180 or self.frame == "target",
             f"must be 180 with frame {self.frame!r}: a limit is measured from the target's bearing (frame 'target')"),
            ("stop_at_target", not (self.stop_at_target and self.fit_slots),
             "must be false with fit_slots, whose cap at the D_dc disc replaces it"),
        ]

    @property
    def yaw_limit(self) -> float:
        """heading_limit_deg as a fraction of pi, the unit of the env's yaw."""
        return self.heading_limit_deg / 180.0


# --- the moves, pure numpy over (..., A) actions [speed fraction of V_max, yaw fraction of pi, ...] and the
# observations they were chosen on ---------------------------------------------------------------------------

def target_bearing(obs: NDArray, area_m: tuple[float, float]) -> NDArray:
    """Bearing of each UAV's target as a fraction of pi, from the observation's target offset (``area_m`` = (X, Y));
    0 at the target itself (atan2(0, 0))."""
    offset = target_offset_m(obs, area_m)
    return np.arctan2(offset[..., 1], offset[..., 0]) / np.pi


def target_distance_m(obs: NDArray, area_m: tuple[float, float]) -> NDArray:
    """Each UAV's horizontal distance to its target, from the observation's target offset."""
    offset = target_offset_m(obs, area_m)
    return np.hypot(offset[..., 0], offset[..., 1])


def target_reach(obs: NDArray, area_m: tuple[float, float], slot_reach_m: float) -> NDArray:
    """The speed fraction (of V_max) that reaches each UAV's target in one slot: its distance / (V_max slot_s)."""
    return target_distance_m(obs, area_m) / slot_reach_m


#: How far inside the D_dc disc a slot-fitted leg ends, so that the observation's float32 offset cannot leave it
#: just outside (and cost the leg one more slot).
DISC_MARGIN_M = 0.5


def disc_legs(obs: NDArray, area_m: tuple[float, float], slot_reach_m: float, dc_radius_m: float) -> NDArray:
    """Each UAV's way to its target's D_dc disc (``DISC_MARGIN_M`` inside its edge), l, in units of one slot's reach
    at full speed R = V_max slot_s: l / R, so that a speed fraction v takes ceil(l / (R v)) whole slots to it;
    0 or less inside the disc."""
    return (target_distance_m(obs, area_m) - dc_radius_m + DISC_MARGIN_M) / slot_reach_m


def fit_to_slots(speed: NDArray, obs: NDArray, area_m: tuple[float, float], slot_reach_m: float,
                 dc_radius_m: float) -> NDArray:
    """Each speed fraction lowered to the least that reaches the target's D_dc disc (``DISC_MARGIN_M`` inside its
    edge) in as many whole slots as the speed itself would: k = ceil(l / (v R)) slots for the l metres to the
    disc at R = V_max slot_s metres a slot per unit fraction v, flown at l / (k R). Never above ``speed``; a UAV
    already within ``DISC_MARGIN_M`` of the disc flies at most the target's distance (:func:`target_reach`)."""
    legs = disc_legs(obs, area_m, slot_reach_m, dc_radius_m)
    fitted = np.minimum(speed, target_reach(obs, area_m, slot_reach_m))
    ahead = (legs > 0) & (speed > 0)
    fitted[ahead] = legs[ahead] / np.ceil(legs[ahead] / speed[ahead])
    return fitted


def slot_range_middle(speed: NDArray, obs: NDArray, area_m: tuple[float, float], slot_reach_m: float,
                      dc_radius_m: float) -> NDArray:
    """Each slot-fitted speed (:func:`fit_to_slots`'s l / (k R)) replaced by the middle of the speeds that fly it,
    [l / (k R), l / ((k - 1) R)) up to V_max (the fraction 1); other speeds unchanged. A learner that stored the
    fitted speed itself would learn to sit on the lower edge of its range, where a hair less costs a slot."""
    legs = np.maximum(disc_legs(obs, area_m, slot_reach_m, dc_radius_m), 0.0)
    speed = np.asarray(speed, dtype=np.float64)
    slots = np.round(np.divide(legs, speed, out=np.zeros_like(speed), where=speed > 0))
    fitted = (slots >= 1) & np.isclose(speed * slots, legs, rtol=1e-6, atol=0.0)
    low = np.divide(legs, slots, out=np.zeros_like(speed), where=fitted)
    high = np.minimum(np.divide(legs, slots - 1, out=np.ones_like(speed), where=fitted & (slots > 1)), 1.0)
    return np.where(fitted, (low + high) / 2, speed)


#: How far inside the area's edge a projected move ends: the observation's float32 position is off by up to
#: ~1e-5 m (400 m x 6e-8), and a move ended on the edge itself could end outside in the env.
AREA_MARGIN_M = 0.01


def project_into_area(obs: NDArray, actions: NDArray, area_m: tuple[float, float], slot_reach_m: float) -> NDArray:
    """Each UAV's move (``actions`` (..., A), world-frame yaw) with its end point projected onto the area (less
    ``AREA_MARGIN_M`` each side), from the observation's position: a move that would leave slides along the edge
    instead, one that stays is unchanged. Returns the speed and yaw of the projected move, which the env never
    rejects."""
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


def aim_at(obs: NDArray, chosen: NDArray[np.int64], candidates: NDArray[np.int64], config: EnvConfig) -> NDArray:
    """Association 'learned': observations (N, D) whose target offset is that of each UAV's ``chosen`` device (N,),
    read from the observation's own features of that candidate (``candidates`` (N, K): the devices it observed,
    nearest first); a UAV whose chosen device is none of its candidates keeps its offset. Under 'learned' the env
    takes a free UAV's target from its action's scores on the step it acts, while the observation's offset is to
    the target chosen on the step before: a move is shaped towards the new one."""
    match = candidates == chosen[:, None]
    rows = np.flatnonzero(match.any(axis=1))
    slot = match.argmax(axis=1)
    aimed = np.array(obs, copy=True)
    aimed[rows, TARGET_OFFSET] = candidate_features(obs, config)[rows, slot[rows], :2]
    return aimed


def turn_yaw(actions: NDArray, by: NDArray) -> NDArray:
    """``actions`` (..., A) with the yaw fraction (index 1) turned by ``by`` (a fraction of pi), wrapped into [-1, 1)."""
    turned = np.array(actions, dtype=np.float64)
    turned[..., 1] = np.remainder(turned[..., 1] + by + 1.0, 2.0) - 1.0
    return turned


class _Shaper:
    """What :class:`Moves` and :class:`BatchedMoves` share: the wrapper's action box and layout, and the shaping of
    arrays of UAVs' actions."""

    def __init__(self, env_config: EnvConfig, box: spaces.Box, layout: Mapping[str, slice], config: MovesConfig
                 ) -> None:
        self.config = config
        self.area_m = (env_config.area_width_m, env_config.area_height_m)
        self.slot_reach_m = env_config.max_speed_mps * env_config.slot_s
        self.dc_radius_m = env_config.dc_radius_m
        self.target_frame = config.frame == "target"
        self.yaw_limit = config.yaw_limit
        self.no_yaw = self.target_frame and config.heading_limit_deg == 0
        self.learned = "targets" in layout
        self.width = int(box.shape[0])
        low, high = box.low.copy(), box.high.copy()
        low[1], high[1] = -self.yaw_limit, self.yaw_limit
        keep = np.arange(self.width) != 1 if self.no_yaw else np.ones(self.width, dtype=bool)
        self.action_space = spaces.Box(low[keep], high[keep], dtype=np.float32)
        self.action_layout = {name: _without_yaw(part) if self.no_yaw else part
                              for name, part in layout.items() if not (self.no_yaw and name == "yaw")}
        self.shapes = self.target_frame or config.fit_slots or config.stop_at_target or config.stay_in_area

    def widen(self, actions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Actions (..., A') in the wrapper's box as the env's width (..., A) (the yaw 0 inserted where the wrapper
        has none), the yaw clipped to the heading limit."""
        if self.no_yaw:
            return np.insert(actions, 1, 0.0, axis=-1)
        if self.yaw_limit < 1.0:
            actions = actions.copy()
            actions[..., 1] = np.clip(actions[..., 1], -self.yaw_limit, self.yaw_limit)
        return actions

    def shape(self, obs: NDArray, flown: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The moves flown (M, A) and their record in the wrapper's frame (infos' ``move``) for the widened actions
        ``flown`` (M, A, changed in place) chosen on ``obs`` (M, D), each row's target offset that of the target
        its move flies to."""
        config, area, reach, dc = self.config, self.area_m, self.slot_reach_m, self.dc_radius_m
        if config.fit_slots:
            flown[:, 0] = fit_to_slots(flown[:, 0], obs, area, reach, dc)
        elif config.stop_at_target:
            np.minimum(flown[:, 0], target_reach(obs, area, reach), out=flown[:, 0])
        bearing = target_bearing(obs, area) if self.target_frame else None
        if bearing is not None:
            flown = turn_yaw(flown, bearing)
        if config.stay_in_area:
            flown = project_into_area(obs, flown, area, reach)
        moves = np.array(flown)
        if config.fit_slots:
            moves[:, 0] = slot_range_middle(moves[:, 0], obs, area, reach, dc)
        if bearing is not None:
            moves = turn_yaw(moves, -bearing)
        return flown, moves


class Moves(BaseParallelWrapper):
    """The env with its actions shaped by ``config`` (:class:`MovesConfig`); the module docstring is the manual."""

    def __init__(self, env: UAVNetworkEnv, config: MovesConfig | None = None) -> None:
        super().__init__(env)
        self.moves_config = config = config or MovesConfig()
        agent = env.possible_agents[0]
        self._shaper = shaper = _Shaper(env.config, env.action_space(agent), env.action_layout, config)
        self.action_spaces = {a: shaper.action_space for a in env.possible_agents}
        self.action_layout = shaper.action_layout
        self._obs: dict[str, NDArray[np.float32]] = {}

    def action_space(self, agent: str) -> spaces.Box:
        if agent not in self.action_spaces:
            raise ValueError(f"unknown agent {agent!r}; agents are {self.possible_agents}")
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        observations, infos = self.env.reset(seed=seed, options=options)
        for info in infos.values():
            info["move"] = np.zeros(self._shaper.width)  # none yet: every step's infos have the same keys as reset's
        self._obs = observations
        return observations, infos

    def step(self, actions: Mapping[str, Any]):
        env_actions, moves = self._shape(actions)
        observations, rewards, terminations, truncations, infos = self.env.step(env_actions)
        for agent, move in moves.items():
            infos[agent]["move"] = move
        self._obs = observations
        return observations, rewards, terminations, truncations, infos

    def env_actions(self, actions: Mapping[str, Any]) -> dict[str, NDArray[np.float64]]:
        """The env's actions (world frame, capped, projected) that :meth:`step` would hand it for ``actions`` now;
        it changes nothing."""
        return self._shape(actions)[0]

    def chosen_targets(self, actions: Mapping[str, Any]) -> NDArray[np.int64]:
        """(N,) the target device each UAV flies this step's move to (the env's ``chosen_targets`` of the actions
        as the env receives them)."""
        return self.env.chosen_targets(self._widen(actions))

    # ------------------------------------------------------------------ the shaping
    def _widen(self, actions: Mapping[str, Any]) -> dict[str, NDArray[np.float64]]:
        """Each live agent's action as an env-width float64 array (the yaw 0 inserted where the wrapper has none),
        its yaw clipped to the heading limit."""
        if not self.env.agents:
            raise ValueError("step() needs an episode in progress: call reset() first")
        unknown = sorted(set(actions) - set(self.possible_agents))
        if unknown:
            raise ValueError(f"actions for unknown agent(s) {unknown}; agents are {self.possible_agents}")
        wide: dict[str, NDArray[np.float64]] = {}
        expected = self._shaper.action_space.shape
        for agent in self.env.agents:
            if agent not in actions:
                raise ValueError(f"no action for {agent}: every live agent acts on each step")
            action = np.asarray(actions[agent], dtype=np.float64)
            if action.shape != expected:
                raise ValueError(f"action of {agent}: shape {action.shape}, expected {expected} "
                                 "(this wrapper's action_space)")
            wide[agent] = self._shaper.widen(action)
        return wide

    def _shape(self, actions: Mapping[str, Any]) -> tuple[dict[str, NDArray[np.float64]], dict[str, NDArray[np.float64]]]:
        wide = self._widen(actions)
        agents = list(wide)
        if not (agents and self._shaper.shapes):
            return wide, {a: action.copy() for a, action in wide.items()}
        obs = np.stack([self._obs[a] for a in agents])
        if self._shaper.learned:
            obs = aim_at(obs, self.env.chosen_targets(wide), self.env.candidates, self.env.config)
        flown, moves = self._shaper.shape(obs, np.stack([wide[a] for a in agents]))
        return dict(zip(agents, flown)), dict(zip(agents, moves))


class BatchedMoves:
    """:class:`Moves` over the B missions of a :class:`~marl_uav.envs.BatchedUAVNetwork`: actions (B, N, A') in
    the wrapper's box (``single_action_space``), each mission's moves those :class:`Moves` makes on the PettingZoo
    env, to the last bit; ``infos["move"]`` (B, N, A). Every other attribute is the core's."""

    def __init__(self, env: BatchedUAVNetwork, config: MovesConfig | None = None) -> None:
        self.env = env
        self.moves_config = config = config or MovesConfig()
        self._shaper = shaper = _Shaper(env.config, env.single_action_space, action_layout(env.config), config)
        self.single_action_space = shaper.action_space
        self.action_layout = shaper.action_layout
        self._obs = np.zeros((env.num_envs, env.config.num_uavs) + env.single_observation_space.shape, np.float32)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self.env, name)

    def reset(self, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        infos["move"] = np.zeros(self._obs.shape[:2] + (self._shaper.width,))
        self._obs = obs
        return obs, infos

    def step(self, actions: NDArray[np.floating]) -> tuple[Any, ...]:
        flown, moves = self._shape(actions)
        obs, rewards, terminations, truncations, infos = self.env.step(flown)
        infos["move"] = moves
        self._obs = obs
        return obs, rewards, terminations, truncations, infos

    def env_actions(self, actions: NDArray[np.floating]) -> NDArray[np.float64]:
        """The core's actions (B, N, A) that :meth:`step` would hand it for ``actions`` now; it changes nothing."""
        return self._shape(actions)[0]

    def _shape(self, actions: NDArray[np.floating]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        b, n = self._obs.shape[:2]
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (b, n) + self._shaper.action_space.shape:
            raise ValueError(f"actions must have shape {(b, n) + self._shaper.action_space.shape} (missions, UAVs, "
                             f"this wrapper's action), got {actions.shape}")
        wide = self._shaper.widen(actions)
        if not self._shaper.shapes:
            return wide, wide.copy()
        obs = self._obs.reshape(b * n, -1)
        if self._shaper.learned:
            chosen = self.env.chosen_targets(wide).reshape(b * n)
            obs = aim_at(obs, chosen, self.env.candidates.reshape(b * n, -1), self.env.config)
        flown, moves = self._shaper.shape(obs, wide.reshape(b * n, -1).copy())
        return flown.reshape(wide.shape), moves.reshape(wide.shape)


def _without_yaw(part: slice) -> slice:
    """A layout slice of the env's action, in the wrapper's action that has no yaw (index 1)."""
    return part if part.stop <= 1 else slice(part.start - 1, part.stop - 1)


def make_moves(env: UAVNetworkEnv, config: MovesConfig | Mapping[str, Any] | None = None) -> Moves:
    """``Moves(env, config)``, the config also as a mapping of :class:`MovesConfig` fields."""
    if config is not None and not isinstance(config, MovesConfig):
        config = MovesConfig(**config)
    return Moves(env, config)
