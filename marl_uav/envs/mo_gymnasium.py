"""The single-UAV env as an MO-Gymnasium environment: what single-agent multi-objective learners drive.

MO-Gymnasium's API is Gymnasium's with a vector reward and a ``reward_space``; morl-baselines' learners
(CAPQL, ...) scalarise that vector with a weight on the simplex. This adapter gives them the N = 1
system of :class:`~marl_uav.envs.UAVNetworkEnv` unchanged (observation, action, slots, truncation)
and a reward vector of the three objectives in which the shaping term is folded into each::

    reward_i = scale * (3 w_i r_i + w_aux r_aux),   i = dc, eh, ec

with w the env's weights (the anchor of :mod:`marl_uav.multi_objective.preference`). For any lambda on
the simplex, lambda . reward = scale * weights_of(lambda, w) . r: a learner that scalarises with lambda
faces the objective our preference-conditioned learner is scored on at lambda, shaping included (our
tuned learner's critic also applies its ``weight_factors``, a learner-side choice the adapter does not
make), and ``scale`` puts the values where the tuned learner's reward_scale does. ``info["reward_vector"]`` keeps the
env's own 4 components.

Observation: the env's 6 floats. Action: Box([0, -1], [1, 1]), speed and yaw fractions (SPEC section 2), or
the moves wrapper's with ``moves`` (:class:`~marl_uav.envs.wrappers.MovesConfig`: e.g. the speed alone, flown
straight at the target). Termination: never; truncation when the mission time is up. Arguments:
``MOUAVNetworkEnv(config=None, *, scale=1.0, moves=None, **overrides)`` as :class:`~marl_uav.envs.UAVNetworkEnv`,
with ``num_uavs`` 1.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from numpy.typing import NDArray

from marl_uav.config import EnvConfig
from marl_uav.envs.uav_network import UAVNetworkEnv
from marl_uav.envs.wrappers import Moves, MovesConfig
from marl_uav.multi_objective import NUM_OBJECTIVES


class MOUAVNetworkEnv(gymnasium.Env):
    """One UAV, vector reward of the three objectives with the shaping folded in (module docstring)."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, config: EnvConfig | str | None = None, *, scale: float = 1.0, render_mode: str | None = None,
                 moves: MovesConfig | None = None, **overrides: Any) -> None:
        env = UAVNetworkEnv(config, render_mode=render_mode, **overrides)
        self._env = Moves(env, moves)
        if self._env.config.num_uavs != 1:
            raise ValueError(f"num_uavs = {self._env.config.num_uavs}: the MO-Gymnasium adapter is single-agent (1)")
        if not scale > 0:
            raise ValueError(f"scale = {scale}: must be > 0")
        self._agent = self._env.possible_agents[0]
        w = np.asarray(env.reward_weights, dtype=np.float64)
        #: reward = r @ fold: column i is scale * (3 w_i e_i + w_aux e_aux).
        self._fold = np.zeros((NUM_OBJECTIVES + 1, NUM_OBJECTIVES))
        self._fold[np.arange(NUM_OBJECTIVES), np.arange(NUM_OBJECTIVES)] = NUM_OBJECTIVES * w[:NUM_OBJECTIVES]
        self._fold[NUM_OBJECTIVES] = w[NUM_OBJECTIVES]
        self._fold *= scale
        self.observation_space = self._env.observation_space(self._agent)
        self.action_space = self._env.action_space(self._agent)
        self.reward_space = gymnasium.spaces.Box(-np.inf, np.inf, shape=(NUM_OBJECTIVES,), dtype=np.float32)
        self.reward_dim = NUM_OBJECTIVES
        self.render_mode = render_mode

    @property
    def config(self) -> EnvConfig:
        return self._env.config

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """As Gymnasium's: ``seed`` seeds the adapter's generator and the episode; a reset without one plays the
        episode of the generator's next seed, so a learner that resets on its own (CAPQL) stays reproducible."""
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**31))
        obs, infos = self._env.reset(seed=episode_seed, options=options)
        return obs[self._agent], infos[self._agent]

    def step(self, action: NDArray[np.floating]):
        obs, _, terminations, truncations, infos = self._env.step({self._agent: action})
        info = infos[self._agent]
        reward = (info["reward_vector"] @ self._fold).astype(np.float32)
        return obs[self._agent], reward, terminations[self._agent], truncations[self._agent], info

    def render(self) -> NDArray[np.uint8] | None:
        return self._env.render()

    def close(self) -> None:
        self._env.close()

    def episode_summary(self) -> dict[str, dict]:
        """The wrapped env's SPEC section 4 metrics of the episode (UAVNetworkEnv.episode_summary)."""
        return self._env.episode_summary()
