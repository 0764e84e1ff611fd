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
    # the transition that bounds the target (only in a buffer made with bounds=True)
    bound_reward: torch.Tensor | None = None
    bound_discount: torch.Tensor | None = None
    bound_next_state: torch.Tensor | None = None
    bound_loop: torch.Tensor | None = None

    def bounds(self, owner: torch.Tensor, mask: torch.Tensor) -> Batch:
        """The bounding transitions as a batch of their own (``owner [P]`` and ``mask [P, A*]``
        of every product state give their next states' owners and masks)."""
        return Batch(state=self.state, action=self.action, reward=self.bound_reward,
                     discount=self.bound_discount, next_state=self.bound_next_state,
                     next_owner=owner[self.bound_next_state],
                     next_mask=mask[self.bound_next_state], loop=self.bound_loop)


class ReplayBuffer:
    """Holds the latest ``capacity`` transitions on ``device``; sampling is uniform.

    The fields are packed by type into three tables (:attr:`LAYOUT`), so that a minibatch is
    three row gathers, not eight: in a large buffer a gather of random rows is mostly cache
    misses. :attr:`storage` names each field's column(s), ``[capacity, ...]`` views."""

    LAYOUT = {"state": ("ints", 0), "action": ("ints", 1), "next_state": ("ints", 2),
              "next_owner": ("ints", 3), "reward": ("reals", 0), "discount": ("reals", 1),
              "loop": ("flags", 0), "next_mask": ("flags", slice(1, None))}
    """Field → (table, column): ``ints`` int64 ``[capacity, 4]``, ``reals`` float32
    ``[capacity, 2]``, ``flags`` bool ``[capacity, 1 + A*]``."""
    BOUND_LAYOUT = {"bound_next_state": ("ints", 4), "bound_reward": ("reals", 2),
                    "bound_discount": ("reals", 3), "bound_loop": ("bounds", 0)}
    """The bounding transitions' fields, added with ``bounds=True`` (``repeat_returns=bounds``):
    one more int and two more reals per row, and a table of their own for the flag."""
    FIELDS = tuple(LAYOUT)  # the fields of every :class:`Batch`

    def __init__(self, capacity: int, num_actions: int, device: torch.device,
                 bounds: bool = False) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be >= 1, got {capacity}")
        self.capacity, self.device = capacity, device
        self.layout = {**self.LAYOUT, **(self.BOUND_LAYOUT if bounds else {})}
        self.fields = tuple(self.layout)
        widths: dict[str, int] = {}  # each table's columns, from the layout
        for table, column in self.layout.values():
            end = column.start + num_actions if isinstance(column, slice) else column + 1
            widths[table] = max(widths.get(table, 0), end)
        types = {"ints": torch.int64, "reals": torch.float32, "flags": torch.bool,
                 "bounds": torch.bool}
        self.tables = {table: torch.zeros(capacity, width, dtype=types[table], device=device)
                       for table, width in widths.items()}
        self.storage = {name: self.tables[table][:, column]
                        for name, (table, column) in self.layout.items()}
        self.position = 0  # where the next transition goes
        self.size = 0

    def add(self, **fields: torch.Tensor) -> None:
        """Append ``n`` transitions (each field ``[n, ...]``); the oldest are overwritten."""
        n = len(fields["state"])
        if n > self.capacity:  # only the newest fit
            fields = {name: value[-self.capacity:] for name, value in fields.items()}
            n = self.capacity
        where = (self.position + torch.arange(n, device=self.device)) % self.capacity
        self.put(where, fields)
        self.position = (self.position + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def put(self, where: torch.Tensor, fields: dict[str, torch.Tensor]) -> None:
        """Write transitions ``fields`` (each ``[n, ...]``) into rows ``where [n]``."""
        for name in self.fields:
            self.storage[name][where] = fields[name].to(self.storage[name].dtype)

    def rows(self, where: torch.Tensor) -> Batch:
        """The transitions in rows ``where [B]``."""
        picked = {table: values.index_select(0, where) for table, values in self.tables.items()}
        return Batch(**{name: picked[table][:, column]
                        for name, (table, column) in self.layout.items()})

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        pick = torch.randint(self.size, (batch_size,), generator=generator, device=self.device)
        return self.rows(pick)

    def state_dict(self) -> dict:
        return {"storage": {k: v[: self.size].clone().cpu() for k, v in self.storage.items()},
                "position": self.position, "size": self.size}

    def load_state_dict(self, saved: dict) -> None:
        if set(saved["storage"]) != set(self.storage):
            raise ValueError(f"the saved replay rows have the fields {sorted(saved['storage'])}, "
                             f"this buffer {sorted(self.storage)} (saved with another "
                             "agent.repeat_returns?)")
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
                 device: torch.device, bounds: bool = False) -> None:
        if slots < 1:
            raise ValueError(f"need slots >= 1, got {slots}")
        self.num_actions, self.slots, self.device = num_actions, slots, device
        keys = num_states * num_actions
        self.buffer = ReplayBuffer(keys * slots, num_actions, device,  # row = key · slots + slot
                                   bounds)
        self.storage = self.buffer.storage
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
        picked = order[keep]
        self.buffer.put(where, {name: value[picked] for name, value in fields.items()})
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
        return self.buffer.rows(key * self.slots + slot)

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
    names = [name for name in vars(batches[0]) if getattr(batches[0], name) is not None]
    return Batch(**{name: torch.cat([getattr(b, name) for b in batches]) for name in names})
