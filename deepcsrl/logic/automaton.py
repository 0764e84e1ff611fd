"""Deterministic, complete, transition-based Rabin automata as dense tables.

Letters are bitmasks over the automaton's sorted proposition list ``aps``: bit ``j`` of a letter is
set when ``aps[j]`` holds. For ``|aps| = n`` there are ``2**n`` letters.

Rabin pair ``i`` is ``(C_i, B_i)`` with transition-based marks: a run is accepted when for some
``i`` it takes edges in ``C_i`` finitely often and edges in ``B_i`` infinitely often. The tables
hold the raw marks of the automaton; the rule that an edge in both ``C_i`` and ``B_i`` counts as
``C_i`` only belongs to the product game's reward design, where it matters (for the automaton's
language it does not: such an edge taken infinitely often violates the pair either way).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from deepcsrl.errors import AutomatonError


@dataclass(frozen=True, eq=False)
class RabinAutomaton:
    """A deterministic complete Rabin automaton.

    Attributes:
        aps: sorted atomic propositions; bit ``j`` of a letter is ``aps[j]``.
        delta: ``int64 [Q, 2**len(aps)]``, ``delta[q, letter]`` is the successor state.
        fin: ``bool [Q, 2**len(aps), k]``, the edge ``(q, letter)`` is in ``C_i`` (the Fin set).
        inf: ``bool [Q, 2**len(aps), k]``, the edge ``(q, letter)`` is in ``B_i`` (the Inf set).
        initial: the initial state ``q0``.
        formula: the LTL formula it was translated from, if any (informational).
    """

    aps: tuple[str, ...]
    delta: np.ndarray
    fin: np.ndarray
    inf: np.ndarray
    initial: int = 0
    formula: str | None = None

    def __post_init__(self) -> None:
        delta, fin, inf = np.asarray(self.delta), np.asarray(self.fin), np.asarray(self.inf)
        if tuple(sorted(self.aps)) != tuple(self.aps) or len(set(self.aps)) != len(self.aps):
            raise AutomatonError(f"propositions must be sorted and distinct, got {self.aps}")
        num_letters = 2 ** len(self.aps)
        if delta.ndim != 2 or delta.shape[1] != num_letters or delta.shape[0] == 0:
            raise AutomatonError(f"delta must have shape [Q, {num_letters}], got {delta.shape}")
        num_states = delta.shape[0]
        if delta.min() < 0 or delta.max() >= num_states:
            raise AutomatonError("delta has successors outside [0, Q)")
        if fin.shape != inf.shape or fin.ndim != 3 or fin.shape[:2] != delta.shape:
            raise AutomatonError(
                f"fin and inf must have shape [Q, {num_letters}, k], got {fin.shape}, {inf.shape}"
            )
        if fin.shape[2] == 0:
            raise AutomatonError("a Rabin automaton needs at least one pair")
        if not 0 <= self.initial < num_states:
            raise AutomatonError(f"initial state {self.initial} outside [0, {num_states})")
        object.__setattr__(self, "delta", delta.astype(np.int64))
        object.__setattr__(self, "fin", fin.astype(bool))
        object.__setattr__(self, "inf", inf.astype(bool))
        for array in (self.delta, self.fin, self.inf):
            array.setflags(write=False)

    # sizes -------------------------------------------------------------------------------------
    @property
    def num_states(self) -> int:
        return int(self.delta.shape[0])

    @property
    def num_letters(self) -> int:
        return int(self.delta.shape[1])

    @property
    def num_pairs(self) -> int:
        return int(self.fin.shape[2])

    def dead_states(self) -> np.ndarray:
        """``bool [Q]``: states from which no run can take an edge of some ``B_i`` outside
        ``C_i`` again, whatever letters follow — so no run from there is accepted (that needs
        infinitely many such edges of one pair) and the product earns no reward from there
        (its reward is on B_i edges outside C_i): every product state with such a DRA state is
        worth exactly 0, for every strategy and every discount. A rejecting sink is the usual
        case (``G !a`` once ``a`` happened). Read from the automaton alone (all letters, as if
        any label could follow), so it is known to a model-free learner."""
        rewarding = (self.inf & ~self.fin).any(axis=(1, 2))  # [Q]: an edge out of q earns
        live = rewarding.copy()
        while True:  # backward closure: q is live when some letter leads to a live state
            grown = live | live[self.delta].any(axis=1)
            if (grown == live).all():
                return ~live
            live = grown

    # letters -----------------------------------------------------------------------------------
    def letter(self, propositions: Iterable[str], ignore_unknown: bool = False) -> int:
        """The letter (bitmask) of the set ``propositions``.

        Raises:
            AutomatonError: a proposition the automaton does not know, unless ``ignore_unknown``
                (a game may label states with propositions the formula does not mention).
        """
        letter = 0
        for name in propositions:
            if name in self.aps:
                letter |= 1 << self.aps.index(name)
            elif not ignore_unknown:
                raise AutomatonError(
                    f"unknown proposition {name!r}; the automaton knows {list(self.aps)}"
                )
        return letter

    def propositions(self, letter: int) -> frozenset[str]:
        """The set of propositions that hold in ``letter``."""
        if not 0 <= letter < self.num_letters:
            raise AutomatonError(f"letter {letter} outside [0, {self.num_letters})")
        return frozenset(ap for j, ap in enumerate(self.aps) if letter >> j & 1)

    # runs --------------------------------------------------------------------------------------
    def run(self, letters: Sequence[int], start: int | None = None) -> np.ndarray:
        """States visited reading ``letters``: ``int64 [len(letters) + 1]``, first the start."""
        states = np.empty(len(letters) + 1, dtype=np.int64)
        states[0] = self.initial if start is None else start
        for t, letter in enumerate(letters):
            states[t + 1] = self.delta[states[t], letter]
        return states

    def accepts_lasso(self, prefix: Sequence[int], loop: Sequence[int]) -> bool:
        """Whether the automaton accepts the infinite word ``prefix · loop^ω`` (letters)."""
        prefixes = np.asarray(prefix, dtype=np.int64).reshape(1, -1)
        loops = np.asarray(loop, dtype=np.int64).reshape(1, -1)
        return bool(self.accepts_lassos(prefixes, loops)[0])

    def accepts_lassos(self, prefixes: np.ndarray, loops: np.ndarray) -> np.ndarray:
        """Acceptance of ``B`` lasso words at once.

        Args:
            prefixes: ``int [B, p]`` letters (``p`` may be 0).
            loops: ``int [B, l]`` letters, ``l >= 1``.

        Returns:
            ``bool [B]``: whether ``prefixes[b] · loops[b]^ω`` is accepted.
        """
        prefixes, loops = np.asarray(prefixes, dtype=np.int64), np.asarray(loops, dtype=np.int64)
        if loops.ndim != 2 or loops.shape[1] == 0 or prefixes.shape[0] != loops.shape[0]:
            raise AutomatonError("need prefixes [B, p] and non-empty loops [B, l]")
        states = np.full(loops.shape[0], self.initial, dtype=np.int64)
        for t in range(prefixes.shape[1]):
            states = self.delta[states, prefixes[:, t]]
        # The state at the start of each lap is eventually periodic with pre-period and period at
        # most Q: after Q laps we are on the cycle, and the next Q laps cover all of it.
        for _ in range(self.num_states):
            for t in range(loops.shape[1]):
                states = self.delta[states, loops[:, t]]
        fin_seen = np.zeros((loops.shape[0], self.num_pairs), dtype=bool)
        inf_seen = np.zeros_like(fin_seen)
        for _ in range(self.num_states):
            for t in range(loops.shape[1]):
                fin_seen |= self.fin[states, loops[:, t]]
                inf_seen |= self.inf[states, loops[:, t]]
                states = self.delta[states, loops[:, t]]
        return np.any(inf_seen & ~fin_seen, axis=1)

    def summary(self) -> str:
        return f"{self.num_states} states, {self.num_pairs} Rabin pairs, APs {list(self.aps)}"
