"""Parsing LTL formulas: errors with a caret at the position, propositions in a stable order."""

import pytest

from deepcsrl.errors import DeepCSRLError, FormulaError
from deepcsrl.logic.formula import atomic_propositions, parse_formula, to_spot_syntax


@pytest.mark.parametrize(
    "text, column, message",
    [
        ("GF b & (a U", 12, "unexpected end of formula"),
        ("G(a & & b)", 7, "unexpected short and operator"),
        ("a U U b", 5, "unexpected until operator"),
    ],
)
def test_malformed_formula_shows_caret_at_error(text, column, message):
    with pytest.raises(FormulaError) as info:
        parse_formula(text)
    lines = str(info.value).splitlines()
    assert lines[0] == f"invalid LTL formula {text!r} at position {column}: syntax error, {message}"
    assert lines[1] == f"  {text}"
    assert lines[2].index("^") == 2 + column - 1


def test_formula_errors_are_project_errors():
    with pytest.raises(DeepCSRLError):
        parse_formula("F(")
    with pytest.raises(FormulaError, match="empty"):
        parse_formula("   ")


def test_psl_is_rejected():
    with pytest.raises(FormulaError, match="not an LTL formula"):
        parse_formula("{a;b}[]-> c")


def test_propositions_are_sorted_and_quoted_names_work():
    assert atomic_propositions("G(zeta -> F alpha) & GF beta") == ("alpha", "beta", "zeta")
    assert atomic_propositions('G "door open" & F x') == ("door open", "x")


def test_fully_parenthesised_rendering_keeps_precedence():
    # Storm reads `GF b & GF c` as `G F(b & G F c)`; the rendering must leave no doubt.
    rendered = to_spot_syntax("GF b & GF c")
    assert rendered.count("(") >= 4
    assert parse_formula(rendered) == parse_formula("(G F b) & (G F c)")
