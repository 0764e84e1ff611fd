"""A Gymnasium view of one play of a product game, for single episodes and people's own agents.

Observation: ``{"state": [game state, DRA state, copy, whose turn], "action_mask": [A*]}``
(``whose turn``: 0 controller, 1 environment). The agent chooses for *both* players: at
environment states it plays the adversary (a minimax learner needs both sides). Reward is the
product's ``1 - γ_B`` on B states; the step's discount is in ``info["discount"]``. The game is
infinite: episodes are truncated after ``max_steps``, and ``terminated`` is False unless
``terminate_dead=True``: then a play ends when it enters a dead state, whose DRA state can never
accept again (:meth:`~deepcsrl.logic.RabinAutomaton.dead_states`; worth exactly 0 whatever is
played, so an agent need not learn it).

An unavailable action is replaced by the state's first available one and flagged in
``info["invalid_action"]`` (Gymnasium's checker samples actions without masks).

Registered as ``deepcsrl/ProductGame-v0``; make it with a product, or a game and a formula::

    gymnasium.make("deepcsrl/ProductGame-v0", product=product)
    gymnasium.make("deepcsrl/ProductGame-v0", game=game, formula="GF b & G !a")
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from deepcsrl.envs.play import SinglePlay
from deepcsrl.games.game import StochasticGame
from deepcsrl.product import Discounts, ProductGame, build_product

ENV_ID = "deepcsrl/ProductGame-v0"


class ProductGameEnv(gym.Env):
    """One play of a product game (see the module docstring)."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, product: ProductGame | None = None, game: StochasticGame | None = None,
                 formula: str | None = None, discounts: Discounts | None = None,
                 max_steps: int = 1000, random_start: bool = False,
                 render_mode: str | None = None, terminate_dead: bool = False) -> None:
        if product is None:
            if game is None or formula is None:
                raise ValueError("ProductGameEnv needs product=..., or game=... and formula=...")
            from deepcsrl.logic import translate

            product = build_product(game, translate(formula), discounts)
        self.product = product
        self.max_steps, self.random_start, self.render_mode = max_steps, random_start, render_mode
        self.terminate_dead = terminate_dead
        self._dead = product.is_dead
        p = product
        self.observation_space = spaces.Dict({
            "state": spaces.MultiDiscrete([p.game.num_states, p.automaton.num_states,
                                           p.num_copies, 2]),
            "action_mask": spaces.MultiBinary(p.num_actions),
        })
        self.action_space = spaces.Discrete(p.num_actions)
        self._play = SinglePlay(p)

    def _observation(self) -> dict:
        s = self._play.state
        return {"state": np.append(self._play.features(), self.product.owner[s]),
                "action_mask": self.product.action_mask[s].astype(np.int8)}

    def _info(self, **extra) -> dict:
        s = self._play.state
        return {"product_state": s, "action_mask": self.product.action_mask[s].copy(), **extra}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._play.reset(self.np_random, (options or {}).get("random_start", self.random_start))
        return self._observation(), self._info()

    def step(self, action):
        action = int(action)
        invalid = not self._play.is_available(action)
        if invalid:
            action = int(np.flatnonzero(self.product.action_mask[self._play.state])[0])
        reward, discount = self._play.step(action, self.np_random)
        terminated = self.terminate_dead and bool(self._dead[self._play.state])
        truncated = not terminated and self._play.elapsed >= self.max_steps
        info = self._info(discount=discount, invalid_action=invalid)
        return self._observation(), reward, terminated, truncated, info

    def action_masks(self) -> np.ndarray:
        """The current state's available actions, ``bool [A*]`` (sb3-contrib's MaskablePPO
        convention; the same mask is in the observation and ``info``)."""
        return self.product.action_mask[self._play.state].copy()

    def render(self):
        if self.render_mode == "ansi":
            return self.product.describe(self._play.state)
        return None


def register() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="deepcsrl.envs.gym_env:ProductGameEnv")


register()
