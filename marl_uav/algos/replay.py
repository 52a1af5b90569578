"""Preallocated numpy ring buffer of transitions, sampled uniformly."""

from __future__ import annotations

import math

import numpy as np
import torch


class ReplayBuffer:
    """``capacity`` rows of named float32 fields; the oldest row is overwritten when full.

    The rows are allocated, all at once, when the first one is stored (or a checkpoint's are loaded), so that a run
    can weigh :attr:`nbytes` against the machine's memory before it commits to it."""

    def __init__(self, capacity: int, fields: dict[str, tuple[int, ...]]) -> None:
        self.capacity = capacity
        self.fields = fields
        self.data: dict[str, np.ndarray] | None = None
        self.size = 0
        self.next = 0

    @property
    def nbytes(self) -> int:
        """The bytes of the full buffer: capacity x the float32 values of a row."""
        return 4 * self.capacity * sum(math.prod(shape) for shape in self.fields.values())

    def _columns(self) -> dict[str, np.ndarray]:
        if self.data is None:
            self.data = {name: np.zeros((self.capacity, *shape), dtype=np.float32) for name, shape in self.fields.items()}
        return self.data

    def add(self, **row: np.ndarray | float) -> None:
        for name, column in self._columns().items():
            column[self.next] = row[name]
        self.next = (self.next + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        """A uniform batch (with replacement) as float32 tensors that share no memory with the buffer."""
        index = rng.integers(0, self.size, size=batch_size)  # size > 0: the rows are allocated
        return {name: torch.from_numpy(column[index]) for name, column in self.data.items()}

    def state_dict(self) -> dict:
        rows = {k: torch.from_numpy(v[: self.size].copy()) for k, v in self.data.items()} if self.data else {
            k: torch.zeros((0, *shape)) for k, shape in self.fields.items()}
        return {"size": self.size, "next": self.next, **rows}

    def load_state_dict(self, state: dict) -> None:
        self.size, self.next = int(state["size"]), int(state["next"])
        if self.size:
            for name, column in self._columns().items():
                column[: self.size] = state[name].numpy()
