"""What MODDPG and MADDPG share: acting with exploration, storing, the update loop, checkpoints.

A learner sees the env only through what :class:`EnvSpec` takes from the PettingZoo API and the
global state. The trainer hands it finished :class:`Transition` objects: a UAV's transition starts
on a step where it acted and ends on the first step after which it is free again, so the slots a
hovering UAV spends ignoring its actions are folded into one transition with the discounted sum of
their rewards and the matching discount (for N = 1 every transition is one step, discount gamma).

What an action means (the yaw's frame and bound, the speed caps, the area projection) is the env's
moves wrapper's (:class:`marl_uav.envs.wrappers.Moves`): the actors output speed, yaw and the env's
other parts in the wrapper's frame, within its heading limit (none at a limit of 0, where the
wrapper's action has no yaw and :meth:`act` leaves it out), and the replay stores the move the
wrapper reports it flew (``infos[agent]["move"]``), which the trainer hands over as the action.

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
from marl_uav.algos.networks import ACTION_DIM, AsEachAlone
from marl_uav.algos.replay import ReplayBuffer
from marl_uav.multi_objective import NUM_OBJECTIVES, preference_of, sample_preferences


@dataclass(frozen=True)
class EnvSpec:
    """The shapes a learner needs, read from a PettingZoo env with a global state."""

    agents: tuple[str, ...]
    obs_dim: int
    state_dim: int
    weights: tuple[float, ...]
    action_dim: int  # speed and yaw, then what the env's options add (climb, scores): the env's width
    #: The yaw's bound as a fraction of pi (the moves' heading limit); 0: the action space has no yaw part.
    yaw_limit: float = 1.0

    @classmethod
    def of(cls, env: ParallelEnv) -> EnvSpec:
        """The spec of a PettingZoo env that also has ``state_space``, ``config.weights`` and ``action_layout``
        (UAVNetworkEnv, or its :class:`~marl_uav.envs.wrappers.Moves`)."""
        agents = tuple(env.possible_agents)
        space = env.action_space(agents[0])
        yaw = env.action_layout.get("yaw")
        width, yaw_limit = space.shape[0], 0.0
        if yaw is not None:
            yaw_limit = float(space.high[yaw][0])
        return cls(agents, env.observation_space(agents[0]).shape[0], env.state_space.shape[0],
                   tuple(env.config.weights), width + (yaw is None), yaw_limit)


#: Called by a learner under construction with its :meth:`Learner.memory_bytes`; raises to refuse it.
MemoryCheck = Callable[[dict[str, int]], None]


@dataclass
class Transition:
    """One UAV's decision and what followed until it could decide again."""

    obs: np.ndarray  # (obs_dim,)
    action: np.ndarray  # (A,) the move flown (the moves wrapper's infos[agent]["move"])
    reward: np.ndarray  # (4,) discounted sum of reward vectors
    next_obs: np.ndarray
    discount: float  # gamma ** (steps until the UAV decides again)
    # What centralised critics see (None for learners whose critic sees only the UAV's own data):
    state: np.ndarray | None  # global state when it acted
    next_state: np.ndarray | None
    joint_action: np.ndarray | None  # (N, A) every UAV's move on the step it acted
    next_obs_all: np.ndarray | None  # (N, obs_dim) every UAV's observation when it decides again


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
        self.noise = ExplorationNoise(config, spec.yaw_limit)
        extra = spec.action_dim - 2
        self.action_dim = ACTION_DIM[config.yaw_encoding] + extra  # an action as actors output it, critics see it
        self.learning_steps = 0
        self.shared = self._shares_parameters()
        if config.share_parameters and not self.shared:
            raise ValueError(f"share_parameters=True with {self.name}: this learner has no parameter sharing")
        units = 1 if self.shared else self.num_agents
        self.buffers = [ReplayBuffer(config.buffer_size, self._buffer_fields()) for _ in range(units)]  # lazy
        # One core first, so that ``check_memory`` can refuse a learner too large for the machine before the rest
        # (the same draws of the generator as building them all at once).
        self.cores = [DDPGCore(self._policy_dim(), self._critic_dim(), config, self.generator, extra, spec.yaw_limit)]
        if check_memory is not None:
            check_memory(self.memory_bytes(units))
        self.cores += [DDPGCore(self._policy_dim(), self._critic_dim(), config, self.generator, extra, spec.yaw_limit)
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
        """Each agent's action for its observation, with exploration noise when ``explore``: its :meth:`command`
        as :meth:`actions`."""
        return self.actions(self.command(np.stack([observations[a] for a in self.spec.agents]), explore))

    def act_batched(self, observations: np.ndarray) -> np.ndarray:
        """Deterministic actions (B, N, A) for B missions' observations (B, N, obs_dim) (a batched env's, through
        :class:`~marl_uav.envs.BatchedMoves`): each mission's are those :meth:`act` gives it alone without
        exploration, to the last bit: each UAV's own actor over the missions' rows as over one
        (:class:`~marl_uav.algos.networks.AsEachAlone`); one actor shared by the N UAVs, mission by mission (its
        N-row products depend on where the rows lie in memory, so each mission's are copied out as :meth:`act`
        stacks them)."""
        if self.shared:
            commands = np.stack([self.command(mission.copy(), explore=False) for mission in observations])
        else:
            with AsEachAlone():
                commands = self.command(observations, explore=False)
        return np.delete(commands, 1, axis=-1) if self.spec.yaw_limit == 0 else commands

    def actions(self, commands: np.ndarray) -> dict[str, np.ndarray]:
        """Each agent's action of the actors' ``commands`` (N, A): less the yaw where the env's action has none (a
        heading limit of 0)."""
        if self.spec.yaw_limit == 0:
            commands = np.delete(commands, 1, axis=-1)
        return dict(zip(self.spec.agents, commands))

    @torch.inference_mode()
    def command(self, obs: np.ndarray, explore: bool) -> np.ndarray:
        """The actors' actions (..., N, A) for the agents' observations (..., N, obs_dim) (one mission's, or a
        batched env's (B, N, obs_dim)), with exploration noise when ``explore``: speed fraction, yaw fraction (in
        the moves' frame; 0 at a heading limit of 0), the env's other parts."""
        observations = torch.from_numpy(self.condition(obs))
        if self.shared:
            core = self.cores[0]
            actions = core.env_action(core.actor(self.policy_input(observations, torch.arange(self.num_agents))))
            actions = actions.numpy()
        else:
            actions = np.concatenate([core.env_action(core.actor(observations[..., i : i + 1, :])).numpy()
                                      for i, core in enumerate(self.cores)], axis=-2)
        actions = actions.astype(np.float64)
        return self.noise.perturb(actions, self.rng) if explore else actions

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
        if self.conditioned:  # the episode's lambda on every observation the transition holds
            t = replace(t, obs=self.condition(t.obs), next_obs=self.condition(t.next_obs),
                        next_obs_all=None if t.next_obs_all is None else self.condition(t.next_obs_all))
        self.buffers[0 if self.shared else agent].add(**self._row(agent, t))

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
