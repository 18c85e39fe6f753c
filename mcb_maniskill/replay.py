"""Replay buffer as preallocated device tensors, filled from batches of parallel envs."""

from __future__ import annotations

from typing import Any, NamedTuple

import torch
from torch import Tensor


class Batch(NamedTuple):
    """A batch of transitions; ``reward`` and ``terminal`` are float32 [B]."""

    obs: Tensor
    action: Tensor
    reward: Tensor
    next_obs: Tensor
    terminal: Tensor


class ReplayBuffer:
    """Uniform ring-buffer replay on ``device``.

    ``add`` writes the masked rows of a batch of N envs without synchronising with the host:
    the kept rows go to consecutive ring slots, the others to one scratch row past the end
    that is never sampled. ``sample`` checks for an empty buffer only until the first
    non-empty sample (the buffer never shrinks), then runs without host syncs.

    ``next_obs`` must be the true final observation of the step, also on truncation or
    termination (not the observation after an auto-reset): the trainer passes it.
    """

    _FIELDS = ("obs", "action", "reward", "next_obs", "terminal")

    def __init__(self, capacity: int, obs_dim: int, act_dim: int, device: torch.device | str):
        if capacity <= 0:
            raise ValueError(f"capacity must be positive, got {capacity}")
        self.capacity = capacity
        self.obs_dim = obs_dim
        self.act_dim = act_dim
        self.device = torch.device(device)
        rows = capacity + 1  # last row: scratch target for masked-out inserts
        self.obs = torch.zeros(rows, obs_dim, device=self.device)
        self.action = torch.zeros(rows, act_dim, device=self.device)
        self.reward = torch.zeros(rows, device=self.device)
        self.next_obs = torch.zeros(rows, obs_dim, device=self.device)
        self.terminal = torch.zeros(rows, device=self.device)
        self._ptr = torch.zeros((), dtype=torch.int64, device=self.device)
        self._size = torch.zeros((), dtype=torch.int64, device=self.device)
        self._known_nonempty = False

    def __len__(self) -> int:
        return int(self._size)

    def add(
        self,
        obs: Tensor,
        action: Tensor,
        reward: Tensor,
        next_obs: Tensor,
        terminal: Tensor,
        mask: Tensor,
    ) -> None:
        """Insert the rows where ``mask`` is True from a batch of N envs.

        Shapes: obs, next_obs [N, obs_dim]; action [N, act_dim]; reward, terminal, mask [N].
        N must not exceed the capacity.
        """
        n = mask.shape[0] if mask.dim() == 1 else -1
        expected = {
            "obs": (n, self.obs_dim),
            "action": (n, self.act_dim),
            "reward": (n,),
            "next_obs": (n, self.obs_dim),
            "terminal": (n,),
            "mask": (n,),
        }
        values = dict(zip(self._FIELDS, (obs, action, reward, next_obs, terminal), strict=True))
        for name, x in {**values, "mask": mask}.items():
            if tuple(x.shape) != expected[name]:
                raise ValueError(f"{name}: expected shape {expected[name]}, got {tuple(x.shape)}")
        if n > self.capacity:
            raise ValueError(f"batch of {n} rows exceeds capacity {self.capacity}")

        mask = mask.to(self.device, torch.bool)
        kept = mask.long()
        slot = (self._ptr + torch.cumsum(kept, 0) - 1) % self.capacity
        index = torch.where(mask, slot, self.capacity)
        for name, x in values.items():
            storage = getattr(self, name)
            storage[index] = x.to(self.device, storage.dtype)
        count = kept.sum()
        self._ptr = (self._ptr + count) % self.capacity
        self._size = torch.clamp(self._size + count, max=self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator | None = None) -> Batch:
        """Sample ``batch_size`` filled rows uniformly, with replacement.

        ``generator`` must live on the buffer's device; None uses torch's default generator.
        """
        if not self._known_nonempty:
            if int(self._size) == 0:
                raise RuntimeError("cannot sample from an empty replay buffer")
            self._known_nonempty = True
        u = torch.rand(batch_size, generator=generator, device=self.device, dtype=torch.float64)
        index = torch.minimum((u * self._size).long(), self._size - 1)
        # index_select: several times faster than advanced indexing for row gathers on the CPU
        return Batch(*(getattr(self, name).index_select(0, index) for name in self._FIELDS))

    def state_dict(self) -> dict[str, Any]:
        """The filled rows (always rows 0..size-1) and the write pointer."""
        size = len(self)
        state: dict[str, Any] = {name: getattr(self, name)[:size].clone() for name in self._FIELDS}
        state.update(capacity=self.capacity, ptr=int(self._ptr), size=size)
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["capacity"] != self.capacity:
            raise ValueError(f"capacity mismatch: {state['capacity']} != {self.capacity}")
        size = int(state["size"])
        for name in self._FIELDS:
            storage = getattr(self, name)
            value = state[name]
            if tuple(value.shape) != (size, *storage.shape[1:]):
                raise ValueError(f"{name}: shape {tuple(value.shape)} does not match the buffer")
            storage.zero_()
            storage[:size] = value.to(self.device, storage.dtype)
        self._ptr.fill_(int(state["ptr"]))
        self._size.fill_(size)
        self._known_nonempty = size > 0
