"""What every learner offers the run layer (:mod:`deepcsrl.training`), checkpoints and users."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from deepcsrl.envs.batched import BatchedProductEnv


@runtime_checkable
class Learner(Protocol):
    """A minimax-Q learner of a product game (tabular and deep both implement it).

    ``env_steps`` counts environment steps over all plays, across resumed runs."""

    env_steps: int

    def learn(self, env: BatchedProductEnv,
              on_iteration: Callable[[Learner, dict], bool] | None = None,
              log_every: int = 100, stop: Callable[[], bool] | None = None) -> None:
        """Learn until the config's ``total_steps``; ``on_iteration(learner, stats)`` every
        ``log_every`` iterations (False stops), ``stop()`` checked after every iteration."""

    def q_values(self, states: torch.Tensor) -> torch.Tensor:
        """Unscaled Q-values ``float64 [len(states), A*]``."""

    def strategy(self, env: BatchedProductEnv, tolerance: float = 0.0) -> np.ndarray:
        """Greedy strategy ``int64 [P]``, or tolerance-mixed ``float64 [P, A*]``."""

    def state_dict(self) -> dict:
        """Everything a checkpoint needs to continue bit for bit."""

    def load_state_dict(self, saved: dict) -> None: ...
