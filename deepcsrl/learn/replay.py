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


class StateActionReplay:
    """The latest ``slots`` transitions of every state-action pair seen, sampled uniformly over
    the pairs (then over their slots): a replay distribution that gives a pair visited once in a
    million steps as many updates as the pair the greedy play visits all the time, the way a
    value-iteration sweep updates every state. Model-free: it holds only the learner's own
    samples.

    Storage is ``[num_keys · slots]`` per field, key ``= state · A* + action``; memory grows with
    the product (``num_keys · slots`` transitions), not with the run.
    """

    def __init__(self, num_states: int, num_actions: int, slots: int,
                 device: torch.device) -> None:
        if slots < 1:
            raise ValueError(f"need slots >= 1, got {slots}")
        self.num_actions, self.slots, self.device = num_actions, slots, device
        keys = num_states * num_actions
        self.storage = ReplayBuffer(keys * slots, num_actions, device).storage
        self.writes = torch.zeros(keys, dtype=torch.int64, device=device)  # per key, ever
        self.visited = torch.zeros(keys, dtype=torch.int64, device=device)  # keys seen, in order
        self.size = 0  # keys seen

    def add(self, **fields: torch.Tensor) -> None:
        """Store ``n`` transitions (each field ``[n, ...]``); per key the newest ``slots`` stay."""
        key = fields["state"] * self.num_actions + fields["action"]
        order = torch.sort(key, stable=True).indices  # batch order kept within a key
        sorted_key = key[order]
        unique, counts = torch.unique_consecutive(sorted_key, return_counts=True)
        firsts = torch.cumsum(counts, 0) - counts
        rank = torch.arange(len(key), device=self.device) - torch.repeat_interleave(firsts, counts)
        keep = rank >= torch.repeat_interleave(counts, counts) - self.slots  # the newest slots
        slot = (self.writes[sorted_key] + rank) % self.slots
        where = (sorted_key * self.slots + slot)[keep]
        for name in ReplayBuffer.FIELDS:
            self.storage[name][where] = fields[name][order][keep].to(self.storage[name].dtype)
        new = unique[self.writes[unique] == 0]
        self.visited[self.size:self.size + len(new)] = new
        self.size += len(new)
        self.writes[unique] += counts

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """Uniform over the state-action pairs seen, then over each one's filled slots."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay table")
        pick = torch.randint(self.size, (batch_size,), generator=generator, device=self.device)
        key = self.visited[pick]
        filled = self.writes[key].clamp(max=self.slots)
        u = torch.rand(batch_size, generator=generator, device=self.device)
        slot = (u * filled).long().clamp(max=self.slots - 1)
        where = key * self.slots + slot
        return Batch(**{name: self.storage[name][where] for name in ReplayBuffer.FIELDS})

    def state_dict(self) -> dict:
        return {"storage": {k: v.cpu() for k, v in self.storage.items()},
                "writes": self.writes.cpu(), "visited": self.visited[: self.size].cpu()}

    def load_state_dict(self, saved: dict) -> None:
        for name, value in saved["storage"].items():
            self.storage[name].copy_(value.to(self.device))
        self.writes.copy_(saved["writes"].to(self.device))
        self.size = len(saved["visited"])
        self.visited[: self.size] = saved["visited"].to(self.device)


def concatenate(*batches: Batch) -> Batch:
    """One batch of the transitions of ``batches``, in order."""
    return Batch(**{name: torch.cat([getattr(b, name) for b in batches])
                    for name in ReplayBuffer.FIELDS})
