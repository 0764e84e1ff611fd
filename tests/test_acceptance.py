"""Reading HOA acceptance conditions into DNF clauses (Rabin pairs)."""

import pytest

from deepcsrl.errors import AutomatonError
from deepcsrl.logic.acceptance import Literal, parse_acceptance, rabin_acceptance_string

FIN0, INF1, FIN2, INF3 = Literal("Fin", 0), Literal("Inf", 1), Literal("Fin", 2), Literal("Inf", 3)


def test_rabin_condition_gives_one_clause_per_pair_in_order():
    assert parse_acceptance("(Fin(0)&Inf(1)) | (Fin(2)&Inf(3))") == [
        frozenset({FIN0, INF1}), frozenset({FIN2, INF3})
    ]


def test_constants_and_complements():
    assert parse_acceptance("t") == [frozenset()]
    assert parse_acceptance("f") == []
    assert parse_acceptance("Inf(!0)") == [frozenset({Literal("Inf", 0, True)})]


def test_conjunction_distributes_and_absorbs():
    # parity min even 3:  Inf(0) | (Fin(1) & Inf(2))
    assert parse_acceptance("Inf(0) | (Fin(1) & Inf(2))") == [
        frozenset({Literal("Inf", 0)}), frozenset({Literal("Fin", 1), Literal("Inf", 2)})
    ]
    # (a | b) & a == a
    assert parse_acceptance("(Inf(1) | Fin(0)) & Inf(1)") == [frozenset({INF1})]


def test_rabin_acceptance_string_follows_hoa_convention():
    assert rabin_acceptance_string(2) == "(Fin(0)&Inf(1)) | (Fin(2)&Inf(3))"
    assert parse_acceptance(rabin_acceptance_string(3))[2] == frozenset(
        {Literal("Fin", 4), Literal("Inf", 5)}
    )


@pytest.mark.parametrize("text", ["Fin(0) &", "Inf(0", "Fin(0) Inf(1)", "Buchi", "(Inf(1)))"])
def test_malformed_acceptance_is_an_error(text):
    with pytest.raises(AutomatonError, match="acceptance condition"):
        parse_acceptance(text)


def test_exponential_dnf_is_refused():
    streett = " & ".join(f"(Fin({2 * i}) | Inf({2 * i + 1}))" for i in range(10))
    with pytest.raises(AutomatonError, match="too far from Rabin"):
        parse_acceptance(streett)
