"""Counterfactual relabeling: one sampled game step teaches every DRA state and copy.

The automaton is known, the game is not. A sampled step of the game from ``s`` with action ``a``
to ``s'`` is the same game step whatever DRA state ``q`` and copy ``i`` the product was in, so it
is also a valid sample of the product transition

    (s, q, i) --a--> (s', δ(q, L(s)), i)     for every DRA state q and real copy i,

each with the reward and discount of its own source state. No transition probability is read:
only the sampled successor, the label of the state the play was in, and the automaton.
ε-switches and the dummies' ε' moves are not game steps and are kept as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from deepcsrl.envs.batched import BatchedProductEnv


@dataclass
class Relabeled:
    """Transitions ``[N, M]`` (``M`` = DRA states × real copies); use only where ``valid``.

    Column 0 holds each original transition itself (valid for every play), the other columns its
    counterfactual siblings (valid where the original was a game step and the sibling's source is
    part of the product and not dead: a dead state's value is known to be 0, so its siblings
    would teach nothing).
    """

    state: torch.Tensor
    action: torch.Tensor
    next_state: torch.Tensor
    valid: torch.Tensor


class Relabeler:
    """Expands sampled transitions of a :class:`BatchedProductEnv` to all DRA states and copies."""

    def __init__(self, env: BatchedProductEnv) -> None:
        self.env = env
        S, Q, C = env.product_index.shape
        k = env.num_pairs
        device = env.device
        q, i = torch.meshgrid(torch.arange(Q, device=device), torch.arange(k, device=device),
                              indexing="ij")
        self._q, self._copy = q.reshape(-1), i.reshape(-1)  # [M']: every (q, real copy)
        self.width = 1 + Q * k

    def expand(self, state: torch.Tensor, action: torch.Tensor,
               next_state: torch.Tensor) -> Relabeled:
        """Shapes: ``[N]`` each → :class:`Relabeled` of shape ``[N, 1 + Q·k]``."""
        env = self.env
        s, s_next = env.game_state[state], env.game_state[next_state]  # [N]
        game_step = (action < env.num_game_actions) & (env.copy[state] < env.num_pairs)
        q, copy = self._q[None, :], self._copy[None, :]  # [1, M']
        source = env.product_index[s[:, None], q, copy]  # [N, M']
        target = env.product_index[s_next[:, None], env.automaton_step[s[:, None], q], copy]
        # the original is column 0; its own (q, copy) sibling would repeat it
        duplicate = (q == env.dra_state[state][:, None]) & (copy == env.copy[state][:, None])
        sibling_valid = (game_step[:, None] & (source >= 0) & ~duplicate
                         & ~env.dead[source.clamp(min=0)])
        states = torch.cat([state[:, None], source.clamp(min=0)], dim=1)
        next_states = torch.cat([next_state[:, None], target.clamp(min=0)], dim=1)
        valid = torch.cat([torch.ones_like(game_step[:, None]), sibling_valid], dim=1)
        actions = action[:, None].expand_as(states)
        return Relabeled(states, actions, next_states, valid)
