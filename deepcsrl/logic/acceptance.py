"""Acceptance conditions of omega-automata, as written on HOA's ``Acceptance:`` line.

An acceptance condition is a positive Boolean formula over ``Fin(n)``, ``Inf(n)`` (and their
complemented forms ``Fin(!n)``, ``Inf(!n)``) and the constants ``t``/``f``. We turn it into
disjunctive normal form: a disjunction of *clauses*, each a conjunction of literals. A clause with
any number of ``Fin`` literals and at most one ``Inf`` literal is one Rabin pair, because
``Fin(a) & Fin(b) == Fin(a or b)``; a clause with no ``Inf`` literal has ``Inf(true)``. A clause
with several ``Inf`` literals is a generalized Rabin pair (see :mod:`.rabinize`).

The parser reads the condition itself and never trusts ``acc-name:``, since tools differ in their
Rabin conventions (which set of a pair is the Fin one).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from deepcsrl.errors import AutomatonError

MAX_CLAUSES = 256
"""Largest DNF we expand; Streett-like conditions grow exponentially when put in DNF."""


@dataclass(frozen=True)
class Literal:
    """``Fin(set)`` or ``Inf(set)``; ``complemented``: the set of edges *without* the mark."""

    kind: str  # "Fin" or "Inf"
    mark: int
    complemented: bool = False

    def __str__(self) -> str:
        return f"{self.kind}({'!' if self.complemented else ''}{self.mark})"


Clause = frozenset  # frozenset[Literal]: a conjunction; the empty clause is "t"

_TOKEN = re.compile(
    r"\s*(?:(?P<lit>(?P<kind>Fin|Inf)\s*\(\s*(?P<neg>!?)\s*(?P<mark>\d+)\s*\))"
    r"|(?P<sym>[()&|])|(?P<const>[tf]\b))"
)


def parse_acceptance(text: str) -> list[Clause]:
    """Parse an acceptance condition into DNF: a list of clauses (``[]`` is ``f``).

    Raises:
        AutomatonError: the text is not an acceptance condition, or its DNF is too large.
    """
    tokens = _tokenize(text)
    position = 0

    def peek() -> str | None:
        return tokens[position][0] if position < len(tokens) else None

    def take() -> tuple:
        nonlocal position
        position += 1
        return tokens[position - 1]

    def disjunction() -> list[Clause]:
        clauses = conjunction()
        while peek() == "|":
            take()
            clauses = _simplify(clauses + conjunction())
        return clauses

    def conjunction() -> list[Clause]:
        clauses = atom()
        while peek() == "&":
            take()
            right = atom()
            clauses = _simplify([a | b for a in clauses for b in right])
            if len(clauses) > MAX_CLAUSES:
                raise AutomatonError(
                    f"acceptance condition {text!r} has more than {MAX_CLAUSES} clauses in "
                    "disjunctive normal form; it is too far from Rabin to convert"
                )
        return clauses

    def atom() -> list[Clause]:
        token = take() if peek() is not None else ("end", None)
        kind, value = token
        if kind == "lit":
            return [Clause([value])]
        if kind == "const":
            return [Clause()] if value == "t" else []
        if kind == "(":
            inner = disjunction()
            if peek() != ")":
                raise AutomatonError(f"acceptance condition {text!r}: missing ')'")
            take()
            return inner
        raise AutomatonError(f"acceptance condition {text!r}: unexpected {value or 'end'!r}")

    clauses = disjunction()
    if position != len(tokens):
        raise AutomatonError(f"acceptance condition {text!r}: unexpected {tokens[position][1]!r}")
    return clauses


def _tokenize(text: str) -> list[tuple]:
    tokens, index = [], 0
    text = text.strip()
    while index < len(text):
        match = _TOKEN.match(text, index)
        if match is None or match.end() == index:
            raise AutomatonError(
                f"acceptance condition {text!r}: cannot read at position {index + 1}: "
                f"{text[index:index + 10]!r}"
            )
        index = match.end()
        if match["lit"]:
            literal = Literal(match["kind"], int(match["mark"]), bool(match["neg"]))
            tokens.append(("lit", literal))
        elif match["sym"]:
            tokens.append((match["sym"], match["sym"]))
        elif match["const"]:
            tokens.append(("const", match["const"]))
    return tokens


def _simplify(clauses: list[Clause]) -> list[Clause]:
    """Drop repeated clauses and clauses that contain another (absorption: a | (a & b) == a).

    The order of the remaining clauses is kept: it becomes the order of the Rabin pairs.
    """
    unique = list(dict.fromkeys(clauses))
    return [clause for clause in unique if not any(other < clause for other in unique)]


def rabin_acceptance_string(num_pairs: int) -> str:
    """HOA acceptance of ``num_pairs`` Rabin pairs: pair i is ``Fin(2i) & Inf(2i+1)``."""
    if num_pairs == 0:
        return "f"
    return " | ".join(f"(Fin({2 * i})&Inf({2 * i + 1}))" for i in range(num_pairs))
