"""Actor and critic networks of Algorithm 1 (thesis section 4.3 and Table 5.1).

Actor: obs -> 400 -> 300, then two heads of 300 units, one for the speed (sigmoid, in [0, 1]) and
one for the yaw (tanh, in [-1, 1]): its output is an action of the env's box. Critic: its input
-> 400 -> 300 -> 1. ReLU everywhere; weights from a normal truncated at two standard deviations
with std sqrt(2 / fan_in) (He), biases 0.001, as the thesis says.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def he_init_(layer: nn.Linear, generator: torch.Generator) -> nn.Linear:
    """Truncated-normal He initialisation with bias 0.001, drawn from ``generator``."""
    std = math.sqrt(2.0 / layer.in_features)
    nn.init.trunc_normal_(layer.weight, std=std, a=-2 * std, b=2 * std, generator=generator)
    nn.init.constant_(layer.bias, 0.001)
    return layer


def mlp(sizes: list[int], generator: torch.Generator) -> nn.Sequential:
    """Linear layers of the given widths with ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
        layers.append(he_init_(nn.Linear(n_in, n_out), generator))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy mu(obs) -> [speed fraction in [0, 1], yaw fraction in [-1, 1]]."""

    def __init__(self, obs_dim: int, hidden: tuple[int, ...], head: int, generator: torch.Generator) -> None:
        super().__init__()
        self.trunk = nn.Sequential(mlp([obs_dim, *hidden], generator), nn.ReLU())
        self.speed = mlp([hidden[-1], head, 1], generator)
        self.yaw = mlp([hidden[-1], head, 1], generator)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        z = self.trunk(obs)
        return torch.cat([torch.sigmoid(self.speed(z)), torch.tanh(self.yaw(z))], dim=-1)


class Critic(nn.Module):
    """Action value Q(input) -> scalar; the input is [obs, action] or [state, joint action]."""

    def __init__(self, input_dim: int, hidden: tuple[int, ...], generator: torch.Generator) -> None:
        super().__init__()
        self.net = mlp([input_dim, *hidden, 1], generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x).squeeze(-1)
