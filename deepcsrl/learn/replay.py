"""A ring-buffer replay memory on the training device.

Every transition carries its own reward and discount (the product's discount depends on the state:
``γ_B`` on B, ``γ_C`` on C, ``γ`` elsewhere, 1 on ε-switches), the owner of the next state (max or
min in the target) and the next state's action mask, so a target never needs the environment.
Episode cut-offs are not stored: they are truncations, and every transition bootstraps.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Batch:
    """Sampled transitions; every field has leading shape ``[B]``."""

    state: torch.Tensor  # int64 product state
    action: torch.Tensor  # int64 action of A*
    reward: torch.Tensor  # float32, already multiplied by the learner's reward scale
    discount: torch.Tensor  # float32 discount of the step
    next_state: torch.Tensor  # int64
    next_owner: torch.Tensor  # int64: 0 controller (max), 1 environment (min)
    next_mask: torch.Tensor  # bool [B, A*]: actions available in next_state
    loop: torch.Tensor  # bool: next_state is state again; bootstrap Q(state, action) (consistent)


class ReplayBuffer:
    """Holds the latest ``capacity`` transitions on ``device``; sampling is uniform."""

    FIELDS = ("state", "action", "reward", "discount", "next_state", "next_owner", "next_mask",
              "loop")

    def __init__(self, capacity: int, num_actions: int, device: torch.device) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be >= 1, got {capacity}")
        self.capacity, self.device = capacity, device
        long = dict(dtype=torch.int64, device=device)
        real = dict(dtype=torch.float32, device=device)
        self.storage = {
            "state": torch.zeros(capacity, **long),
            "action": torch.zeros(capacity, **long),
            "reward": torch.zeros(capacity, **real),
            "discount": torch.zeros(capacity, **real),
            "next_state": torch.zeros(capacity, **long),
            "next_owner": torch.zeros(capacity, **long),
            "next_mask": torch.zeros(capacity, num_actions, dtype=torch.bool, device=device),
            "loop": torch.zeros(capacity, dtype=torch.bool, device=device),
        }
        self.position = 0  # where the next transition goes
        self.size = 0

    def add(self, **fields: torch.Tensor) -> None:
        """Append ``n`` transitions (each field ``[n, ...]``); the oldest are overwritten."""
        n = len(fields["state"])
        if n > self.capacity:  # only the newest fit
            fields = {name: value[-self.capacity:] for name, value in fields.items()}
            n = self.capacity
        where = (self.position + torch.arange(n, device=self.device)) % self.capacity
        for name in self.FIELDS:
            self.storage[name][where] = fields[name].to(self.storage[name].dtype)
        self.position = (self.position + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        pick = torch.randint(self.size, (batch_size,), generator=generator, device=self.device)
        return Batch(**{name: self.storage[name][pick] for name in self.FIELDS})

    def state_dict(self) -> dict:
        return {"storage": {k: v[: self.size].cpu() for k, v in self.storage.items()},
                "position": self.position, "size": self.size}

    def load_state_dict(self, saved: dict) -> None:
        self.size, self.position = int(saved["size"]), int(saved["position"])
        for name, value in saved["storage"].items():
            self.storage[name][: self.size] = value.to(self.device)
