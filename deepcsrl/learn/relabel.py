"""Counterfactual relabeling: one sampled game step teaches every DRA state and copy.

The automaton is known, the game is not. A sampled step of the game from ``s`` with action ``a``
to ``s'`` is the same game step whatever DRA state ``q`` and copy ``i`` the product was in, so it
is also a valid sample of the product transition

    (s, q, i) --a--> (s', δ(q, L(s)), i)     for every DRA state q and real copy i,

each with the reward and discount of its own source state. No transition probability is read:
only the sampled successor, the label of the state the play was in, and the automaton.
ε-switches and the dummies' ε' moves are not game steps and are kept as they are.

A controller's game step that the environment answered in the next step of the same play is
also relabeled as that pair of steps (:meth:`Relabeler.answers`): the sibling of the answer
starts where the controller's sibling arrived. Deep minimax-Q's consistent targets need the pair:
a one-step sibling of a stall (push into a wall, the environment answers None) bootstraps from
the environment's state, i.e. ``≈ γ·V``, and outnumbers the play's own stall transitions by
the DRA states and copies, so it would pull the stall back to the standard operator's gap.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from deepcsrl.envs.batched import BatchedProductEnv
from deepcsrl.games.game import CONTROLLER, ENVIRONMENT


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


@dataclass
class Answers:
    """The environment's answer to each sibling ``[T·N, M]`` of a :class:`Relabeled` rollout:
    from the sibling's ``next_state`` (the environment's state it moved to) the play's next
    game step, ``action`` to ``next_state``; use only where ``valid`` (the sibling is valid, its
    step was the controller's game step and the play's next step, in the same play, the
    environment's game step). Column 0 answers the original transition itself."""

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

    def game_step(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """``bool``, the shape of ``state``: the step is a move of the game in a real copy (not an
        ε-switch or a dummy's ε'), the only steps that have siblings."""
        env = self.env
        return (action < env.num_game_actions) & (env.copy[state] < env.num_pairs)

    def expand(self, state: torch.Tensor, action: torch.Tensor,
               next_state: torch.Tensor) -> Relabeled:
        """Shapes: ``[N]`` each → :class:`Relabeled` of shape ``[N, 1 + Q·k]``."""
        env = self.env
        s, s_next = env.game_state[state], env.game_state[next_state]  # [N]
        game_step = self.game_step(state, action)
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

    def answers(self, relabeled: Relabeled, state: torch.Tensor, action: torch.Tensor,
                next_state: torch.Tensor, ended: torch.Tensor) -> Answers:
        """The environment's answers to the siblings of a rollout's controller steps.

        Args:
            relabeled: :meth:`expand` of the rollout's steps flattened in order ``[T·N]``.
            state, action, next_state, ended: the rollout, ``[T, N]`` each (``ended``: the
                play restarted after the step, so the next step belongs to another episode).
        Returns:
            :class:`Answers` of shape ``[T·N, M]`` (the last step's are never valid: its answer
            is in the next rollout).
        """
        env = self.env
        T, N = state.shape
        M = relabeled.state.shape[1]
        arrived = relabeled.next_state.view(T, N, M)  # the environment's state in each sibling
        game_step = self.game_step(state, action)  # [T, N]
        controller_step = game_step & (env.owner[state] == CONTROLLER)
        # step t + 1 answers step t: the same play, the environment's game step from its successor
        answered = torch.zeros_like(controller_step)
        answered[:-1] = (controller_step[:-1] & ~ended[:-1] & (state[1:] == next_state[:-1])
                         & game_step[1:] & (env.owner[state[1:]] == ENVIRONMENT))
        answer = torch.cat([action[1:], action[-1:]])  # [T, N]: the action at t + 1
        after = env.game_state[torch.cat([next_state[1:], next_state[-1:]])]  # s'' [T, N]
        s_env = env.game_state[arrived]  # [T, N, M], the same game state in every column
        ends = env.product_index[after[..., None],
                                 env.automaton_step[s_env, env.dra_state[arrived]],
                                 env.copy[arrived]]
        valid = relabeled.valid.view(T, N, M) & answered[..., None] & (ends >= 0)
        return Answers(action=answer[..., None].expand(T, N, M).reshape(T * N, M),
                       next_state=ends.clamp(min=0).reshape(T * N, M),
                       valid=valid.reshape(T * N, M))
