"""LTL → deterministic Rabin automaton, by Spot.

Spot offers two deterministic outputs that fit: ``parity`` (always Rabin-expressible: each parity
clause is one pair) and ``generic`` (often smaller, with an acceptance condition that may be
generalized Rabin). We convert both to Rabin pairs and keep the one with the smallest ``|Q|·k``
(the size of the k-copy product per game state); ties go to fewer pairs.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import spot

from deepcsrl.errors import AutomatonError
from deepcsrl.logic.acceptance import parse_acceptance
from deepcsrl.logic.automaton import RabinAutomaton
from deepcsrl.logic.formula import atomic_propositions, parse_formula
from deepcsrl.logic.rabinize import rabinize
from deepcsrl.logic.spot_tables import MAX_APS, tables_from_spot
from deepcsrl.timeouts import ChildFailed, call_with_timeout

log = logging.getLogger(__name__)

DEFAULT_MAX_STATES = 10_000
"""Default limit on the states of a translated automaton."""

CANDIDATES = ("parity", "generic")


@dataclass(frozen=True)
class Candidate:
    """One of Spot's deterministic outputs, converted to Rabin pairs (or why it could not be)."""

    name: str
    automaton: RabinAutomaton | None
    error: str | None = None

    @property
    def size(self) -> int | None:
        """``|Q| · k``, the number of (DRA state, copy) combinations per game state."""
        if self.automaton is None:
            return None
        return self.automaton.num_states * self.automaton.num_pairs

    def describe(self) -> str:
        if self.automaton is None:
            return f"{self.name}: failed ({self.error})"
        a = self.automaton
        return f"{self.name}: {a.num_states} states, {a.num_pairs} pairs (|Q|·k = {self.size})"


@dataclass(frozen=True)
class Translation:
    """The chosen automaton and every candidate considered."""

    formula: str
    automaton: RabinAutomaton
    chosen: str
    candidates: tuple[Candidate, ...]

    def summary(self) -> str:
        lines = [f"formula: {self.formula}", f"chosen: {self.chosen}"]
        lines += ["  " + c.describe() for c in self.candidates]
        return "\n".join(lines)


def translate(formula: str, max_states: int = DEFAULT_MAX_STATES,
              timeout_s: float | None = None) -> RabinAutomaton:
    """The smallest deterministic complete Rabin automaton Spot gives for ``formula``.

    Args:
        timeout_s: give up on a candidate whose translation by Spot takes longer (it then runs
            in a child process that is killed; None: no limit, in this process).

    Raises:
        FormulaError: the formula does not parse.
        AutomatonError: every candidate needs more than ``max_states`` states or time.
    """
    return translate_with_candidates(formula, max_states, timeout_s).automaton


def translate_with_candidates(formula: str, max_states: int = DEFAULT_MAX_STATES,
                              timeout_s: float | None = None) -> Translation:
    """Like :func:`translate`, also reporting the size of every candidate."""
    parsed = parse_formula(formula)
    aps = atomic_propositions(parsed)
    if len(aps) > MAX_APS:
        raise AutomatonError(f"{len(aps)} propositions; at most {MAX_APS} are supported")
    candidates = tuple(
        _candidate(parsed, formula, aps, output, max_states, timeout_s) for output in CANDIDATES
    )
    usable = [c for c in candidates if c.automaton is not None]
    if not usable:
        reasons = "; ".join(c.describe() for c in candidates)
        raise AutomatonError(f"no deterministic Rabin automaton for {formula!r}: {reasons}")
    best = min(usable, key=lambda c: (c.size, c.automaton.num_pairs))
    translation = Translation(formula, best.automaton, best.name, candidates)
    log.info("translated %s", translation.summary())
    return translation


def _spot_translate(formula: spot.formula, output: str, max_states: int) -> spot.twa_graph:
    # det-max-states stops Spot's determinization early instead of exhausting memory; Spot then
    # returns a nondeterministic automaton, which we report as too large.
    return spot.translate(
        formula, "deterministic", output, "complete", xargs=f"det-max-states={max_states}"
    )


def _spot_translate_in_child(formula: spot.formula, output: str, max_states: int,
                             timeout_s: float) -> spot.twa_graph | None:
    """:func:`_spot_translate` in a forked child that is killed after ``timeout_s`` (Spot's C++
    cannot be interrupted from Python); None when it ran out of time."""
    try:
        finished, text = call_with_timeout(
            lambda: _spot_translate(formula, output, max_states).to_str("hoa"), timeout_s)
    except ChildFailed as failure:
        raise AutomatonError(f"Spot's translation ({output}) failed in its child process: "
                             f"{failure}") from None
    return spot.automaton(text + "\n") if finished else None


def _candidate(
    formula: spot.formula, text: str, aps, output: str, max_states: int,
    timeout_s: float | None = None,
) -> Candidate:
    if timeout_s is None:
        automaton = _spot_translate(formula, output, max_states)
    else:
        automaton = _spot_translate_in_child(formula, output, max_states, timeout_s)
        if automaton is None:
            return Candidate(output, None, f"Spot's translation took longer than "
                                           f"automaton.timeout_s={timeout_s:g} s")
    if not spot.is_deterministic(automaton):
        return Candidate(output, None, f"needs more than max_states={max_states} states")
    aps_found, delta, marks, initial, acceptance = tables_from_spot(automaton, extra_aps=aps)
    try:
        rabin = rabinize(
            aps_found, delta, marks, initial, parse_acceptance(acceptance),
            degeneralize=True, max_states=max_states, formula=text,
        )
    except AutomatonError as error:
        return Candidate(output, None, str(error))
    return Candidate(output, rabin)
