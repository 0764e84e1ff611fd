"""Reading and writing automata in the HOA v1 format.

Reading uses Spot's HOA parser, so files from Spot, Owl and Rabinizer work with explicit or
implicit labels and state- or transition-based marks (Spot moves state marks onto the outgoing
edges, which is the transition-based reading of the same condition). The ``Acceptance:`` line is
then converted to Rabin pairs by our own parser; ``acc-name:`` is ignored. Incomplete automata get
a rejecting sink.

Writing produces ``acc-name: Rabin k`` with ``Acceptance: 2k (Fin(0)&Inf(1))|(Fin(2)&Inf(3))|...``.
"""

from __future__ import annotations

import os
from pathlib import Path

import spot

from deepcsrl.errors import HOAError
from deepcsrl.logic.acceptance import parse_acceptance
from deepcsrl.logic.automaton import RabinAutomaton
from deepcsrl.logic.rabinize import rabinize
from deepcsrl.logic.spot_tables import tables_from_spot, to_spot
from deepcsrl.logic.translate import DEFAULT_MAX_STATES


def read_hoa(
    source: str | os.PathLike, max_states: int = DEFAULT_MAX_STATES, degeneralize: bool = False
) -> RabinAutomaton:
    """Read a deterministic automaton from an HOA file path or HOA text.

    Args:
        source: a path, or the HOA text itself (anything starting with ``HOA:``).
        degeneralize: accept generalized Rabin conditions by degeneralizing them; by default such
            a condition is an error, since it is not Rabin as read.

    Raises:
        HOAError: the file cannot be read or parsed, holds no or several automata, is not
            deterministic, or its acceptance is not Rabin-expressible as read.
    """
    text = _read_text(source)
    try:
        automata = list(spot.automata(text + "\n" if not text.endswith("\n") else text))
    except (SyntaxError, RuntimeError) as error:
        raise HOAError(f"cannot parse HOA from {_name(source)}: {str(error).strip()}") from None
    if len(automata) != 1:
        raise HOAError(f"{_name(source)} holds {len(automata)} automata; expected exactly one")
    try:
        aps, delta, marks, initial, acceptance = tables_from_spot(automata[0])
        return rabinize(
            aps, delta, marks, initial, parse_acceptance(acceptance),
            degeneralize=degeneralize, max_states=max_states,
        )
    except HOAError:
        raise
    except Exception as error:  # AutomatonError from the conversion: name the file
        if not isinstance(error, ValueError):
            raise
        raise HOAError(f"{_name(source)}: {error}") from None


def write_hoa(automaton: RabinAutomaton, path: str | os.PathLike | None = None) -> str:
    """The automaton as HOA v1 text (``acc-name: Rabin k``); also written to ``path`` if given."""
    text = to_spot(automaton).to_str("hoa")
    if automaton.formula is not None:
        text = text.replace("\nStates:", f"\nname: {_hoa_string(automaton.formula)}\nStates:", 1)
    if not text.endswith("\n"):
        text += "\n"
    if path is not None:
        Path(path).write_text(text)
    return text


def _hoa_string(value: str) -> str:
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _read_text(source: str | os.PathLike) -> str:
    if isinstance(source, str) and source.lstrip().startswith("HOA:"):
        return source
    try:
        return Path(source).read_text()
    except OSError as error:
        raise HOAError(f"cannot read HOA file {str(source)!r}: {error.strerror}") from None


def _name(source) -> str:
    if isinstance(source, str) and source.lstrip().startswith("HOA:"):
        return "the HOA text"
    return repr(str(source))
