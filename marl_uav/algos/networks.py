"""Actor and critic networks of Algorithm 1 (thesis section 4.3 and Table 5.1).

Actor: obs -> 400 -> 300, then two heads of 300 units, one for the speed (sigmoid, in [0, 1]) and
one for the yaw. The paper's yaw head is one tanh unit, the yaw as a fraction of pi, so the actor's
output is an action of the env's box. With the ``"vector"`` yaw encoding the yaw head has two
linear units normalised to (cos theta, sin theta): a target due west of the UAV (theta near
+-180 deg) no longer asks a continuous network for a jump from +1 to -1. The yaw is the env's moves'
(:mod:`marl_uav.envs.wrappers`): measured from the target's bearing under ``moves.frame: target``,
where flying straight at the target is a constant output. With a heading limit (a yaw bound < 1, a
fraction of pi) the yaw head is one tanh unit scaled to +- the limit (turned into (cos, sin) of that
angle with the vector encoding): the actor cannot fly further than the limit off its target's bearing.
A limit of 0 has no yaw head: the actor flies straight at its target and learns its speed alone.
:func:`encode_action` and :func:`decode_action` translate between the actions a learner stores and
what the actor outputs and the critic sees. Env options that add to the action (a climb rate, candidate or channel scores: the
parts after speed and yaw) get a third head of tanh units, in [-1, 1] like the env's box; the
paper's actor, with a two-part action, has no such head. Critic: its input -> 400 -> 300 -> 1.
ReLU everywhere; weights from a normal truncated at two standard deviations with std
sqrt(2 / fan_in) (He), biases 0.001, as the thesis says.
"""

from __future__ import annotations

import math
from typing import Literal

import torch
from torch import nn
from torch.nn import functional as F
from torch.overrides import TorchFunctionMode

YawEncoding = Literal["angle", "vector"]
#: Width of the speed and yaw part of an action as the actor outputs it and the critic sees it, per yaw encoding
#: (the env's extra parts, if any, follow unchanged).
ACTION_DIM: dict[str, int] = {"angle": 2, "vector": 3}


def encode_action(env_action: torch.Tensor, encoding: YawEncoding) -> torch.Tensor:
    """Env actions ``(..., A)`` [speed, yaw / pi, extras...] as the critic sees them: unchanged, or
    [speed, cos yaw, sin yaw, extras...] with the vector encoding."""
    if encoding == "angle":
        return env_action
    yaw = env_action[..., 1:2] * math.pi
    return torch.cat([env_action[..., :1], torch.cos(yaw), torch.sin(yaw), env_action[..., 2:]], dim=-1)


def decode_action(action: torch.Tensor, encoding: YawEncoding) -> torch.Tensor:
    """The inverse of :func:`encode_action`: the env action ``(..., A)`` of an actor output."""
    if encoding == "angle":
        return action
    yaw = torch.atan2(action[..., 2:3], action[..., 1:2]) / math.pi
    return torch.cat([action[..., :1], yaw, action[..., 3:]], dim=-1)


def he_init_(layer: nn.Linear, generator: torch.Generator) -> nn.Linear:
    """Truncated-normal He initialisation with bias 0.001, drawn from ``generator``."""
    std = math.sqrt(2.0 / layer.in_features)
    nn.init.trunc_normal_(layer.weight, std=std, a=-2 * std, b=2 * std, generator=generator)
    nn.init.constant_(layer.bias, 0.001)
    return layer


def mlp(sizes: list[int], generator: torch.Generator, layer_norm: bool = False) -> nn.Sequential:
    """Linear layers of the given widths with ReLU between them (none after the last), each hidden one
    layer-normalised before its ReLU when ``layer_norm``."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(he_init_(nn.Linear(n_in, n_out), generator))
        if i < len(sizes) - 2:
            if layer_norm:
                layers.append(nn.LayerNorm(n_out))
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy mu(obs) -> [speed fraction in [0, 1], yaw fraction in [-1, 1]], or
    [speed fraction, cos yaw, sin yaw] with the vector yaw encoding; then ``extra`` values in [-1, 1].
    ``yaw_limit``: the yaw's bound as a fraction of pi (1 = any heading, 0 = none: straight at the target)."""

    def __init__(
        self, obs_dim: int, hidden: tuple[int, ...], head: int, generator: torch.Generator,
        yaw_encoding: YawEncoding = "angle", extra: int = 0, layer_norm: bool = False, yaw_limit: float = 1.0,
    ) -> None:
        super().__init__()
        self.yaw_encoding = yaw_encoding
        self.limited = yaw_limit < 1.0
        self.yaw_limit = yaw_limit
        trunk = [mlp([obs_dim, *hidden], generator, layer_norm), *([nn.LayerNorm(hidden[-1])] if layer_norm else [])]
        self.trunk = nn.Sequential(*trunk, nn.ReLU())
        self.speed = mlp([hidden[-1], head, 1], generator, layer_norm)
        self.yaw = None if self.limited and yaw_limit == 0 else mlp(
            [hidden[-1], head, 1 if self.limited else ACTION_DIM[yaw_encoding] - 1], generator, layer_norm)
        self.extra = mlp([hidden[-1], head, extra], generator, layer_norm) if extra else None

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        z = self.trunk(obs)
        vector = self.yaw_encoding == "vector"
        if self.yaw is None:  # straight at the target: (cos 0, sin 0), or the angle 0
            zero = torch.zeros_like(z[..., :1])
            yaw = torch.cat([torch.ones_like(zero), zero], dim=-1) if vector else zero
        elif self.limited:
            if vector:
                angle = torch.tanh(self.yaw(z)) * (self.yaw_limit * math.pi)
                yaw = torch.cat([torch.cos(angle), torch.sin(angle)], dim=-1)
            else:
                yaw = torch.tanh(self.yaw(z)) * self.yaw_limit
        elif self.yaw_encoding == "angle":
            yaw = torch.tanh(self.yaw(z))
        else:
            yaw = F.normalize(self.yaw(z), dim=-1, eps=1e-6)
        parts = [torch.sigmoid(self.speed(z)), yaw]
        if self.extra is not None:
            parts.append(torch.tanh(self.extra(z)))
        return torch.cat(parts, dim=-1)


class Critic(nn.Module):
    """Action value Q(input) -> scalar; the input is [obs, action] (MODDPG) or [state, own obs, joint action]
    with the one-hot id when shared (MADDPG)."""

    def __init__(self, input_dim: int, hidden: tuple[int, ...], generator: torch.Generator,
                 layer_norm: bool = False) -> None:
        super().__init__()
        self.net = mlp([input_dim, *hidden, 1], generator, layer_norm)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).squeeze(-1)


class AsEachAlone(TorchFunctionMode):
    """Within it, a network over a batch of rows gives each row the numbers it gives that row alone, to the last
    bit: a policy evaluated on B missions at once acts on each as it does on it alone.

    Torch computes a one-row batch as a matrix-vector product and a larger one as a matrix product, whose sums
    run in another order, and its transcendental functions round otherwise on their vector path, taken from 32
    elements on, than on their scalar one (each about 1 output in 100 differs in its last bit, measured). Here
    every ``F.linear`` runs as one-row products (``baddbmm`` over the rows; ``addmv`` row by row for a one-unit
    output, where ``baddbmm`` sums in another order again), and the transcendental functions run on chunks of
    rows as short as one row's path (under 32 elements in all: the scalar one; a wider row, row by row). For
    batches of one row each only: a matrix product of several rows also depends on where they lie in memory."""

    VECTOR_PATH = 32  # elements from which torch's elementwise CPU kernels take their vector loop
    TRANSCENDENTAL = frozenset({torch.sigmoid, torch.tanh, torch.atan2, torch.cos, torch.sin, torch.exp})

    def __torch_function__(self, func, types, args=(), kwargs=None):  # noqa: ANN001 (torch's protocol)
        kwargs = kwargs or {}
        if func is F.linear:
            return self._linear(*args, **kwargs)
        if func in self.TRANSCENDENTAL and args and args[0].dim() >= 2:
            width = args[0].shape[-1]
            step = max(1, (self.VECTOR_PATH - 1) // width) if width < self.VECTOR_PATH else 1
            flat = [a.reshape(-1, a.shape[-1]) for a in args]
            chunks = [func(*(a[k:k + step] for a in flat), **kwargs) for k in range(0, flat[0].shape[0], step)]
            return torch.cat(chunks).reshape(args[0].shape)
        return func(*args, **kwargs)

    @staticmethod
    def _linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None = None) -> torch.Tensor:
        rows = x.reshape(-1, x.shape[-1])
        bias = torch.zeros(weight.shape[0], dtype=x.dtype) if bias is None else bias
        if weight.shape[0] == 1:
            out = torch.stack([torch.addmv(bias, weight, row) for row in rows])
        else:
            count = rows.shape[0]
            out = torch.baddbmm(bias.expand(count, 1, -1), rows[:, None, :], weight.t().expand(count, -1, -1))[:, 0]
        return out.reshape(*x.shape[:-1], weight.shape[0])
