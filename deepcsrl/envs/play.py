"""One play of a product game stepped on the CPU: what the Gymnasium and PettingZoo views share.

Holds the current product state and the step count; samples successors from the product's
cumulative probabilities with the caller's ``numpy`` generator (the views own the seeding).
"""

from __future__ import annotations

import numpy as np

from deepcsrl.product import ProductGame


class SinglePlay:
    """``reset(rng, random_start)`` and ``step(action, rng) -> (reward, discount)``."""

    def __init__(self, product: ProductGame) -> None:
        self.product = product
        self.starts = np.flatnonzero(~product.is_dummy)  # random starts: every real state
        self.cumulative = np.cumsum(product.probabilities, axis=2)  # [P, A*, K]
        self.state = product.start
        self.elapsed = 0

    def reset(self, rng: np.random.Generator, random_start: bool = False) -> None:
        self.state = int(rng.choice(self.starts)) if random_start else self.product.start
        self.elapsed = 0

    def is_available(self, action: int) -> bool:
        return 0 <= action < self.product.num_actions and bool(
            self.product.action_mask[self.state, action])

    def step(self, action: int, rng: np.random.Generator) -> tuple[float, float]:
        """Take an available ``action``; returns the state's reward and discount for it."""
        p, s = self.product, self.state
        reward, discount = p.reward_discount(s, action)
        column = int(np.searchsorted(self.cumulative[s, action], rng.random(), side="right"))
        column = min(column, p.successors.shape[2] - 1)
        while p.probabilities[s, action, column] == 0:  # round-off past the last successor
            column -= 1
        self.state = int(p.successors[s, action, column])
        self.elapsed += 1
        return float(reward), float(discount)

    def features(self) -> np.ndarray:
        """``[game state, DRA state, copy]`` of the current state, ``int64 [3]``."""
        p, s = self.product, self.state
        return np.array([p.game_state[s], p.dra_state[s], p.copy[s]], dtype=np.int64)
