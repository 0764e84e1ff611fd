"""From a deterministic automaton with any acceptance condition to a :class:`RabinAutomaton`.

Input: dense tables of a deterministic complete automaton whose edges carry acceptance marks
(``marks[q, letter, m]``) and its acceptance condition in DNF (see :mod:`.acceptance`). Each DNF
clause becomes one Rabin pair: its Fin literals merge into one C set (``Fin(a) & Fin(b)`` is
``Fin(a ∪ b)``), its single Inf literal is the B set. A clause with several Inf literals is a
*generalized* Rabin pair; :func:`rabinize` either degeneralizes it (a round-robin counter per such
pair, multiplying the states by the number of Inf sets) or refuses, as asked.

Edges in both C_i and B_i are taken out of B_i (the same language, and the rule the reward design
needs), pairs that can never accept or that another pair implies are removed, and only states
reachable from the initial state are kept.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from deepcsrl.errors import AutomatonError
from deepcsrl.logic.acceptance import Clause, Literal
from deepcsrl.logic.automaton import RabinAutomaton


def rabinize(
    aps: tuple[str, ...],
    delta: np.ndarray,
    marks: np.ndarray,
    initial: int,
    clauses: list[Clause],
    *,
    degeneralize: bool,
    max_states: int,
    formula: str | None = None,
) -> RabinAutomaton:
    """Build the Rabin automaton of a marked deterministic automaton.

    Args:
        aps: sorted propositions; letters are bitmasks over them.
        delta: ``int [Q, L]`` successor table.
        marks: ``bool [Q, L, M]``, edge ``(q, letter)`` carries mark ``m``.
        initial: initial state.
        clauses: the acceptance condition in DNF over the marks.
        degeneralize: turn generalized Rabin clauses into plain pairs (else raise on them).
        max_states: refuse results with more states than this (checked before building).

    Raises:
        AutomatonError: a clause with several Inf sets and ``degeneralize=False``, a mark outside
            ``[0, M)``, or a result larger than ``max_states``.
    """
    num_states, num_letters = delta.shape
    fin_sets: list[np.ndarray] = []  # per clause: bool [Q, L]
    inf_sets: list[list[np.ndarray]] = []  # per clause: list of bool [Q, L]
    for clause in clauses:
        fin = np.zeros((num_states, num_letters), dtype=bool)
        infs = []
        for literal in sorted(clause, key=str):
            edges = _edges_of(literal, marks)
            if literal.kind == "Fin":
                fin |= edges
            else:
                infs.append(edges)
        if not infs:
            infs = [np.ones((num_states, num_letters), dtype=bool)]  # Inf(t)
        if any(not s.any() for s in infs):
            continue  # an Inf set that no edge carries: the clause can never hold
        fin_sets.append(fin)
        inf_sets.append(infs)

    generalized = [i for i, infs in enumerate(inf_sets) if len(infs) > 1]
    if generalized and not degeneralize:
        shown = " | ".join(
            "(" + " & ".join(str(lit) for lit in sorted(clauses[i], key=str)) + ")"
            for i in range(len(clauses))
            if len([lit for lit in clauses[i] if lit.kind == "Inf"]) > 1
        )
        raise AutomatonError(
            "acceptance is generalized Rabin, not Rabin as read: the clause(s) "
            f"{shown} need several Inf sets at once"
        )
    counter_sizes = [len(inf_sets[i]) for i in generalized]
    predicted = num_states * math.prod(counter_sizes)  # exact: int64 would wrap around
    if predicted > max_states:
        raise AutomatonError(
            f"the Rabin automaton would have up to {predicted} states (limit max_states="
            f"{max_states})"
        )

    delta_r, fin_r, inf_r, initial_r = _product_with_counters(
        delta, initial, fin_sets, inf_sets, generalized
    )
    if delta_r.shape[0] > max_states:
        raise AutomatonError(
            f"the Rabin automaton has {delta_r.shape[0]} states (limit max_states={max_states})"
        )
    fin_r, inf_r = _simplify_pairs(fin_r, inf_r)
    return RabinAutomaton(aps, delta_r, fin_r, inf_r, initial_r, formula=formula)


def _edges_of(literal: Literal, marks: np.ndarray) -> np.ndarray:
    if literal.mark >= marks.shape[2]:
        raise AutomatonError(
            f"acceptance uses set {literal.mark} but the automaton declares {marks.shape[2]} sets"
        )
    edges = marks[:, :, literal.mark]
    return ~edges if literal.complemented else edges.copy()


def _product_with_counters(delta, initial, fin_sets, inf_sets, generalized):
    """Reachable part of the automaton × one round-robin counter per generalized clause.

    A counter ``c`` for a clause with Inf sets ``I_0..I_{m-1}`` waits for ``I_c``; an edge advances
    it past every consecutive set it belongs to, and completing the round (reaching ``m``) marks
    the edge B and restarts at 0. Hence B is taken infinitely often iff every ``I_j`` is.
    Returns ``delta [Q', L]``, ``fin [Q', L, k]``, ``inf [Q', L, k]`` and the initial state.
    """
    num_letters = delta.shape[1]
    num_pairs = len(fin_sets)
    start = (initial,) + (0,) * len(generalized)
    index = {start: 0}
    queue = deque([start])
    rows_delta, rows_fin, rows_inf = [], [], []
    while queue:
        state = queue.popleft()
        q, counters = state[0], state[1:]
        successors = delta[q]  # [L]
        fin_row = np.zeros((num_letters, max(num_pairs, 1)), dtype=bool)
        inf_row = np.zeros((num_letters, max(num_pairs, 1)), dtype=bool)
        next_counters = np.tile(np.asarray(counters, dtype=np.int64), (num_letters, 1))
        for i in range(num_pairs):
            fin_row[:, i] = fin_sets[i][q]
            if i not in generalized:
                inf_row[:, i] = inf_sets[i][0][q]
                continue
            g = generalized.index(i)
            # membership[p, letter]: the edge is in Inf set p; row m (past the last) is False
            membership = np.stack([s[q] for s in inf_sets[i]] + [np.zeros(num_letters, bool)])
            position = np.full(num_letters, counters[g], dtype=np.int64)
            for _ in range(len(inf_sets[i])):  # advance past consecutive sets the edge is in
                position += membership[position, np.arange(num_letters)]
            completed = position >= len(inf_sets[i])
            inf_row[:, i] = completed
            next_counters[:, g] = np.where(completed, 0, position)
        row = np.empty(num_letters, dtype=np.int64)
        for letter in range(num_letters):
            target = (int(successors[letter]),) + tuple(int(c) for c in next_counters[letter])
            if target not in index:
                index[target] = len(index)
                queue.append(target)
            row[letter] = index[target]
        rows_delta.append(row)
        rows_fin.append(fin_row)
        rows_inf.append(inf_row)
    return np.stack(rows_delta), np.stack(rows_fin), np.stack(rows_inf), 0


def _simplify_pairs(fin: np.ndarray, inf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Make B and C disjoint, drop pairs that never accept or that another pair implies.

    At least one pair is kept (a never-accepting one when the language is empty).
    Pair ``i`` never accepts when ``B_i ⊆ C_i``. Pair ``i`` is implied by pair ``j`` when
    ``C_j ⊆ C_i`` and ``B_i ⊆ B_j`` (every run that ``i`` accepts, ``j`` accepts).
    """
    inf = inf & ~fin  # an edge in both C_i and B_i counts as C_i only (same language)
    num_pairs = fin.shape[2]
    alive = [i for i in range(num_pairs) if (inf[:, :, i] & ~fin[:, :, i]).any()]
    kept: list[int] = []
    for i in alive:
        implied = False
        for j in alive:
            if j == i:
                continue
            c_inside = not (fin[:, :, j] & ~fin[:, :, i]).any()
            b_inside = not (inf[:, :, i] & ~inf[:, :, j]).any()
            # between two equal pairs keep the first one
            same = c_inside and not (fin[:, :, i] & ~fin[:, :, j]).any() and \
                not (inf[:, :, j] & ~inf[:, :, i]).any()
            if c_inside and b_inside and (not same or j < i):
                implied = True
                break
        if not implied:
            kept.append(i)
    if not kept:  # the language is empty: one pair that never accepts
        shape = fin.shape[:2] + (1,)
        return np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
    return fin[:, :, kept], inf[:, :, kept]
