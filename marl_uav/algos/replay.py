"""Preallocated numpy ring buffer of transitions, sampled uniformly."""

from __future__ import annotations

import numpy as np
import torch


class ReplayBuffer:
    """``capacity`` rows of named float32 fields; the oldest row is overwritten when full."""

    def __init__(self, capacity: int, fields: dict[str, tuple[int, ...]]) -> None:
        self.capacity = capacity
        self.data = {name: np.zeros((capacity, *shape), dtype=np.float32) for name, shape in fields.items()}
        self.size = 0
        self.next = 0

    def add(self, **row: np.ndarray | float) -> None:
        for name, column in self.data.items():
            column[self.next] = row[name]
        self.next = (self.next + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        """A uniform batch (with replacement) as float32 tensors that share no memory with the buffer."""
        index = rng.integers(0, self.size, size=batch_size)
        return {name: torch.from_numpy(column[index]) for name, column in self.data.items()}

    def state_dict(self) -> dict:
        return {"size": self.size, "next": self.next, **{k: torch.from_numpy(v[: self.size].copy()) for k, v in self.data.items()}}

    def load_state_dict(self, state: dict) -> None:
        self.size, self.next = int(state["size"]), int(state["next"])
        for name, column in self.data.items():
            column[: self.size] = state[name].numpy()
