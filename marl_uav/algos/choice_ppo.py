"""Choice PPO: one policy, shared by every UAV, that chooses each UAV's next device and speed (docs/learning.md).

It drives the :class:`~marl_uav.envs.choices.Choices` wrapper, where a UAV decides once a leg: when it is free and
has no device to fly to. Each decision is one step of a semi-Markov decision process whose reward is what the UAV
was paid until its next decision (the env's data objective) and whose discount is ``gamma_per_s`` to the power
of the mission seconds in between.

The network is a deep set, so the same weights run at any N and K: each candidate's features and each other UAV's
are embedded by an MLP shared across them; the other UAVs are mean-pooled and the candidates max-pooled into a
context with the UAV's own features; each candidate's logits (one per speed) come from its embedding beside the
context, masked where the candidate is held (and, with batteries, where the leg cannot be flown and still get home);
with batteries one more logit, *home*, reads the context alone; the value reads the context and the candidates' mean. A
choice is
sampled from the masked categorical. Learning is PPO's clipped objective on advantages from TorchRL's
generalised advantage estimator (with the per-decision discount), on lock-stepped rollouts of several episodes.

Read it top to bottom: :class:`ChoicePPOConfig` (every hyperparameter, once), :class:`ChooserNet`,
:func:`observation_parts`, :class:`ChoicePolicy` (acting), :func:`collect` (rollouts), :func:`update` (PPO).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import torch
from torch import nn

from marl_uav.config import Validated, param
from marl_uav.config import EnvConfig
from marl_uav.envs.choices import CANDIDATE_FEATURES, GREEDY_SCORE, OTHER_FEATURES, OWN_FEATURES, Choices, own_features

_MASKED = -1e9  # a masked logit: finite, so that the entropy of a masked categorical stays a number


@dataclass(frozen=True)
class ChoicePPOConfig(Validated):
    """Every hyperparameter of the choice learner."""

    hidden: int = param(64, "", "width of every embedding and hidden layer")
    lr: float = param(3e-4, "", "Adam learning rate")
    gamma_per_s: float = param(0.99, "1/s", "discount per second of mission time (a decision's is this ** seconds)")
    gae_lambda: float = param(0.95, "", "GAE's lambda")
    episodes_per_update: int = param(8, "", "episodes rolled out in lock step between two updates")
    epochs: int = param(4, "", "passes over a rollout per update")
    minibatch: int = param(256, "", "decisions per gradient step")
    clip: float = param(0.2, "", "PPO's ratio clip epsilon")
    entropy_coef: float = param(0.01, "", "weight of the policy's entropy bonus")
    value_coef: float = param(0.5, "", "weight of the value loss")
    max_grad_norm: float = param(0.5, "", "gradient clipping norm")
    reward_scale: float = param(0.1, "", "rewards (Mbit under the data objective) are multiplied by this")
    attention_heads: int = param(0, "", "heads of a self-attention layer over the candidates' embeddings, so that "
                                 "each candidate sees its neighbours (the devices a next leg reaches); 0: none, a "
                                 "pure deep set")
    greedy_prior: float = param(0.0, "", "initial weight (learned) of the data-greedy score in each candidate's "
                                "logits, as a share of the best candidate's: the policy starts near the data-greedy "
                                "planner and learns what to do otherwise; 0: no prior")

    def _rules(self) -> list[tuple[str, bool, str]]:
        positive = ["hidden", "lr", "episodes_per_update", "epochs", "minibatch", "clip", "reward_scale"]
        rules = [(n, getattr(self, n) > 0, "must be > 0") for n in positive]
        rules += [(n, 0 < getattr(self, n) <= 1, "must be in (0, 1]") for n in ("gamma_per_s", "gae_lambda")]
        rules += [(n, getattr(self, n) >= 0, "must be >= 0") for n in ("entropy_coef", "value_coef", "max_grad_norm",
                                                                        "greedy_prior", "attention_heads")]
        rules.append(("attention_heads", self.attention_heads == 0 or self.hidden % self.attention_heads == 0,
                      f"must divide hidden ({self.hidden})"))
        return rules


def _mlp(sizes: Sequence[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers[:-1])


class ChooserNet(nn.Module):
    """Deep-set policy and value over a UAV's candidates and the other UAVs (the module docstring)."""

    def __init__(self, speeds: int, hidden: int, greedy_prior: float = 0.0, attention_heads: int = 0,
                 own: int = OWN_FEATURES, home: bool = False) -> None:
        super().__init__()
        h = hidden
        self.speeds = speeds
        self.attention = nn.MultiheadAttention(h, attention_heads, batch_first=True) if attention_heads else None
        self.greedy_prior = nn.Parameter(torch.tensor(float(greedy_prior)), requires_grad=greedy_prior > 0)
        self.candidate = _mlp([CANDIDATE_FEATURES, h, h])
        self.other = _mlp([OTHER_FEATURES, h, h])
        self.context = _mlp([own + 2 * h, h, h])
        self.logits = _mlp([2 * h, h, speeds])
        self.home = _mlp([h, h, 1]) if home else None
        self.value = _mlp([2 * h, h, 1])

    def forward(self, own: torch.Tensor, candidates: torch.Tensor, others: torch.Tensor, others_mask: torch.Tensor,
                action_mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, K S (+ 1 home)) masked logits and (B,) values, from own (B, 3 or 6), candidates (B, K, 9), others
        (B, M, 6) with others_mask (B, M) (1 where an other UAV is, M >= 0) and action_mask (B, K S (+ 1))."""
        c = torch.relu(self.candidate(candidates))
        if self.attention is not None:
            c = c + self.attention(c, c, c, need_weights=False)[0]
        o = torch.relu(self.other(others)) * others_mask[..., None]
        pooled = o.sum(1) / others_mask.sum(1, keepdim=True).clamp(min=1.0)
        ctx = torch.relu(self.context(torch.cat([own, pooled, c.max(1).values], dim=1)))
        k = candidates.shape[1]
        logits = self.logits(torch.cat([c, ctx[:, None, :].expand(-1, k, -1)], dim=2))
        if self.greedy_prior.requires_grad:
            score = candidates[..., GREEDY_SCORE]
            logits = logits + (self.greedy_prior * score / score.max(1, keepdim=True).values.clamp(min=1e-6))[..., None]
        logits = logits.reshape(len(own), -1)
        if self.home is not None:
            logits = torch.cat([logits, self.home(ctx)], dim=1)
        logits = logits.masked_fill(action_mask == 0, _MASKED)
        value = self.value(torch.cat([ctx, c.mean(1)], dim=1))[:, 0]
        return logits, value


@dataclass
class Batch:
    """Decisions as tensors: the network's five inputs, and per decision what PPO needs."""

    own: torch.Tensor
    candidates: torch.Tensor
    others: torch.Tensor
    others_mask: torch.Tensor
    action_mask: torch.Tensor
    action: torch.Tensor | None = None
    log_prob: torch.Tensor | None = None
    advantage: torch.Tensor | None = None
    returns: torch.Tensor | None = None

    def inputs(self) -> tuple[torch.Tensor, ...]:
        return self.own, self.candidates, self.others, self.others_mask, self.action_mask

    def take(self, idx: torch.Tensor) -> Batch:
        return Batch(*(None if t is None else t[idx] for t in (
            self.own, self.candidates, self.others, self.others_mask, self.action_mask, self.action,
            self.log_prob, self.advantage, self.returns)))


def observation_parts(observations: Sequence[dict], shapes: Sequence[dict], max_others: int) -> Batch:
    """Stack observations of :class:`Choices` wrappers (each with its own ``observation_shapes``; the other UAVs
    padded to ``max_others``) into the network's inputs."""
    own, cands, others, others_mask, masks = [], [], [], [], []
    for obs, shape in zip(observations, shapes):
        flat = obs["observation"]
        k = shape["candidates"][0]
        m = shape["others"][0]
        o_end = shape["own"][0]
        c_end = o_end + k * CANDIDATE_FEATURES
        own.append(flat[:o_end])
        cands.append(flat[o_end:c_end].reshape(k, CANDIDATE_FEATURES))
        pad = np.zeros((max_others, OTHER_FEATURES), dtype=np.float32)
        pad[:m] = flat[c_end:].reshape(m, OTHER_FEATURES)
        others.append(pad)
        row = np.zeros(max_others, dtype=np.float32)
        row[:m] = 1.0
        others_mask.append(row)
        masks.append(obs["action_mask"])
    as_t = torch.from_numpy
    return Batch(as_t(np.stack(own)), as_t(np.stack(cands)), as_t(np.stack(others)), as_t(np.stack(others_mask)),
                 as_t(np.stack(masks)))


class ChoicePolicy:
    """Acts for every deciding agent of one :class:`Choices` env: its most likely choice (``greedy``) or a sample
    from ``generator``. Callable as a policy of :func:`marl_uav.baselines.run_episode` on the wrapper."""

    def __init__(self, net: ChooserNet, env: Choices, greedy: bool = True,
                 generator: torch.Generator | None = None) -> None:
        self.net, self.env, self.greedy, self.generator = net, env, greedy, generator

    def __call__(self, observations: dict[str, dict]) -> dict[str, int]:
        agents = list(observations)
        shapes = [self.env.observation_shapes] * len(agents)
        batch = observation_parts([observations[a] for a in agents], shapes, self.env.observation_shapes["others"][0])
        with torch.no_grad():
            logits, _ = self.net(*batch.inputs())
        if self.greedy:
            choice = logits.argmax(1)
        else:
            choice = torch.multinomial(torch.softmax(logits, 1), 1, generator=self.generator)[:, 0]
        return dict(zip(agents, choice.tolist()))


@dataclass
class Rollout:
    """What :func:`collect` gathered: the decisions, and each finished episode's team summary."""

    batch: Batch
    summaries: list[dict]
    decisions: int
    env_steps: int  # the env's own steps (slots, or jumps over hovers) the rollout ran


def collect(net: ChooserNet, envs: Sequence[Choices], seeds: Sequence[int], config: ChoicePPOConfig,
            generator: torch.Generator) -> Rollout:
    """Roll out one episode in each env (seeded ``seeds``) in lock step with choices sampled from ``net``; return
    the decisions with their GAE advantages and returns (reward: what the agent was paid until its next decision,
    discount: ``gamma_per_s`` ** the seconds in between, the mission's end terminal: the time left is observed)."""
    max_others = max(env.observation_shapes["others"][0] for env in envs)
    obs = [env.reset(seed=s)[0] for env, s in zip(envs, seeds)]
    infos = [{a: {"deciding": True} for a in env.possible_agents} for env in envs]
    # Per (env, agent): the open decision's index into the lists below, its reward and seconds so far.
    open_: dict[tuple[int, str], list] = {}
    rows: list[tuple] = []  # (env index, agent, inputs row...) per decision, in order
    logps, values, actions = [], [], []
    rewards, seconds, next_values, dones = [], [], [], []
    slots_before = sum(env.slots_stepped for env in envs)
    live = list(range(len(envs)))
    summaries = []
    while live:
        deciders = [(e, a) for e in live for a in envs[e].possible_agents if infos[e][a]["deciding"]]
        if deciders:
            batch = observation_parts([obs[e][a] for e, a in deciders], [envs[e].observation_shapes for e, _ in deciders],
                                      max_others)
            with torch.no_grad():
                logits, value = net(*batch.inputs())
                dist = torch.distributions.Categorical(logits=logits)
                choice = torch.multinomial(dist.probs, 1, generator=generator)[:, 0]
                logp = dist.log_prob(choice)
            for row, (e, a) in enumerate(deciders):
                key = (e, a)
                if key in open_:  # the previous decision ends here: bootstrap from this one's value
                    next_values[open_[key][0]] = float(value[row])
                index = len(logps)
                open_[key] = [index, 0.0, 0.0]
                rows.append(tuple(t[row] for t in batch.inputs()))
                logps.append(float(logp[row]))
                values.append(float(value[row]))
                actions.append(int(choice[row]))
                rewards.append(0.0)
                seconds.append(0.0)
                next_values.append(0.0)
                dones.append(False)
        chosen = {}
        for row, (e, a) in enumerate(deciders):
            chosen.setdefault(e, {})[a] = actions[len(actions) - len(deciders) + row]
        for e in list(live):
            env = envs[e]
            step_actions = {a: chosen.get(e, {}).get(a, 0) for a in env.possible_agents}
            obs[e], r, _, trunc, infos[e] = env.step(step_actions)
            for a in env.possible_agents:
                key = (e, a)
                if key in open_:
                    index = open_[key][0]
                    rewards[index] += config.reward_scale * r[a]
                    seconds[index] += infos[e][a]["elapsed_s"]
            if all(trunc.values()):
                for a in env.possible_agents:
                    if (e, a) in open_:
                        dones[open_.pop((e, a))[0]] = True
                summaries.append(env.episode_summary()["team"])
                live.remove(e)
    inputs = [torch.stack(col) for col in zip(*rows)]
    shape = (1, len(logps), 1)
    gamma = torch.tensor(config.gamma_per_s) ** torch.tensor(seconds).reshape(shape)
    done = torch.tensor(dones).reshape(shape)
    from torchrl.objectives.value.functional import vec_generalized_advantage_estimate

    value_t = torch.tensor(values).reshape(shape)
    advantage, returns = vec_generalized_advantage_estimate(
        gamma, config.gae_lambda, value_t, torch.tensor(next_values).reshape(shape), torch.tensor(rewards).reshape(shape),
        done, done)
    batch = Batch(*inputs, action=torch.tensor(actions), log_prob=torch.tensor(logps),
                  advantage=advantage.flatten(), returns=returns.flatten())
    return Rollout(batch, summaries, len(logps), sum(env.slots_stepped for env in envs) - slots_before)


def update(net: ChooserNet, optimizer: torch.optim.Optimizer, batch: Batch, config: ChoicePPOConfig,
           generator: torch.Generator) -> dict[str, float]:
    """PPO's clipped surrogate, the value's squared error and the entropy bonus, ``epochs`` passes of minibatches."""
    n = len(batch.action)
    adv = batch.advantage
    batch.advantage = (adv - adv.mean()) / (adv.std() + 1e-8)
    stats = {"policy_loss": 0.0, "value_loss": 0.0, "entropy": 0.0, "clipped": 0.0}
    steps = 0
    for _ in range(config.epochs):
        order = torch.randperm(n, generator=generator)
        for start in range(0, n, config.minibatch):
            mb = batch.take(order[start:start + config.minibatch])
            logits, value = net(*mb.inputs())
            dist = torch.distributions.Categorical(logits=logits)
            ratio = torch.exp(dist.log_prob(mb.action) - mb.log_prob)
            surrogate = torch.min(ratio * mb.advantage,
                                  ratio.clamp(1 - config.clip, 1 + config.clip) * mb.advantage)
            policy_loss = -surrogate.mean()
            value_loss = ((value - mb.returns) ** 2).mean()
            entropy = dist.entropy().mean()
            loss = policy_loss + config.value_coef * value_loss - config.entropy_coef * entropy
            optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(net.parameters(), config.max_grad_norm)
            optimizer.step()
            steps += 1
            stats["policy_loss"] += policy_loss.item()
            stats["value_loss"] += value_loss.item()
            stats["entropy"] += entropy.item()
            stats["clipped"] += ((ratio - 1).abs() > config.clip).float().mean().item()
    return {k: v / max(steps, 1) for k, v in stats.items()}


def make_net(speeds: int, config: ChoicePPOConfig, seed: int, env: EnvConfig | None = None) -> ChooserNet:
    """The network for ``env``'s choices (its own features, and the home action with batteries; None: the paper's
    env), initialised from ``seed`` alone (torch's global generator is left as it was)."""
    env = env or EnvConfig()
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        return ChooserNet(speeds, config.hidden, config.greedy_prior, config.attention_heads, own_features(env),
                          env.batteries)


def evaluate_policy(net: ChooserNet, make_env: Callable[[], Choices], seeds: Sequence[int]) -> list[dict]:
    """The team summaries of the greedy policy on one episode per seed."""
    env = make_env()
    policy = ChoicePolicy(net, env, greedy=True)
    summaries = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        while env.agents:
            obs, *_ = env.step(policy(obs))
        summaries.append(env.episode_summary()["team"])
    return summaries
