"""A PettingZoo AEC view of a product game: the turn-based zero-sum game as two agents.

Agents ``controller`` and ``environment``; whoever owns the current product state moves (the
environment also answers the k-copy game's dummy states with their one action ε'). Observation
per agent: ``{"observation": [game state, DRA state, copy], "action_mask": int8 [A*]}``; the mask
is the state's available actions for the agent to move and all zeros for the other (the
convention of PettingZoo's board games). After every move the controller receives the product's
reward (``1 − γ_B`` on B states) and the environment its negative; the move's discount is in
both agents' ``info["discount"]``. The game is infinite: no agent terminates, and both are
truncated after ``max_steps`` moves. An unavailable action raises ``ValueError``.

Needs the ``pettingzoo`` extra (``pip install 'deepcsrl[pettingzoo]'``)::

    from deepcsrl.envs.pettingzoo_env import ProductGameAEC
    env = ProductGameAEC(product)
    env.reset(seed=0)
    for agent in env.agent_iter():
        observation, reward, terminated, truncated, info = env.last()
        action = None if truncated else policy(agent, observation)
        env.step(action)
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import AECEnv

from deepcsrl.envs.play import SinglePlay
from deepcsrl.product import ProductGame

AGENTS = ("controller", "environment")  # index = the product's owner code


class ProductGameAEC(AECEnv):
    """One play of ``product`` as a two-agent AEC environment (see the module docstring)."""

    metadata = {"name": "deepcsrl_product_game_v0", "render_modes": ["ansi"],
                "is_parallelizable": False}

    def __init__(self, product: ProductGame, max_steps: int = 1000, random_start: bool = False,
                 render_mode: str | None = None) -> None:
        super().__init__()
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode={render_mode!r}: only 'ansi' is supported")
        self.product, self.max_steps, self.random_start = product, max_steps, random_start
        self.render_mode = render_mode
        self.possible_agents = list(AGENTS)
        p = product
        observation = spaces.Dict({
            "observation": spaces.MultiDiscrete([p.game.num_states, p.automaton.num_states,
                                                 p.num_copies]),
            "action_mask": spaces.MultiBinary(p.num_actions),
        })
        self.observation_spaces = {agent: observation for agent in AGENTS}
        self.action_spaces = {agent: spaces.Discrete(p.num_actions) for agent in AGENTS}
        self._play = SinglePlay(p)
        self._rng, _ = seeding.np_random(None)

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    def _mover(self) -> str:
        return AGENTS[int(self.product.owner[self._play.state])]

    def observe(self, agent: str) -> dict:
        mask = self.product.action_mask[self._play.state].astype(np.int8)
        if agent != self._mover():
            mask = np.zeros_like(mask)
        return {"observation": self._play.features(), "action_mask": mask}

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        if seed is not None:
            self._rng, _ = seeding.np_random(seed)
        self._play.reset(self._rng, (options or {}).get("random_start", self.random_start))
        self.agents = list(AGENTS)
        self.rewards = {agent: 0.0 for agent in AGENTS}
        self._cumulative_rewards = {agent: 0.0 for agent in AGENTS}
        self.terminations = {agent: False for agent in AGENTS}
        self.truncations = {agent: False for agent in AGENTS}
        self.infos = {agent: {"product_state": self._play.state} for agent in AGENTS}
        self.agent_selection = self._mover()

    def step(self, action) -> None:
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        action = int(action)
        if not self._play.is_available(action):
            raise ValueError(f"action {action} is not available to the {agent} in "
                             f"{self.product.describe(self._play.state)}")
        self._cumulative_rewards[agent] = 0.0
        reward, discount = self._play.step(action, self._rng)
        self.rewards = {"controller": reward, "environment": -reward}
        truncated = self._play.elapsed >= self.max_steps
        self.truncations = {a: truncated for a in self.agents}
        self.infos = {a: {"product_state": self._play.state, "discount": discount}
                      for a in self.agents}
        self.agent_selection = self._mover()
        self._accumulate_rewards()

    def render(self) -> str | None:
        if self.render_mode == "ansi":
            return self.product.describe(self._play.state)
        return None

    def close(self) -> None:
        pass
