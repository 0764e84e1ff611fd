"""Conversion between Spot automata (``spot.twa_graph``) and dense tables.

Spot is used for what it does well (parsing LTL and HOA, translation, BDD labels, printing HOA);
everything downstream works on the dense tables of :class:`RabinAutomaton`.
"""

from __future__ import annotations

from collections.abc import Iterable

import buddy
import numpy as np
import spot

from deepcsrl.errors import AutomatonError
from deepcsrl.logic.acceptance import rabin_acceptance_string
from deepcsrl.logic.automaton import RabinAutomaton

MAX_APS = 16
"""Most propositions a dense letter table supports (2**16 letters per state)."""


def tables_from_spot(
    aut: spot.twa_graph, extra_aps: Iterable[str] = ()
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, int, str]:
    """Dense tables of a deterministic Spot automaton.

    Incomplete automata are completed first with ``spot.complete`` (a rejecting sink; Spot adjusts
    the acceptance condition if it must, e.g. for ``t``).

    Args:
        aut: a deterministic, existential automaton.
        extra_aps: propositions to include although the automaton does not mention them (e.g.
            those of a formula that Spot simplified away), so letters match the formula's APs.

    Returns:
        ``(aps, delta [Q, L], marks [Q, L, M], initial, acceptance)`` with ``aps`` sorted and
        ``acceptance`` the condition as Spot prints it.

    Raises:
        AutomatonError: the automaton is alternating or not deterministic, or has too many APs.
    """
    if not aut.is_existential():
        raise AutomatonError("the automaton has universal branching (alternating); need a DRA")
    if not spot.is_deterministic(aut):
        raise AutomatonError("the automaton is not deterministic")
    if not spot.is_complete(aut):
        aut = spot.complete(aut)
    aps = tuple(sorted({ap.ap_name() for ap in aut.ap()} | set(extra_aps)))
    if len(aps) > MAX_APS:
        raise AutomatonError(f"{len(aps)} propositions; at most {MAX_APS} are supported")
    holds = _letter_bits(aut, aps)
    num_states, num_sets = aut.num_states(), aut.num_sets()
    delta = np.full((num_states, 1 << len(aps)), -1, dtype=np.int64)
    marks = np.zeros((num_states, 1 << len(aps), num_sets), dtype=bool)
    # BDD node id -> the letters it holds for, shared by every edge's condition
    truth = {buddy.bddtrue.id(): np.ones(1 << len(aps), dtype=bool),
             buddy.bddfalse.id(): np.zeros(1 << len(aps), dtype=bool)}
    for q in range(num_states):
        for edge in aut.out(q):
            letters = _letters_of(edge.cond, holds, truth)
            delta[q, letters] = edge.dst
            marks[np.ix_([q], np.flatnonzero(letters), list(edge.acc.sets()))] = True
    if (delta < 0).any():  # cannot happen after spot.complete; guard the invariant anyway
        q, letter = np.argwhere(delta < 0)[0]
        raise AutomatonError(f"state {q} has no edge for letter {letter}")
    return aps, delta, marks, aut.get_init_state_number(), str(aut.get_acceptance())


def _letter_bits(aut: spot.twa_graph, aps: tuple[str, ...]) -> dict[int, np.ndarray]:
    """For each of ``aut``'s BDD variables, the letters (bit j set: ``aps[j]`` holds) in which
    its proposition holds: ``{variable: bool [2**len(aps)]}``."""
    letters = np.arange(1 << len(aps))
    return {aut.register_ap(ap): (letters >> j & 1).astype(bool) for j, ap in enumerate(aps)}


def _letters_of(cond, holds: dict[int, np.ndarray], truth: dict[int, np.ndarray]) -> np.ndarray:
    """The letters (``bool [2**len(aps)]``) that satisfy the BDD ``cond``, evaluated on all of
    them at once by a descent through its nodes (memoised in ``truth`` by node id, which holds
    the constants) — not one BDD conjunction per letter, which took ten seconds for an automaton
    over a dozen propositions."""
    key = cond.id()
    if key not in truth:
        truth[key] = np.where(holds[buddy.bdd_var(cond)],
                              _letters_of(buddy.bdd_high(cond), holds, truth),
                              _letters_of(buddy.bdd_low(cond), holds, truth))
    return truth[key]


def to_spot(automaton: RabinAutomaton, bdd_dict=None) -> spot.twa_graph:
    """A Spot automaton with the same language: Rabin pair i is ``Fin(2i) & Inf(2i+1)``.

    ``bdd_dict``: Spot's BDD dictionary to register the propositions in; Spot's operations on two
    automata (``spot.are_equivalent``, products) need both to share one.
    """
    aut = spot.make_twa_graph(bdd_dict if bdd_dict is not None else spot.make_bdd_dict())
    variables = [buddy.bdd_ithvar(aut.register_ap(ap)) for ap in automaton.aps]
    aut.set_acceptance(2 * automaton.num_pairs, rabin_acceptance_string(automaton.num_pairs))
    aut.new_states(automaton.num_states)
    aut.set_init_state(automaton.initial)
    for q in range(automaton.num_states):
        # one edge per (successor, marks), its label the union of the letters that take it
        groups: dict[tuple, object] = {}
        for letter in range(automaton.num_letters):
            sets = tuple(
                [2 * i for i in np.flatnonzero(automaton.fin[q, letter])]
                + [2 * i + 1 for i in np.flatnonzero(automaton.inf[q, letter])]
            )
            key = (int(automaton.delta[q, letter]), tuple(sorted(sets)))
            cube = buddy.bddtrue
            for j, variable in enumerate(variables):
                cube &= variable if letter >> j & 1 else buddy.bdd_not(variable)
            groups[key] = groups.get(key, buddy.bddfalse) | cube
        for (dst, sets), label in groups.items():
            aut.new_edge(q, dst, label, [int(s) for s in sets])
    aut.prop_state_acc(False)
    aut.prop_universal(True)
    aut.prop_complete(True)
    return aut
