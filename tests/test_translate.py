"""LTL → DRA translation: language correctness on lassos, sizes, dense tables, limits."""

import numpy as np
import pytest
import spot
from ltl_lasso import check_language, from_spot, random_formula, to_text

from deepcsrl.errors import AutomatonError
from deepcsrl.logic import translate, translate_with_candidates
from deepcsrl.logic.formula import parse_formula

PHI1 = "GF b & GF c & (FG d | FG e)"
PHI2 = f"({PHI1}) & G !a"
NAMED = {
    "phi1": PHI1,
    "phi2": PHI2,
    "dra_example": "GF b | FG d",
    "rabin_index_2": "(GF a & FG b) | (GF c & FG d)",
    "streett_like": "(GF a -> GF b) & (GF c -> GF d)",
    "generalized_buchi": "GF a & GF b & GF c",
    "safety": "G(a -> X !b)",
    "guarantee": "F(a & X X b)",
    "false": "false",
    "true": "true",
}


@pytest.mark.parametrize("name", sorted(NAMED))
def test_named_formulas_accept_exactly_their_language(name):
    automaton = translate(NAMED[name])
    tree = from_spot(parse_formula(NAMED[name]))
    assert check_language(automaton, tree, np.random.default_rng(7), lassos_per_shape=80) > 1000


def test_random_formulas_accept_exactly_their_language():
    rng = np.random.default_rng(2026)
    checked = 0
    for index in range(300):
        aps = ["a", "b", "c"] if index % 2 else ["a", "b", "c", "d"]
        tree = random_formula(rng, aps, depth=4)
        automaton = translate(to_text(tree))
        checked += check_language(automaton, tree, rng, lassos_per_shape=12)
    assert checked > 50_000


def test_paper_sizes_are_matched_or_beaten():
    # Paper: the DRA of GF b | FG d has 3 states and 2 pairs; we pick the smallest |Q|·k.
    example = translate("GF b | FG d")
    assert example.num_states * example.num_pairs <= 3 * 2
    # (GF a & FG b) | (GF c & FG d) has Rabin index 2: no automaton with one pair exists.
    assert translate("(GF a & FG b) | (GF c & FG d)").num_pairs == 2


def test_candidate_choice_is_the_smallest_product_size():
    translation = translate_with_candidates(PHI2)
    sizes = [(c.size, c.automaton.num_pairs) for c in translation.candidates if c.automaton]
    chosen = translation.automaton
    assert (chosen.num_states * chosen.num_pairs, chosen.num_pairs) == min(sizes)
    assert {c.name for c in translation.candidates} == {"parity", "generic"}
    assert "parity" in translation.summary() and "generic" in translation.summary()


def test_generalized_candidate_is_degeneralized_correctly():
    # Spot's generic output for this is one state with Inf(0)&Inf(1)&Inf(2); we degeneralize.
    translation = translate_with_candidates("GF a & GF b & GF c")
    generic = next(c for c in translation.candidates if c.name == "generic").automaton
    assert generic is not None and generic.num_pairs == 1
    tree = from_spot(parse_formula("GF a & GF b & GF c"))
    check_language(generic, tree, np.random.default_rng(1), lassos_per_shape=100)


def test_dense_tables_and_letters():
    automaton = translate(PHI2)
    assert automaton.aps == ("a", "b", "c", "d", "e")
    q, letters, k = automaton.num_states, 2 ** 5, automaton.num_pairs
    assert automaton.delta.shape == (q, letters)
    assert automaton.fin.shape == automaton.inf.shape == (q, letters, k)
    assert automaton.letter({"a", "d"}) == 0b01001
    assert automaton.propositions(0b01001) == {"a", "d"}
    assert automaton.letter({"d", "zzz"}, ignore_unknown=True) == 0b01000
    with pytest.raises(AutomatonError, match="unknown proposition 'zzz'"):
        automaton.letter({"zzz"})
    # the C-wins rule is applied: no edge is in both sets of a pair
    assert not (automaton.fin & automaton.inf).any()


def test_propositions_simplified_away_are_kept_in_the_alphabet():
    automaton = translate("GF a | (b & !b)")
    assert automaton.aps == ("a", "b")
    assert automaton.num_letters == 4


def test_state_limit_gives_a_clear_error():
    with pytest.raises(AutomatonError, match="max_states=5"):
        translate("F(a & X X X X X X b)", max_states=5)


def test_spot_agrees_on_language_of_written_automaton():
    from deepcsrl.logic.spot_tables import to_spot

    for formula in NAMED.values():
        assert spot.are_equivalent(to_spot(translate(formula)), spot.formula(formula)), formula


def test_a_translation_that_takes_too_long_is_refused_not_waited_for():
    import time

    from deepcsrl.errors import AutomatonError

    big = " & ".join(f"(GF p{2 * i} | FG p{2 * i + 1})" for i in range(6))
    started = time.perf_counter()
    with pytest.raises(AutomatonError, match="took longer than automaton.timeout_s=0.5"):
        translate(big, timeout_s=0.5)
    assert time.perf_counter() - started < 10
    # and in a child process the result is the same as in this one
    assert translate("GF b & FG c", timeout_s=30).num_states == translate("GF b & FG c").num_states
