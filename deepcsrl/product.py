"""The product game G×A and the k-copy game G* (paper Definitions 4 and 5), with rewards and
discounts per state (paper Theorem 1).

A product state is ``(s, q, c)``: game state ``s``, automaton state ``q`` and copy ``c``. Copies
``0..k-1`` are the k copies of G×A, one per Rabin pair; for ``k > 1`` copy ``k + j`` of a controller
state ``s`` is the dummy environment state entered by ``ε_j`` (paper: ⟨s, k+j⟩). With one pair the
product is G×A itself and has no ε-actions.

Semantics (see DESIGN.md):

* The automaton reads the label of the current state: ``(s, q)`` moves to ``(s', δ(q, L(s)))``.
* The marks of the edge ``δ(q, L(s))`` put ``(s, q, i)`` in ``C_i`` and/or ``B_i``; ``C`` wins
  when both (the automaton tables already have ``B_i ∩ C_i = ∅``).
* Game actions earn the state's reward ``R`` (``1 - γ_B`` in B) and discount ``Γ`` (``γ_B`` in B,
  ``γ_C`` in C, ``γ`` elsewhere). ε-actions earn nothing and do not discount; the dummy state's
  only action ε' enters copy ``j`` discounted by ``γ_C`` (dummies are in C*). A switch is worth
  exactly ``γ_C · V(s, q, j)``, so switching forever is worth 0.

Which states are kept: everything reachable from ``(s, q0, 0)`` for *every* game state ``s``, so
that episodes can start anywhere and per-cell tables can be read off. Actions are numbered
``0..A-1`` (the game's), then ``A + j`` for ``ε_j``; a dummy state's ε' is action 0.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from deepcsrl.errors import DeepCSRLError
from deepcsrl.games.game import CONTROLLER, ENVIRONMENT, StochasticGame
from deepcsrl.graphs import reachable
from deepcsrl.logic.automaton import RabinAutomaton

PAPER_DISCOUNTS = (0.99, 0.9999, 0.999999)
"""The paper's ``(γ_C, γ_B, γ)``."""

DEFAULT_MAX_STATES = 20_000_000


class ProductError(DeepCSRLError, ValueError):
    """A product that cannot be built: unknown propositions, bad discounts, too large."""


@dataclass(frozen=True)
class Discounts:
    """``γ_C < γ_B < γ < 1``: discount in C states, in B states (reward ``1 - γ_B``), elsewhere."""

    gamma_c: float = PAPER_DISCOUNTS[0]
    gamma_b: float = PAPER_DISCOUNTS[1]
    gamma: float = PAPER_DISCOUNTS[2]

    def __post_init__(self) -> None:
        if not 0 < self.gamma_c < self.gamma_b < self.gamma < 1:
            raise ProductError(
                "discounts must satisfy 0 < gamma_c < gamma_b < gamma < 1, got "
                f"gamma_c={self.gamma_c}, gamma_b={self.gamma_b}, gamma={self.gamma}"
            )

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.gamma_c, self.gamma_b, self.gamma)

    def shortened(self, factor: float) -> Discounts:
        """Every horizon ``1/(1−γ)`` divided by ``factor`` ≥ 1 (each ``1 − γ`` multiplied by
        it), so the order ``γ_C < γ_B < γ`` holds; ``factor`` 1 gives these discounts exactly.

        Raises:
            ProductError: ``factor`` < 1, or one that would make ``γ_C`` ≤ 0.
        """
        if factor < 1:
            raise ProductError(f"a horizon can only be shortened by a factor >= 1, got {factor}")
        if factor == 1:
            return self
        if factor * (1.0 - self.gamma_c) >= 1.0:
            raise ProductError(
                f"shortening every horizon {factor:g}-fold would make gamma_c "
                f"{1.0 - factor * (1.0 - self.gamma_c):g} <= 0 (gamma_c={self.gamma_c}); the "
                f"factor must stay below {1.0 / (1.0 - self.gamma_c):g}")
        return Discounts(*(1.0 - factor * (1.0 - g) for g in self.as_tuple()))


def state_rewards(in_b: np.ndarray, in_c: np.ndarray,
                  discounts: Discounts) -> tuple[np.ndarray, np.ndarray]:
    """The paper's reward and discount of each product state, ``float64 [P]`` each: ``1 − γ_B``
    and ``γ_B`` in B, 0 and ``γ_C`` in C, 0 and ``γ`` elsewhere (``in_b`` excludes C already)."""
    reward = np.where(in_b, 1.0 - discounts.gamma_b, 0.0)
    discount = np.where(in_b, discounts.gamma_b, np.where(in_c, discounts.gamma_c,
                                                          discounts.gamma))
    return reward, discount


@dataclass(frozen=True, eq=False)
class ProductGame:
    """The k-copy product game G* of a game and a Rabin automaton, over its kept states.

    Shapes: ``P`` kept states, ``A* = A + k`` actions (``A`` when ``k = 1``), ``K`` branching.

    Attributes:
        game_state, dra_state, copy: ``int64 [P]``, the components of each product state.
        owner: ``int8 [P]``; dummy states belong to the environment.
        action_mask: ``bool [P, A*]``.
        successors, probabilities: ``[P, A*, K]`` padded like :class:`StochasticGame`'s.
        reward, discount: ``float64 [P]``, earned by game actions (and ε' at dummies).
        fin, inf: ``bool [P, k]``, the automaton marks of the state's edge, for every pair
            (all False at dummies): what the LTL formula's satisfaction depends on.
        in_b, in_c: ``bool [P]``, membership in B* and C* of the k-copy game's single pair.
        next_dra_state: ``int64 [S, Q]``, ``δ(q, L(s))``: the automaton's step on reading game
            state s in DRA state q (over all combinations, kept or not).
        start: index of ``(s0, q0, 0)``.
    """

    game: StochasticGame
    automaton: RabinAutomaton
    discounts: Discounts
    game_state: np.ndarray
    dra_state: np.ndarray
    copy: np.ndarray
    owner: np.ndarray
    action_mask: np.ndarray
    successors: np.ndarray
    probabilities: np.ndarray
    reward: np.ndarray
    discount: np.ndarray
    fin: np.ndarray
    inf: np.ndarray
    in_b: np.ndarray
    in_c: np.ndarray
    next_dra_state: np.ndarray
    start: int
    _index: np.ndarray  # int64 [S * Q * C]: compact index of each full index, or -1

    # sizes -------------------------------------------------------------------------------------
    @property
    def num_states(self) -> int:
        return int(self.owner.shape[0])

    @property
    def num_actions(self) -> int:
        return int(self.action_mask.shape[1])

    @property
    def num_game_actions(self) -> int:
        return self.game.num_actions

    @property
    def num_pairs(self) -> int:
        return self.automaton.num_pairs

    @property
    def num_copies(self) -> int:
        """Copies per (s, q) in the index space: ``2k`` with ε-actions, else 1."""
        return 2 * self.num_pairs if self.num_pairs > 1 else 1

    @property
    def is_dummy(self) -> np.ndarray:
        return self.copy >= self.num_pairs

    @property
    def is_dead(self) -> np.ndarray:
        """``bool [P]``: the DRA state is dead (:meth:`RabinAutomaton.dead_states`), so the
        state is worth exactly 0 — discounted and satisfaction alike — whatever both players
        do; known from the automaton alone."""
        return self.automaton.dead_states()[self.dra_state]

    # indices -----------------------------------------------------------------------------------
    def encode(self, game_state, dra_state, copy=0) -> np.ndarray | int:
        """Compact index of ``(s, q, c)``; ``-1`` where that state is not kept. Vectorized."""
        s, q, c = (np.asarray(v, dtype=np.int64) for v in (game_state, dra_state, copy))
        Q, C = self.automaton.num_states, self.num_copies
        valid = (0 <= s) & (s < self.game.num_states) & (0 <= q) & (q < Q) & (0 <= c) & (c < C)
        full = np.where(valid, (s * Q + q) * C + c, 0)
        result = np.where(valid, self._index[full], -1)
        return int(result) if result.ndim == 0 else result

    def decode(self, index) -> tuple:
        """``(game_state, dra_state, copy)`` of compact indices. Vectorized."""
        return self.game_state[index], self.dra_state[index], self.copy[index]

    def is_epsilon(self, actions) -> np.ndarray:
        """Whether the actions are ε_j switches (only controller states have them)."""
        return np.asarray(actions) >= self.num_game_actions

    def with_discounts(self, discounts: Discounts) -> ProductGame:
        """The same product under other discounts (same B and C states, new rewards)."""
        reward, discount = state_rewards(self.in_b, self.in_c, discounts)
        for value in (reward, discount):
            value.setflags(write=False)
        return replace(self, discounts=discounts, reward=reward, discount=discount)

    def reward_discount(self, states, actions) -> tuple[np.ndarray, np.ndarray]:
        """Reward and discount of taking ``actions`` in ``states`` (ε: 0 and 1). Vectorized."""
        epsilon = self.is_epsilon(actions)
        return (np.where(epsilon, 0.0, self.reward[states]),
                np.where(epsilon, 1.0, self.discount[states]))

    def action_name(self, state: int, action: int) -> str:
        if self.is_dummy[state]:
            return "eps'"
        if action >= self.num_game_actions:
            return f"eps_{action - self.num_game_actions + 1}"
        return self.game.action_name(int(self.game_state[state]), action)

    def describe(self, state: int) -> str:
        s, q, c = (int(v) for v in self.decode(state))
        k = self.num_pairs
        kind = f"dummy for copy {c - k + 1}" if c >= k else f"copy {c + 1}"
        return f"game state {self.game.name(s)}, DRA state {q}, {kind}"

    def summary(self) -> str:
        dummies = ", with dummies" if self.num_pairs > 1 else ""
        return (f"{self.num_states} product states ({self.game.num_states} game states × "
                f"{self.automaton.num_states} DRA states × {self.num_pairs} copies, reachable "
                f"part{dummies}), {self.num_actions} actions, {int(self.is_dead.sum())} dead "
                "(worth 0 whatever is played)")


def game_letters(game: StochasticGame, automaton: RabinAutomaton) -> np.ndarray:
    """The automaton letter of each game state's label: ``int64 [S]``.

    Raises:
        ProductError: the formula uses a proposition the game does not have.

    Warns:
        UserWarning: a proposition the game declares but no state carries (the formula then
            reads it as always false).
    """
    unknown = [ap for ap in automaton.aps if ap not in game.aps]
    if unknown:
        raise ProductError(
            f"the formula uses proposition(s) {unknown} that the game does not have; the game's "
            f"propositions are {list(game.aps)}"
        )
    letters = np.zeros(game.num_states, dtype=np.int64)
    for j, ap in enumerate(automaton.aps):
        held = (game.labels >> game.aps.index(ap)) & 1
        if not held.any():
            warnings.warn(f"no state of the game carries proposition {ap!r}; the formula reads "
                          "it as always false", stacklevel=3)
        letters |= held << j
    return letters


def build_product(
    game: StochasticGame,
    automaton: RabinAutomaton,
    discounts: Discounts | None = None,
    max_states: int = DEFAULT_MAX_STATES,
) -> ProductGame:
    """The k-copy product game over the states reachable from every ``(s, q0, 0)``.

    Raises:
        ProductError: unknown propositions, or more than ``max_states`` predicted states (checked
            before anything large is allocated).
    """
    discounts = discounts or Discounts()
    S, Q, k = game.num_states, automaton.num_states, automaton.num_pairs
    C = 2 * k if k > 1 else 1
    A, K = game.num_actions, game.max_branching
    controller = game.owner == CONTROLLER
    predicted = S * Q * k + (int(controller.sum()) * Q * k if k > 1 else 0)
    if predicted > max_states:
        raise ProductError(
            f"the product would have up to {predicted} states ({S} game states × {Q} DRA states "
            f"× {k} copies{' + dummies' if k > 1 else ''}), above max_states={max_states}"
        )
    letters = game_letters(game, automaton)
    next_q = automaton.delta[:, letters].T  # [S, Q]: δ(q, L(s))

    # --- reachability over the full index space (s * Q + q) * C + c ----------------------------
    full = S * Q * C
    s_grid, q_grid = np.meshgrid(np.arange(S), np.arange(Q), indexing="ij")  # [S, Q]
    sources, targets = [], []
    for c in range(k):  # game moves inside copy c
        src = (s_grid * Q + q_grid) * C + c  # [S, Q]
        dst = (game.successors[:, None, :, :] * Q + next_q[:, :, None, None]) * C + c
        used = np.broadcast_to((game.probabilities > 0)[:, None], dst.shape)
        sources.append(np.broadcast_to(src[:, :, None, None], dst.shape)[used])
        targets.append(dst[used])
    if k > 1:  # ε_j to the dummy (s, q, k + j), and ε' from it into copy j
        ctrl_s, ctrl_q = s_grid[controller].ravel(), q_grid[controller].ravel()
        base = (ctrl_s * Q + ctrl_q) * C
        for c in range(k):
            for j in range(k):
                sources.append(base + c)
                targets.append(base + k + j)
            sources.append(base + k + c)
            targets.append(base + c)
    roots = (np.arange(S) * Q + automaton.initial) * C
    reached = reachable(full, np.concatenate(sources), np.concatenate(targets), roots)
    kept = np.flatnonzero(reached)
    index = np.full(full, -1, dtype=np.int64)
    index[kept] = np.arange(len(kept))

    # --- arrays over kept states ----------------------------------------------------------------
    s, q, c = kept // C // Q, kept // C % Q, kept % C
    dummy = c >= k
    real = ~dummy
    P = len(kept)
    A_star = A + k if k > 1 else A
    owner = np.where(dummy, ENVIRONMENT, game.owner[s]).astype(np.int8)
    mask = np.zeros((P, A_star), dtype=bool)
    successors = np.zeros((P, A_star, K), dtype=np.int64)
    probabilities = np.zeros((P, A_star, K))
    # game moves of real states
    mask[real, :A] = game.action_mask[s[real]]
    nxt = (game.successors[s[real]] * Q + next_q[s[real], q[real]][:, None, None]) * C \
        + c[real][:, None, None]
    probabilities[real, :A] = game.probabilities[s[real]]
    successors[real, :A] = np.where(probabilities[real, :A] > 0, index[nxt], 0)
    if k > 1:
        ctrl_real = real & (game.owner[s] == CONTROLLER)
        base = (s * Q + q) * C
        for j in range(k):
            mask[ctrl_real, A + j] = True
            successors[ctrl_real, A + j, 0] = index[base[ctrl_real] + k + j]
            probabilities[ctrl_real, A + j, 0] = 1.0
        mask[dummy, 0] = True
        successors[dummy, 0, 0] = index[base[dummy] + c[dummy] - k]
        probabilities[dummy, 0, 0] = 1.0
    if (successors[probabilities > 0] < 0).any():  # reachability guarantees this cannot happen
        raise AssertionError("a kept state has a successor that was not kept")

    # --- acceptance, reward and discount --------------------------------------------------------
    fin = np.zeros((P, k), dtype=bool)
    inf = np.zeros((P, k), dtype=bool)
    fin[real] = automaton.fin[q[real], letters[s[real]]]
    inf[real] = automaton.inf[q[real], letters[s[real]]] & ~fin[real]  # C wins
    own = np.minimum(c, k - 1)
    in_c = dummy | fin[np.arange(P), own]
    in_b = real & inf[np.arange(P), own] & ~in_c
    reward, discount = state_rewards(in_b, in_c, discounts)
    start = int(index[(game.start * Q + automaton.initial) * C])
    arrays = dict(game_state=s, dra_state=q, copy=c, owner=owner, action_mask=mask,
                  successors=successors, probabilities=probabilities, reward=reward,
                  discount=discount, fin=fin, inf=inf, in_b=in_b, in_c=in_c,
                  next_dra_state=next_q)
    for value in arrays.values():
        value.setflags(write=False)
    return ProductGame(game=game, automaton=automaton, discounts=discounts, start=start,
                       _index=index, **arrays)
