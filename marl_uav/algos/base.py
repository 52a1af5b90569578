"""What MODDPG and MADDPG share: acting with exploration, storing, the update loop, checkpoints.

A learner sees the env only through what :class:`EnvSpec` takes from the PettingZoo API and the
global state. The trainer hands it finished :class:`Transition` objects: a UAV's transition starts
on a step where it acted and ends on the first step after which it is free again, so the slots a
hovering UAV spends ignoring its actions are folded into one transition with the discounted sum of
their rewards and the matching discount (for N = 1 every transition is one step, discount gamma).

With ``yaw_encoding: target`` the learner works in its target's frame: the yaw its actors output,
its replay stores and its critics see is measured from the bearing of the UAV's target, which it
reads from the observation's first two entries (the target's offset dx / X, dy / Y). :meth:`act`
turns it into the env's world-frame yaw and :meth:`store` turns the env's actions back.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch
from pettingzoo import ParallelEnv

from marl_uav.algos.ddpg import DDPGConfig, DDPGCore, ExplorationNoise
from marl_uav.algos.networks import ACTION_DIM
from marl_uav.algos.replay import ReplayBuffer


@dataclass(frozen=True)
class EnvSpec:
    """The shapes a learner needs, read from a PettingZoo env with a global state."""

    agents: tuple[str, ...]
    obs_dim: int
    state_dim: int
    weights: tuple[float, ...]
    action_dim: int = 2  # the env's: speed and yaw, then what its options add (climb, scores)
    #: The area's (X, Y) in metres: the observation's first two entries are the target's offset dx / X, dy / Y.
    target_scale: tuple[float, float] = (1.0, 1.0)
    #: Metres a UAV flies in one slot at the speed fraction 1 (V_max * slot_s).
    slot_reach_m: float = 1.0
    #: Horizontal radius D_dc within which a free UAV at the end of a slot starts to hover over its target.
    dc_radius_m: float = 0.0

    @classmethod
    def of(cls, env: ParallelEnv) -> EnvSpec:
        """The spec of a PettingZoo env that also has ``state_space`` and ``config.weights`` (UAVNetworkEnv)."""
        agents = tuple(env.possible_agents)
        cfg = env.config
        return cls(agents, env.observation_space(agents[0]).shape[0], env.state_space.shape[0], tuple(cfg.weights),
                   env.action_space(agents[0]).shape[0], (cfg.area_width_m, cfg.area_height_m),
                   cfg.max_speed_mps * cfg.slot_s, cfg.dc_radius_m)


@dataclass
class Transition:
    """One UAV's decision and what followed until it could decide again."""

    obs: np.ndarray  # (obs_dim,)
    action: np.ndarray  # (A,) the env action
    reward: np.ndarray  # (4,) discounted sum of reward vectors
    next_obs: np.ndarray
    discount: float  # gamma ** (steps until the UAV decides again)
    # What centralised critics see (None for learners whose critic sees only the UAV's own data):
    state: np.ndarray | None  # global state when it acted
    next_state: np.ndarray | None
    joint_action: np.ndarray | None  # (N, A) every UAV's env action on the step it acted
    next_obs_all: np.ndarray | None  # (N, obs_dim) every UAV's observation when it decides again
    obs_all: np.ndarray | None = None  # (N, obs_dim) every UAV's observation on the step it acted


def chain(transitions: list[Transition]) -> Transition:
    """Consecutive decisions of one UAV as one n-step transition: the rewards summed with the discounts
    between them, the product of the discounts, the first one's start and the last one's end."""
    first, last = transitions[0], transitions[-1]
    reward, discount = np.array(first.reward, dtype=np.float64), first.discount
    for t in transitions[1:]:
        reward = reward + discount * t.reward
        discount *= t.discount
    return replace(first, reward=reward, discount=discount, next_obs=last.next_obs, next_state=last.next_state,
                   next_obs_all=last.next_obs_all)


def target_bearing(obs: np.ndarray, target_scale: tuple[float, float]) -> np.ndarray:
    """Bearing of each UAV's target as a fraction of pi, read from the observations' first two entries
    (dx / X, dy / Y, with ``target_scale`` = (X, Y) in metres); 0 at the target itself (atan2(0, 0))."""
    return np.arctan2(obs[..., 1] * target_scale[1], obs[..., 0] * target_scale[0]) / np.pi


def target_distance_m(obs: np.ndarray, target_scale: tuple[float, float]) -> np.ndarray:
    """Each UAV's horizontal distance to its target, from the observations' first two entries."""
    return np.hypot(obs[..., 0] * target_scale[0], obs[..., 1] * target_scale[1])


def target_reach(obs: np.ndarray, target_scale: tuple[float, float], slot_reach_m: float) -> np.ndarray:
    """The speed fraction (of V_max) that reaches each UAV's target in one slot: its distance / (V_max slot_s)."""
    return target_distance_m(obs, target_scale) / slot_reach_m


#: How far inside the D_dc disc a slot-fitted leg ends, so that the observation's float32 offset cannot leave it
#: just outside (and cost the leg one more slot).
DISC_MARGIN_M = 0.5


def fit_to_slots(speed: np.ndarray, obs: np.ndarray, target_scale: tuple[float, float], slot_reach_m: float,
                 dc_radius_m: float, margin_m: float = DISC_MARGIN_M) -> np.ndarray:
    """Each speed fraction lowered to the least that reaches the target's D_dc disc (``margin_m`` inside its
    edge) in as many whole slots as the speed itself would: k = ceil(l / (v R)) slots for the l metres to the
    disc at R = V_max slot_s metres a slot per unit fraction v, flown at l / (k R). The UAV arrives on the same
    slot as at the commanded speed, flying slower (on less power) and stopping inside the disc's edge instead
    of over the device. Never above ``speed``; a UAV already within ``margin_m`` of the disc flies at most the
    target's distance (the cap of :func:`target_reach`)."""
    to_disc = target_distance_m(obs, target_scale) - dc_radius_m + margin_m  # l, the metres to the disc
    fitted = np.minimum(speed, target_reach(obs, target_scale, slot_reach_m))
    ahead = (to_disc > 0) & (speed > 0)
    legs = to_disc[ahead] / slot_reach_m  # the leg in units of one slot's reach at full speed
    fitted[ahead] = legs / np.ceil(legs / speed[ahead])
    return fitted


def slot_range_middle(speed: np.ndarray, obs: np.ndarray, target_scale: tuple[float, float], slot_reach_m: float,
                      dc_radius_m: float, margin_m: float = DISC_MARGIN_M) -> np.ndarray:
    """Each slot-fitted speed (:func:`fit_to_slots`'s l / (k R)) replaced by the middle of the commanded speeds
    that fly it, [l / (k R), l / ((k - 1) R)) up to V_max (the fraction 1); other speeds unchanged. What the
    replay keeps under ``fit_slots``: an actor that learned to command the fitted speed itself would sit on
    the lower edge of its range, where a command a hair lower costs the leg one more slot."""
    to_disc = target_distance_m(obs, target_scale) - dc_radius_m + margin_m  # l, the metres to the disc
    legs = np.where(to_disc > 0, to_disc, 0.0) / slot_reach_m
    speed = np.asarray(speed, dtype=np.float64)
    slots = np.round(np.divide(legs, speed, out=np.zeros_like(speed), where=speed > 0))
    fitted = (slots >= 1) & np.isclose(speed * slots, legs, rtol=1e-6, atol=0.0)
    low = np.divide(legs, slots, out=np.zeros_like(speed), where=fitted)
    high = np.minimum(np.divide(legs, slots - 1, out=np.ones_like(speed), where=fitted & (slots > 1)), 1.0)
    return np.where(fitted, (low + high) / 2, speed)


#: How far inside the area's edge a projected move ends: the observation's float32 position is off by up to
#: ~1e-5 m (400 m x 6e-8), and a move that the learner ends on the edge itself could end outside in the env.
AREA_MARGIN_M = 0.01


def project_into_area(obs: np.ndarray, actions: np.ndarray, area_m: tuple[float, float], slot_reach_m: float,
                      margin_m: float = AREA_MARGIN_M) -> np.ndarray:
    """Each UAV's move (``actions`` (..., A): speed fraction, world-frame yaw fraction) with its end point
    projected onto the area (``area_m`` = (X, Y), less ``margin_m`` each side), from its position in the
    observations' entries 2 and 3 (x / X, y / Y): a move that would leave slides along the edge instead, one that
    stays is unchanged. Returns the speed and yaw of the projected move, which the env never rejects."""
    width, height = area_m
    x0, y0 = obs[..., 2] * width, obs[..., 3] * height
    step_m = actions[..., 0] * slot_reach_m
    yaw = actions[..., 1] * np.pi
    x_end, y_end = x0 + step_m * np.cos(yaw), y0 + step_m * np.sin(yaw)
    x, y = np.clip(x_end, margin_m, width - margin_m), np.clip(y_end, margin_m, height - margin_m)
    projected = np.array(actions, dtype=np.float64)
    out = (x != x_end) | (y != y_end)  # the moves that would end within margin_m of the edge or beyond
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


class Learner:
    """Base of the multi-agent DDPG learners; subclasses say what the critics see."""

    name = ""
    #: Whether transitions need the global state, the joint action and every UAV's next
    #: observation (a centralised critic); the trainer skips computing them otherwise.
    centralised = True

    def __init__(self, spec: EnvSpec, config: DDPGConfig, seed: int) -> None:
        self.spec, self.config = spec, config
        self.num_agents = len(spec.agents)
        # What the critics learn the return of: reward_scale * (w * weight_factors) . r (exactly w . r by default).
        weights = np.multiply(spec.weights, config.weight_factors) if config.weight_factors else spec.weights
        self._reward_weights = torch.tensor(weights, dtype=torch.float32) * config.reward_scale
        noise_seed, torch_seed = np.random.SeedSequence(seed).spawn(2)
        self.rng = np.random.default_rng(noise_seed)  # exploration noise and replay sampling
        self.generator = torch.Generator().manual_seed(int(torch_seed.generate_state(1)[0]))
        self.noise = ExplorationNoise(config)
        extra = spec.action_dim - 2
        self.action_dim = ACTION_DIM[config.yaw_encoding] + extra  # an action as actors output it, critics see it
        self.learning_steps = 0
        self.target_frame = config.yaw_encoding == "target"
        self.shared = self._shares_parameters()
        if config.share_parameters and not self.shared:
            raise ValueError(f"share_parameters=True with {self.name}: this learner has no parameter sharing")
        units = 1 if self.shared else self.num_agents
        self.cores = [DDPGCore(self._policy_dim(), self._critic_dim(), config, self.generator, extra) for _ in range(units)]
        self.buffers = [ReplayBuffer(config.buffer_size, self._buffer_fields()) for _ in range(units)]
        self._windows: list[list[Transition]] = [[] for _ in spec.agents]  # n-step: each UAV's last decisions

    # --- what subclasses define -------------------------------------------------------------
    def _shares_parameters(self) -> bool:
        return False

    def _critic_dim(self) -> int:
        raise NotImplementedError

    def _buffer_fields(self) -> dict[str, tuple[int, ...]]:
        raise NotImplementedError

    def _row(self, agent: int, t: Transition) -> dict:
        raise NotImplementedError

    def _update_unit(self, unit: int, batch: dict[str, torch.Tensor]) -> tuple[float, float | None]:
        raise NotImplementedError

    # --- shared machinery -------------------------------------------------------------------
    def _policy_dim(self) -> int:
        return self.spec.obs_dim + (self.num_agents if self.shared else 0)

    def policy_input(self, obs: torch.Tensor, agent: torch.Tensor | int) -> torch.Tensor:
        """The actor's input: the observation, plus the agent's one-hot id when parameters are shared."""
        if not self.shared:
            return obs
        ids = torch.as_tensor(agent).expand(obs.shape[:-1]).long()
        return torch.cat([obs, torch.nn.functional.one_hot(ids, self.num_agents).float()], dim=-1)

    @torch.inference_mode()
    def act(self, observations: dict[str, np.ndarray], explore: bool) -> dict[str, np.ndarray]:
        """Each agent's action for its observation, with exploration noise when ``explore``."""
        obs = torch.from_numpy(np.stack([observations[a] for a in self.spec.agents]))
        if self.shared:
            core = self.cores[0]
            actions = core.env_action(core.actor(self.policy_input(obs, torch.arange(self.num_agents)))).numpy()
        else:
            actions = np.stack([core.env_action(core.actor(obs[i : i + 1]))[0].numpy() for i, core in enumerate(self.cores)])
        actions = actions.astype(np.float64)
        if explore:
            actions = self.noise.perturb(actions, self.rng)
        if self.config.fit_slots:  # each leg ends at a slot's end; the replay keeps its commands' middle (_add)
            actions[:, 0] = fit_to_slots(actions[:, 0], obs.numpy(), self.spec.target_scale, self.spec.slot_reach_m,
                                         self.spec.dc_radius_m)
        elif self.config.stop_at_target:  # no slot flies past the target; the replay keeps the speed flown
            reach = target_reach(obs.numpy(), self.spec.target_scale, self.spec.slot_reach_m)
            np.minimum(actions[:, 0], reach, out=actions[:, 0])
        if self.target_frame:
            actions = turn_yaw(actions, target_bearing(obs.numpy(), self.spec.target_scale))
        if self.config.stay_in_area:  # no move leaves the area, so none is rejected
            actions = project_into_area(obs.numpy(), actions, self.spec.target_scale, self.spec.slot_reach_m)
        return dict(zip(self.spec.agents, actions))

    def store(self, agent: int, transition: Transition) -> None:
        """Add a UAV's finished decision; with ``n_step`` > 1 what reaches the replay is the chain of its last
        n decisions, the rest when the episode ends (:meth:`end_episode`)."""
        if self.config.n_step == 1:
            self._add(agent, transition)
            return
        window = self._windows[agent]
        window.append(transition)
        if len(window) == self.config.n_step:
            self._add(agent, chain(window))
            del window[0]

    def end_episode(self) -> None:
        """The episode ended (truncated): every UAV's shorter chains still waiting go to the replay."""
        for agent, window in enumerate(self._windows):
            while window:
                self._add(agent, chain(window))
                del window[0]

    def _add(self, agent: int, transition: Transition) -> None:
        t = transition
        if self.config.fit_slots:  # each flown speed as the middle of the commands that fly it
            t = replace(t, action=self._commanded(t.action, t.obs),
                        joint_action=None if t.joint_action is None else self._commanded(t.joint_action, t.obs_all))
        if self.target_frame:  # the env's world-frame yaws, measured again from each UAV's target bearing
            scale = self.spec.target_scale
            joint = t.joint_action
            if joint is not None:
                if t.obs_all is None:
                    raise ValueError("yaw_encoding 'target' with a centralised critic needs Transition.obs_all, every "
                                     "UAV's observation on the step it acted")
                joint = turn_yaw(joint, -target_bearing(t.obs_all, scale))
            t = replace(t, action=turn_yaw(t.action, -target_bearing(t.obs, scale)), joint_action=joint)
        self.buffers[0 if self.shared else agent].add(**self._row(agent, t))

    def _commanded(self, actions: np.ndarray, obs: np.ndarray | None) -> np.ndarray:
        if obs is None:
            raise ValueError("fit_slots with a centralised critic needs Transition.obs_all, every UAV's observation "
                             "on the step it acted")
        out = np.array(actions, dtype=np.float64)
        out[..., 0] = slot_range_middle(out[..., 0], obs, self.spec.target_scale, self.spec.slot_reach_m,
                                        self.spec.dc_radius_m)
        return out

    def ready(self) -> bool:
        """Whether every replay holds enough transitions to learn (the paper: a full replay)."""
        return all(b.size >= self.config.warmup for b in self.buffers)

    def update(self) -> dict[str, float] | None:
        """One learning step (one per env step): ``updates_per_step`` gradient updates of every unit, then
        one noise decay; the mean losses, or None while the replay warms up."""
        if not self.ready():
            return None
        critic, actor = [], []
        for _ in range(self.config.updates_per_step):
            for unit, buffer in enumerate(self.buffers):
                c, a = self._update_unit(unit, buffer.sample(self.config.batch_size, self.rng))
                critic.append(c)
                if a is not None:
                    actor.append(a)
        self.noise.step()
        self.learning_steps += 1
        if self.config.lr_decay_steps:
            fraction = self.config.lr_fraction(self.learning_steps)
            for core in self.cores:
                core.set_lr_fraction(fraction)
        return {"critic_loss": float(np.mean(critic)), "actor_loss": float(np.mean(actor)) if actor else float("nan")}

    def scalarise(self, reward_vectors: torch.Tensor) -> torch.Tensor:
        """reward_scale * w . r for a batch of reward vectors (the replay stores vectors; SPEC section 2): what the
        critics learn the return of."""
        return reward_vectors @ self._reward_weights

    def state_dict(self) -> dict:
        return {
            "name": self.name,
            "num_agents": self.num_agents,
            "cores": [core.full_state() for core in self.cores],
            "buffers": [b.state_dict() for b in self.buffers],
            "noise_sigma": self.noise.sigma,
            "learning_steps": self.learning_steps,
            "rng": self.rng.bit_generator.state,
            "generator": self.generator.get_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        if state["name"] != self.name or state["num_agents"] != self.num_agents:
            raise ValueError(
                f"checkpoint is for {state['name']} with {state['num_agents']} UAV(s), "
                f"not {self.name} with {self.num_agents}"
            )
        for core, s in zip(self.cores, state["cores"], strict=True):
            core.load_full_state(s)
        for buffer, s in zip(self.buffers, state["buffers"], strict=True):
            buffer.load_state_dict(s)
        self.noise.sigma = float(state["noise_sigma"])
        self.learning_steps = int(state["learning_steps"])
        self.rng.bit_generator.state = state["rng"]
        self.generator.set_state(state["generator"])
