"""The DDPG core that MODDPG and MADDPG share: hyperparameters, exploration, networks, losses.

Every hyperparameter is one field of :class:`DDPGConfig`; the defaults are Algorithm 1 of the
thesis (SPEC section 2). TD3's three changes (twin critics, target-policy smoothing, delayed actor
updates) are options of the same core. :class:`DDPGCore` holds one actor, its critic(s) and the
target copies, and knows the two losses; the algorithms only decide what the critic sees.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from marl_uav.algos.networks import Actor, Critic, YawEncoding, decode_action, encode_action
from marl_uav.config import Validated, param


Preference = Literal["fixed", "sampled"]


@dataclass(frozen=True)
class DDPGConfig(Validated):
    """Hyperparameters of the learners. Defaults are the paper's MODDPG (Algorithm 1)."""

    gamma: float = param(0.9, "", "discount factor")
    n_step: int = param(1, "decisions", "critic targets bootstrap after this many of a UAV's decisions (n-step "
                        "returns; 1 = the paper's one-step target)")
    reward_scale: float = param(1.0, "", "the critic learns the return of reward_scale * w . r: with the paper's "
                                "weights w . r is about -650 a step and Q about -6500, which Adam at 1e-3 takes "
                                "long to reach (the policy is the same for any scale > 0)")
    weight_factors: tuple[float, ...] = param((), "", "4 factors on the env's w = [w_dc, w_eh, w_ec, w_aux]: the "
                                              "learner scalarises its replay with w * factors, evaluation keeps w "
                                              "(the objective); () = w itself. A discounting learner undervalues "
                                              "what lies far ahead, and a smaller w_ec factor can put its optimum "
                                              "where the episode return's is")
    buffer_size: int = param(8000, "transitions", "replay capacity (per agent without sharing)")
    batch_size: int = param(64, "transitions", "minibatch size")
    actor_lr: float = param(1e-3, "", "Adam learning rate of the actor")
    critic_lr: float = param(1e-3, "", "Adam learning rate of the critic")
    lr_decay_steps: int = param(0, "learning steps", "actor_lr and critic_lr fall linearly over this many learning "
                                "steps to lr_final_fraction of themselves, then stay there; 0 = constant (paper)")
    lr_final_fraction: float = param(0.1, "", "with lr_decay_steps: the learning rates' last fraction of their start")
    tau: float = param(0.001, "", "soft target update rate")
    learning_starts: int = param(0, "transitions", "replay size before learning; 0 = when the replay is full (paper)")
    noise_sigma: float = param(2.0, "", "initial std of the Gaussian exploration noise on actions")
    noise_decay: float = param(0.9999, "", "noise std is multiplied by this after each learning step (env step "
                                "that learns), however many updates it makes")
    noise_floor: float = param(0.1, "", "lowest noise std")
    actor_hidden: tuple[int, ...] = param((400, 300), "units", "actor trunk widths")
    actor_head: int = param(300, "units", "width of each of the actor's two heads")
    yaw_encoding: YawEncoding = param("angle", "", "actor's yaw: 'angle' (paper: tanh, a fraction of pi) or 'vector' "
                                      "(unit (cos, sin), no seam at +-180 deg); measured in the frame of the env's "
                                      "moves (moves.frame), bounded by their heading limit")
    critic_hidden: tuple[int, ...] = param((400, 300), "units", "critic widths")
    layer_norm: bool = param(False, "", "layer-normalise every hidden layer of actors and critics before its ReLU")
    twin_critics: bool = param(False, "", "TD3: two critics, bootstrap from the smaller; they train on the sum of "
                               "their TD losses (logged as critic_loss) with one optimiser, as in TD3")
    target_noise: float = param(0.0, "", "TD3: std of target-policy smoothing noise (0 = off)")
    target_noise_clip: float = param(0.5, "", "TD3: smoothing noise is clipped to +- this")
    policy_delay: int = param(1, "updates", "TD3: update actor and targets every this many critic updates")
    grad_clip_norm: float = param(0.0, "", "clip the gradient norm of the actor, and of the critics (both together "
                                  "with twin_critics), to this (0 = off)")
    updates_per_step: int = param(1, "", "gradient updates of each network per learning step, i.e. per env step "
                                  "(update-to-data ratio)")
    share_parameters: bool = param(False, "", "MADDPG: one actor and critic for all UAVs, fed a one-hot id")
    preference: Preference = param("fixed", "", "'fixed': learn the env's weights w (paper); 'sampled': a "
                                   "preference-conditioned learner: each episode draws a preference lambda on the "
                                   "simplex of the three objectives (multi_objective.preference), actors and critics "
                                   "take it as input, and each replayed transition is scalarised with its own "
                                   "episode's weights; evaluation sets lambda from any weights")
    preference_concentration: float = param(1.0, "", "with preference 'sampled': the symmetric Dirichlet's "
                                            "concentration (1 = uniform on the simplex; larger = nearer the centre, "
                                            "the env's w)")

    def _rules(self) -> list[tuple[str, bool, str]]:
        positive = ["gamma", "reward_scale", "preference_concentration", "buffer_size", "batch_size", "actor_lr", "critic_lr", "tau", "actor_head",
                    "policy_delay", "updates_per_step", "n_step"]
        rules = [(n, getattr(self, n) > 0, "must be > 0") for n in positive]
        rules += [(n, getattr(self, n) >= 0, "must be >= 0") for n in
                  ("lr_decay_steps", "learning_starts", "noise_sigma", "noise_floor", "target_noise", "target_noise_clip", "grad_clip_norm")]
        rules += [
            ("gamma", self.gamma < 1, "must be < 1: episodes are truncated, never terminated"),
            ("tau", self.tau <= 1, "must be <= 1"),
            ("lr_final_fraction", 0 <= self.lr_final_fraction <= 1, "must be in [0, 1]"),
            ("noise_decay", 0 < self.noise_decay <= 1, "must be in (0, 1]"),
            ("noise_floor", self.noise_floor <= self.noise_sigma, f"must be <= noise_sigma ({self.noise_sigma}): "
             "the noise decays down to its floor"),
            ("learning_starts", self.learning_starts <= self.buffer_size, "must be <= buffer_size"),
            ("weight_factors", len(self.weight_factors) in (0, 4) and all(map(math.isfinite, self.weight_factors)),
             "must be () or 4 finite factors, on [w_dc, w_eh, w_ec, w_aux]"),
            ("batch_size", self.batch_size <= self.buffer_size, "must be <= buffer_size"),
            ("actor_hidden", len(self.actor_hidden) >= 1 and min(self.actor_hidden) > 0, "must be one or more widths > 0"),
            ("critic_hidden", len(self.critic_hidden) >= 1 and min(self.critic_hidden) > 0, "must be one or more widths > 0"),
        ]
        return rules

    def lr_fraction(self, learning_steps: int) -> float:
        """The fraction of actor_lr and critic_lr in use after ``learning_steps`` (1 without a decay)."""
        if not self.lr_decay_steps:
            return 1.0
        progress = min(learning_steps / self.lr_decay_steps, 1.0)
        return 1.0 - (1.0 - self.lr_final_fraction) * progress

    @property
    def warmup(self) -> int:
        """Replay size at which learning starts."""
        return self.learning_starts or self.buffer_size


def limit_action(env_action: torch.Tensor, encoding: YawEncoding, yaw_limit: float = 1.0) -> torch.Tensor:
    """A perturbed action brought back into the box: clipped (paper), or with the vector encoding the
    yaw wrapped around the circle, which has no edge there; with a ``yaw_limit`` < 1 (a fraction of pi,
    the moves' heading limit) the yaw is clipped to +- it."""
    speed = env_action[..., :1].clamp(0.0, 1.0)
    if yaw_limit < 1.0:
        yaw = env_action[..., 1:2].clamp(-yaw_limit, yaw_limit)
    elif encoding == "angle":
        yaw = env_action[..., 1:2].clamp(-1.0, 1.0)
    else:
        yaw = torch.remainder(env_action[..., 1:2] + 1.0, 2.0) - 1.0
    return torch.cat([speed, yaw, env_action[..., 2:].clamp(-1.0, 1.0)], dim=-1)


def adam_step(optimizer: torch.optim.Adam) -> None:
    """``optimizer.step()`` of a fused, one-group CPU Adam without the Python bookkeeping around its
    kernels, which cost about a twentieth of a learning step: the same two kernels that
    ``torch.optim.Adam`` calls, on its own state, so results and checkpoints are unchanged."""
    group = optimizer.param_groups[0]
    params = group["params"]
    states = [optimizer.state[p] for p in params]
    grads = [p.grad for p in params]
    # Options this shortcut does not implement (``decoupled_weight_decay`` is absent from older torch) go through step().
    plain = group.get("fused") and not (group["amsgrad"] or group["maximize"] or group.get("decoupled_weight_decay"))
    if not plain or any(g is None for g in grads) or any(not s for s in states):  # the first step creates the state
        optimizer.step()
        return
    steps = [s["step"] for s in states]
    torch._foreach_add_(steps, 1)
    beta1, beta2 = group["betas"]
    torch._fused_adam_(
        params, grads, [s["exp_avg"] for s in states], [s["exp_avg_sq"] for s in states], [], steps,
        amsgrad=False, lr=group["lr"], beta1=beta1, beta2=beta2, weight_decay=group["weight_decay"],
        eps=group["eps"], maximize=False, grad_scale=None, found_inf=None,
    )


class ExplorationNoise:
    """Gaussian noise N(0, sigma^2) on each component of the action (speed, yaw, the env's other parts);
    sigma decays per learning step. The noise is the same for both yaw encodings; only where it is
    brought back differs. ``yaw_limit``: the yaw's bound as a fraction of pi (the moves' heading limit)."""

    def __init__(self, config: DDPGConfig, yaw_limit: float = 1.0) -> None:
        self.sigma = config.noise_sigma
        self._decay, self._floor = config.noise_decay, config.noise_floor
        self._encoding, self._yaw_limit = config.yaw_encoding, yaw_limit
        self._box: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # the box's corners, per action width

    def perturb(self, env_action: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        noisy = env_action + rng.normal(0.0, self.sigma, size=env_action.shape)
        if self._encoding == "angle":
            width = noisy.shape[-1]
            box = self._box.get(width)
            if box is None:  # speed in [0, 1], the yaw within its limit, every other part in [-1, 1]
                low, high = np.array([0.0] + [-1.0] * (width - 1)), np.ones(width)
                low[1], high[1] = -self._yaw_limit, self._yaw_limit
                box = self._box[width] = (low, high)
            return np.clip(noisy, *box)
        return limit_action(torch.from_numpy(noisy), self._encoding, self._yaw_limit).numpy()

    def step(self) -> None:
        self.sigma = max(self.sigma * self._decay, self._floor)


class DDPGCore(nn.Module):
    """One actor, its critic(s), their targets and optimisers, and the DDPG/TD3 updates.

    Actions inside the core are as the actor outputs them (see
    :func:`~marl_uav.algos.networks.encode_action`); :meth:`critic_action` and :meth:`env_action`
    translate from and to the env's actions, which the replay stores.
    """

    def __init__(self, obs_dim: int, critic_input_dim: int, config: DDPGConfig, generator: torch.Generator,
                 extra_actions: int = 0, yaw_limit: float = 1.0) -> None:
        super().__init__()
        self.config, self.yaw_limit = config, yaw_limit
        norm = config.layer_norm
        self.actor = Actor(obs_dim, config.actor_hidden, config.actor_head, generator, config.yaw_encoding, extra_actions,
                           norm, yaw_limit)
        self.critics = nn.ModuleList(
            Critic(critic_input_dim, config.critic_hidden, generator, norm) for _ in range(2 if config.twin_critics else 1)
        )
        self.actor_target = Actor(obs_dim, config.actor_hidden, config.actor_head, generator, config.yaw_encoding,
                                  extra_actions, norm, yaw_limit)
        self.critics_target = nn.ModuleList(
            Critic(critic_input_dim, config.critic_hidden, generator, norm) for _ in self.critics
        )
        self.actor_target.load_state_dict(self.actor.state_dict())
        self.critics_target.load_state_dict(self.critics.state_dict())
        for p in [*self.actor_target.parameters(), *self.critics_target.parameters()]:
            p.requires_grad_(False)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, fused=True)
        self.critic_optimizer = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr, fused=True)
        self.critic_updates = 0
        # Parameter lists, gathered once: walking the module tree for them took a tenth of a step.
        self._actor_params = list(self.actor.parameters())
        self._critic_params = list(self.critics.parameters())
        self._soft_update_pairs = (
            [*self.actor_target.parameters(), *self.critics_target.parameters()],
            self._actor_params + self._critic_params,
        )

    def critic_action(self, env_action: torch.Tensor) -> torch.Tensor:
        """Env actions (..., A), e.g. from the replay, as the critic sees them."""
        return encode_action(env_action, self.config.yaw_encoding)

    def env_action(self, action: torch.Tensor) -> torch.Tensor:
        """The env action (..., A) of an actor output."""
        return decode_action(action, self.config.yaw_encoding)

    @torch.no_grad()
    def target_action(self, next_obs: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
        """mu'(next_obs), with TD3's clipped smoothing noise (on the env action) when ``target_noise`` > 0."""
        action = self.actor_target(next_obs)
        if self.config.target_noise > 0:
            env_action = self.env_action(action)
            noise = torch.randn(env_action.shape, generator=generator) * self.config.target_noise
            clip = self.config.target_noise_clip
            noisy = env_action + noise.clamp(-clip, clip)
            action = self.critic_action(limit_action(noisy, self.config.yaw_encoding, self.yaw_limit))
        return action

    def update_critic(
        self, critic_input: torch.Tensor, next_critic_input: torch.Tensor, reward: torch.Tensor, discount: torch.Tensor
    ) -> float:
        """One step on the TD loss (Q - y)^2, y = r + discount * min_k Q'_k; returns the loss."""
        with torch.no_grad():
            next_q = functools.reduce(torch.minimum, (c(next_critic_input) for c in self.critics_target))
            target = reward + discount * next_q
        loss = sum(F.mse_loss(c(critic_input), target) for c in self.critics)
        self._step(self.critic_optimizer, loss, self._critic_params)
        self.critic_updates += 1
        return loss.item()

    def actor_due(self) -> bool:
        """TD3's delay: whether the actor (and the targets) update after this critic update."""
        return self.critic_updates % self.config.policy_delay == 0

    def update_actor(self, critic_input_with_own_action: torch.Tensor) -> float:
        """One step on -Q(input, mu(obs)), the input built by the caller from the actor's output."""
        loss = -self.critics[0](critic_input_with_own_action).mean()
        self._step(self.actor_optimizer, loss, self._actor_params)  # dQ/da only, no critic weight gradients
        return loss.item()

    @torch.no_grad()
    def update_targets(self) -> None:
        """Soft update theta' <- (1 - tau) theta' + tau theta of every target network."""
        targets, sources = self._soft_update_pairs
        torch._foreach_lerp_(targets, sources, self.config.tau)

    def _step(self, optimizer: torch.optim.Adam, loss: torch.Tensor, params: list[torch.Tensor]) -> None:
        """Gradients of ``loss`` for ``params`` only (backward stops there), then one Adam step."""
        for p in params:
            p.grad = None
        loss.backward(inputs=params)
        if self.config.grad_clip_norm > 0:
            nn.utils.clip_grad_norm_(params, self.config.grad_clip_norm, foreach=True)
        adam_step(optimizer)

    def set_lr_fraction(self, fraction: float) -> None:
        """Both optimisers at ``fraction`` of their configured learning rates."""
        self.actor_optimizer.param_groups[0]["lr"] = self.config.actor_lr * fraction
        self.critic_optimizer.param_groups[0]["lr"] = self.config.critic_lr * fraction

    def full_state(self) -> dict:
        """Networks and optimisers, for checkpoints."""
        return {
            "modules": self.state_dict(),
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "critic_updates": self.critic_updates,
        }

    def load_full_state(self, state: dict) -> None:
        self.load_state_dict(state["modules"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.critic_updates = int(state["critic_updates"])
