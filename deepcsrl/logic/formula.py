"""Parsing and validating LTL formulas with Spot.

Formulas use Spot's syntax: ``G F X U R W M ! & | -> <->``, ``true``/``false`` and quoted
propositions such as ``"door open"``. A malformed formula raises :class:`FormulaError` whose
message shows the formula with a caret under the position of the error.
"""

from __future__ import annotations

import re

import spot

from deepcsrl.errors import FormulaError

# Spot formats each syntax error as ">>> FORMULA\n   ^^^\nMESSAGE"; several errors are separated
# by blank lines. The first one is the one the user has to fix.
_SPOT_ERROR = re.compile(r">>> (?P<text>[^\n]*)\n(?P<marks>[ ^]*)\n(?P<message>[^\n]*)")


def parse_formula(text: str) -> spot.formula:
    """Parse ``text`` as an LTL formula in Spot syntax.

    Raises:
        FormulaError: the text is empty, not LTL (e.g. PSL operators), or malformed; the message
            shows the formula with a caret at the error position.
    """
    if not isinstance(text, str) or not text.strip():
        raise FormulaError("empty LTL formula")
    try:
        formula = spot.formula(text)
    except SyntaxError as error:
        raise FormulaError(_format_spot_syntax_error(text, str(error))) from None
    if not formula.is_ltl_formula():
        raise FormulaError(f"not an LTL formula (PSL/SERE operators are not supported): {text!r}")
    return formula


def _format_spot_syntax_error(text: str, spot_message: str) -> str:
    match = _SPOT_ERROR.search(spot_message)
    if match is None:  # an unexpected format: pass Spot's words on, still as our error
        return f"invalid LTL formula {text!r}: {spot_message.strip()}"
    # Spot's marker line is aligned with the formula after its ">>> " prefix.
    caret_column = match["marks"].find("^") - len(">>> ")
    caret_width = max(1, match["marks"].count("^"))
    return (
        f"invalid LTL formula {text!r} at position {caret_column + 1}: {match['message']}\n"
        f"  {match['text']}\n"
        f"  {' ' * caret_column}{'^' * caret_width}"
    )


def atomic_propositions(formula: str | spot.formula) -> tuple[str, ...]:
    """The atomic propositions of ``formula``, sorted by name (the order letters are encoded in)."""
    if isinstance(formula, str):
        formula = parse_formula(formula)
    return tuple(sorted(ap.ap_name() for ap in spot.atomic_prop_collect(formula)))


def to_spot_syntax(formula: str | spot.formula) -> str:
    """``formula`` fully parenthesised, so other tools (Storm) read it unambiguously."""
    if isinstance(formula, str):
        formula = parse_formula(formula)
    return formula.to_str("spin", parenth=True)
