"""What MODDPG and MADDPG share: acting with exploration, storing, the update loop, checkpoints.

A learner sees the env only through what :class:`EnvSpec` takes from the PettingZoo API and the
global state. The trainer hands it finished :class:`Transition` objects: a UAV's transition starts
on a step where it acted and ends on the first step after which it is free again, so the slots a
hovering UAV spends ignoring its actions are folded into one transition with the discounted sum of
their rewards and the matching discount (for N = 1 every transition is one step, discount gamma).

With ``yaw_encoding: target`` the learner works in its target's frame: the yaw its actors output,
its replay stores and its critics see is measured from the bearing of the UAV's target, which it
reads from the observation's first two entries (the target's offset dx / X, dy / Y). :meth:`act`
turns it into the env's world-frame yaw and :meth:`store` turns the env's actions back; that and the
other shaping of moves (the speed caps, the slot fit, the area projection) are the pure functions of
``moves.py``.

With ``preference: sampled`` the learner is preference-conditioned: :meth:`begin_episode` draws a
preference lambda on the simplex of the three objectives from a Dirichlet, and every observation an
actor or critic sees, and the replay stores, has lambda appended (3 floats after the env's own). A
replayed transition is scalarised with the weights of the lambda it carries
(:func:`marl_uav.multi_objective.weights_of` around the env's w), so one replay holds the experience of
many preferences, each transition teaching its own (nothing relabels it with another lambda);
:meth:`set_preference` fixes lambda for evaluation at any weights.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
import torch
from pettingzoo import ParallelEnv

from marl_uav.algos.ddpg import DDPGConfig, DDPGCore, ExplorationNoise
from marl_uav.algos.moves import (
    aim_at_chosen, fit_to_slots, project_into_area, slot_range_middle, target_bearing, target_reach, turn_yaw,
)
from marl_uav.algos.networks import ACTION_DIM
from marl_uav.algos.replay import ReplayBuffer
from marl_uav.multi_objective import NUM_OBJECTIVES, preference_of, sample_preferences


@dataclass(frozen=True)
class EnvSpec:
    """The shapes a learner needs, read from a PettingZoo env with a global state."""

    agents: tuple[str, ...]
    obs_dim: int
    state_dim: int
    weights: tuple[float, ...]
    action_dim: int  # the env's: speed and yaw, then what its options add (climb, scores)
    #: The area's (X, Y) in metres: the observation's first two entries are the target's offset dx / X, dy / Y.
    target_scale: tuple[float, float]
    #: Metres a UAV flies in one slot at the speed fraction 1 (V_max * slot_s).
    slot_reach_m: float
    #: Horizontal radius D_dc within which a free UAV at the end of a slot starts to hover over its target.
    dc_radius_m: float
    #: Association 'learned': where the action's candidate scores and the observation's candidate features sit
    #: (the env's layouts; the moves aim at the candidate the scores choose); None otherwise.
    target_scores: slice | None = None
    candidates: slice | None = None

    @classmethod
    def of(cls, env: ParallelEnv) -> EnvSpec:
        """The spec of a PettingZoo env that also has ``state_space`` and ``config.weights`` (UAVNetworkEnv)."""
        agents = tuple(env.possible_agents)
        cfg = env.config
        scores, candidates = env.action_layout.get("targets"), env.observation_layout.get("candidates")
        return cls(agents, env.observation_space(agents[0]).shape[0], env.state_space.shape[0], tuple(cfg.weights),
                   env.action_space(agents[0]).shape[0], (cfg.area_width_m, cfg.area_height_m),
                   cfg.max_speed_mps * cfg.slot_s, cfg.dc_radius_m, scores, candidates)


#: Called by a learner under construction with its :meth:`Learner.memory_bytes`; raises to refuse it.
MemoryCheck = Callable[[dict[str, int]], None]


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


class Learner:
    """Base of the multi-agent DDPG learners; subclasses say what the critics see."""

    name = ""
    #: Whether transitions need the global state, the joint action and every UAV's next
    #: observation (a centralised critic); the trainer skips computing them otherwise.
    centralised = True

    def __init__(self, spec: EnvSpec, config: DDPGConfig, seed: int, check_memory: MemoryCheck | None = None) -> None:
        self.spec, self.config = spec, config
        self.num_agents = len(spec.agents)
        # What the critics learn the return of: reward_scale * (w * weight_factors) . r (exactly w . r by default).
        weights = np.multiply(spec.weights, config.weight_factors) if config.weight_factors else spec.weights
        self._reward_weights = torch.tensor(weights, dtype=torch.float32) * config.reward_scale
        #: Whether lambda is an input (preference 'sampled'); the current one is in ``self.preference``.
        self.conditioned = config.preference == "sampled"
        self.preference = preference_of(spec.weights, spec.weights) if self.conditioned else None
        # Of the conditioned weights_of(lambda, w) * factors * scale: the objective part is lambda * this.
        self._objective_weights = NUM_OBJECTIVES * self._reward_weights[:NUM_OBJECTIVES]
        #: Width of a UAV's observation as actors and critics see it and the replay stores it (lambda appended).
        self.obs_dim = spec.obs_dim + (NUM_OBJECTIVES if self.conditioned else 0)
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
        self.buffers = [ReplayBuffer(config.buffer_size, self._buffer_fields()) for _ in range(units)]  # lazy
        # One core first, so that ``check_memory`` can refuse a learner too large for the machine before the rest
        # (the same draws of the generator as building them all at once).
        self.cores = [DDPGCore(self._policy_dim(), self._critic_dim(), config, self.generator, extra)]
        if check_memory is not None:
            check_memory(self.memory_bytes(units))
        self.cores += [DDPGCore(self._policy_dim(), self._critic_dim(), config, self.generator, extra)
                       for _ in range(units - 1)]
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
        return self.obs_dim + (self.num_agents if self.shared else 0)

    def begin_episode(self) -> None:
        """A training episode starts: a preference-conditioned learner draws its lambda (nothing else does)."""
        if self.conditioned:
            self.preference = sample_preferences(self.rng, self.config.preference_concentration)

    def set_preference(self, weights: tuple[float, ...] | np.ndarray) -> None:
        """Act for the preference of ``weights`` (4 reward weights; :func:`~marl_uav.multi_objective.preference_of`
        around the env's w) until the next :meth:`begin_episode`. Only a preference-conditioned learner has one."""
        if not self.conditioned:
            raise ValueError(f"{self.name} was trained for the env's weights {list(self.spec.weights)} (preference "
                             "'fixed'); only a learner with preference 'sampled' acts for other weights")
        self.preference = preference_of(weights, self.spec.weights)

    def condition(self, obs: np.ndarray) -> np.ndarray:
        """Observations (..., obs_dim) as actors and critics see them: with lambda appended when conditioned."""
        if not self.conditioned:
            return obs
        lam = np.broadcast_to(self.preference, (*obs.shape[:-1], NUM_OBJECTIVES))
        return np.concatenate([obs, lam.astype(obs.dtype)], axis=-1)

    def policy_input(self, obs: torch.Tensor, agent: torch.Tensor | int) -> torch.Tensor:
        """The actor's input: the observation, plus the agent's one-hot id when parameters are shared."""
        if not self.shared:
            return obs
        ids = torch.as_tensor(agent).expand(obs.shape[:-1]).long()
        return torch.cat([obs, torch.nn.functional.one_hot(ids, self.num_agents).float()], dim=-1)

    def act(self, observations: dict[str, np.ndarray], explore: bool) -> dict[str, np.ndarray]:
        """Each agent's env action for its observation, with exploration noise when ``explore``: its
        :meth:`command`, then :meth:`shape`."""
        obs = np.stack([observations[a] for a in self.spec.agents])
        return dict(zip(self.spec.agents, self.shape(self.command(obs, explore), obs)))

    @torch.inference_mode()
    def command(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """The actors' actions (N, A) for the agents' observations (N, obs_dim), with exploration noise when
        ``explore``: speed fraction and yaw fraction, in the target's frame with ``yaw_encoding: target``."""
        observations = torch.from_numpy(self.condition(obs))
        if self.shared:
            core = self.cores[0]
            actions = core.env_action(core.actor(self.policy_input(observations, torch.arange(self.num_agents))))
            actions = actions.numpy()
        else:
            actions = np.stack([core.env_action(core.actor(observations[i : i + 1]))[0].numpy()
                                for i, core in enumerate(self.cores)])
        actions = actions.astype(np.float64)
        return self.noise.perturb(actions, self.rng) if explore else actions

    def aimed(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The observations as the move shaping reads their target: under association 'learned', the candidate
        the actions' scores choose on this step (:func:`~marl_uav.algos.moves.aim_at_chosen`); else ``obs``."""
        spec = self.spec
        if spec.target_scores is None:
            return obs
        return aim_at_chosen(obs, actions[..., spec.target_scores], spec.candidates)

    def shape(self, commands: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """The env actions (N, A) of the actors' ``commands`` (:meth:`command`) by the config's move shaping
        (moves.py), in this order: the speed cap (fit_slots or stop_at_target), the target frame turned into
        the world's, the projection into the area (stay_in_area). The target is the one the env flies the
        move to (:meth:`aimed`)."""
        actions = np.array(commands, dtype=np.float64)
        spec = self.spec
        obs = self.aimed(obs, actions)
        if self.config.fit_slots:  # each leg ends at a slot's end; the replay keeps its commands' middle (_add)
            actions[:, 0] = fit_to_slots(actions[:, 0], obs, spec.target_scale, spec.slot_reach_m, spec.dc_radius_m)
        elif self.config.stop_at_target:  # no slot flies past the target; the replay keeps the speed flown
            np.minimum(actions[:, 0], target_reach(obs, spec.target_scale, spec.slot_reach_m), out=actions[:, 0])
        if self.target_frame:
            actions = turn_yaw(actions, target_bearing(obs, spec.target_scale))
        if self.config.stay_in_area:  # no move leaves the area, so none is rejected
            actions = project_into_area(obs, actions, spec.target_scale, spec.slot_reach_m)
        return actions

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
        # The targets the moves were shaped towards (:meth:`aimed`); the replay keeps the observations themselves.
        aim = self.aimed(t.obs, t.action)
        aim_all = None if t.obs_all is None or t.joint_action is None else self.aimed(t.obs_all, t.joint_action)
        if self.config.fit_slots:  # each flown speed as the middle of the commands that fly it
            t = replace(t, action=self._commanded(t.action, aim),
                        joint_action=None if t.joint_action is None else self._commanded(t.joint_action, aim_all))
        if self.target_frame:  # the env's world-frame yaws, measured again from each UAV's target bearing
            scale = self.spec.target_scale
            joint = t.joint_action
            if joint is not None:
                if aim_all is None:
                    raise ValueError("yaw_encoding 'target' with a centralised critic needs Transition.obs_all, every "
                                     "UAV's observation on the step it acted")
                joint = turn_yaw(joint, -target_bearing(aim_all, scale))
            t = replace(t, action=turn_yaw(t.action, -target_bearing(aim, scale)), joint_action=joint)
        if self.conditioned:  # the episode's lambda on every observation the transition holds
            t = replace(t, obs=self.condition(t.obs), next_obs=self.condition(t.next_obs),
                        obs_all=None if t.obs_all is None else self.condition(t.obs_all),
                        next_obs_all=None if t.next_obs_all is None else self.condition(t.next_obs_all))
        self.buffers[0 if self.shared else agent].add(**self._row(agent, t))

    def _commanded(self, actions: np.ndarray, obs: np.ndarray | None) -> np.ndarray:
        if obs is None:
            raise ValueError("fit_slots with a centralised critic needs Transition.obs_all, every UAV's observation "
                             "on the step it acted")
        out = np.array(actions, dtype=np.float64)
        out[..., 0] = slot_range_middle(out[..., 0], obs, self.spec.target_scale, self.spec.slot_reach_m,
                                        self.spec.dc_radius_m)
        return out

    def memory_bytes(self, units: int | None = None) -> dict[str, int]:
        """What the learner holds once its replay is full: ``replay``, every replay's rows (allocated when the
        first transition is stored), ``networks``, every unit's networks and targets with Adam's two moments of each
        trained parameter (float32), and ``replays``, their number. ``units``: of a learner whose first core alone
        is built."""
        units = units or len(self.cores)
        core = sum(4 * p.numel() * (3 if p.requires_grad else 1) for p in self.cores[0].parameters())
        return {"replay": sum(b.nbytes for b in self.buffers), "networks": units * core, "replays": len(self.buffers)}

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

    def scalarise(self, reward_vectors: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        """reward_scale * (w * weight_factors) . r for a batch of reward vectors (B, 4) (the replay stores vectors;
        SPEC section 2): what the critics learn the return of. Conditioned, w is each row's own weights_of(lambda, w),
        lambda being the last 3 entries of its observation ``obs`` (B, obs_dim)."""
        if not self.conditioned:
            return reward_vectors @ self._reward_weights
        lam = obs[:, -NUM_OBJECTIVES:]
        objectives = (reward_vectors[:, :NUM_OBJECTIVES] * lam * self._objective_weights).sum(-1)
        return objectives + reward_vectors[:, NUM_OBJECTIVES] * self._reward_weights[NUM_OBJECTIVES]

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
