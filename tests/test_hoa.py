"""HOA v1 in and out: round trips, hand-written files from other tools, and bad input."""

import numpy as np
import pytest
import spot
from ltl_lasso import check_language, from_spot

from deepcsrl.errors import HOAError
from deepcsrl.logic import read_hoa, translate, write_hoa
from deepcsrl.logic.formula import parse_formula
from deepcsrl.logic.spot_tables import to_spot

FORMULAS = [
    "GF b & GF c & (FG d | FG e)",
    "GF b & GF c & (FG d | FG e) & G !a",
    "GF b | FG d",
    "(GF a & FG b) | (GF c & FG d)",
    "G(a -> X(b U c))",
    "false",
]


def same_language_as_spot_reads_it(text: str, automaton) -> bool:
    theirs = spot.automaton(text)
    return spot.are_equivalent(to_spot(automaton, theirs.get_dict()), theirs)


@pytest.mark.parametrize("formula", FORMULAS)
def test_round_trip_preserves_tables_and_language(formula, tmp_path):
    automaton = translate(formula)
    path = tmp_path / "a.hoa"
    text = write_hoa(automaton, path)
    assert path.read_text() == text
    assert f"acc-name: Rabin {automaton.num_pairs}" in text
    pairs = " | ".join(f"(Fin({2 * i}) & Inf({2 * i + 1}))" for i in range(automaton.num_pairs))
    if automaton.num_pairs == 1:
        pairs = "Fin(0) & Inf(1)"
    assert f"Acceptance: {2 * automaton.num_pairs} {pairs}" in text
    back = read_hoa(path)
    assert back.aps == automaton.aps and back.initial == automaton.initial
    np.testing.assert_array_equal(back.delta, automaton.delta)
    np.testing.assert_array_equal(back.fin, automaton.fin)
    np.testing.assert_array_equal(back.inf, automaton.inf)
    assert spot.are_equivalent(to_spot(back), spot.formula(formula))


IMPLICIT_STATE_BASED = """HOA: v1
name: "GF a & FG (a | !b)"
States: 3
Start: 2
AP: 2 "a" "b"
acc-name: Rabin 1
Acceptance: 2 Fin(0) & Inf(1)
properties: implicit-labels state-acc deterministic complete
--BODY--
State: 0 {1}
2 0 1 0
State: 1 {0}
2 0 1 0
State: 2
2 0 1 0
--END--
"""


def test_implicit_labels_and_state_based_marks():
    automaton = read_hoa(IMPLICIT_STATE_BASED)
    assert same_language_as_spot_reads_it(IMPLICIT_STATE_BASED, automaton)
    assert automaton.num_states == 3 and automaton.num_pairs == 1
    tree = from_spot(parse_formula("GF a & FG (a | !b)"))
    check_language(automaton, tree, np.random.default_rng(3), lassos_per_shape=100)


# Owl leaves out missing edges: here every letter with !a is missing and must go to a sink.
OWL_INCOMPLETE_INF_FIRST = """HOA: v1
tool: "owl ltl2dra" "21.0"
States: 1
Start: 0
AP: 2 "a" "b"
acc-name: Rabin 2
Acceptance: 4 (Inf(0) & Fin(1)) | (Inf(2) & Fin(3))
properties: trans-acc trans-labels explicit-labels deterministic
--BODY--
State: 0
[0 & 1] 0 {0}
[0 & !1] 0 {1 2}
--END--
"""


def test_incomplete_automaton_gets_a_rejecting_sink_and_pairs_read_from_acceptance():
    automaton = read_hoa(OWL_INCOMPLETE_INF_FIRST)
    assert automaton.num_states == 2  # the state and the sink
    # pair 1 is Inf(0) & Fin(1): GF(a&b) & FG !(a&!b); pair 2 is Inf(2): GF(a & !b); both need G a
    tree = from_spot(parse_formula("G a & ((GF (a & b) & FG !(a & !b)) | GF (a & !b))"))
    check_language(automaton, tree, np.random.default_rng(4), lassos_per_shape=100)
    assert same_language_as_spot_reads_it(OWL_INCOMPLETE_INF_FIRST, automaton)


PARITY = """HOA: v1
States: 2
Start: 0
AP: 1 "p"
acc-name: parity max odd 3
Acceptance: 3 Fin(2) & (Inf(1) | Fin(0))
properties: trans-acc trans-labels explicit-labels deterministic complete
--BODY--
State: 0
[0] 1 {1}
[!0] 0 {0}
State: 1
[0] 1 {2}
[!0] 0
--END--
"""


def test_parity_acceptance_is_converted_to_pairs():
    automaton = read_hoa(PARITY)
    assert automaton.num_pairs == 2
    assert same_language_as_spot_reads_it(PARITY, automaton)


GENERALIZED = """HOA: v1
States: 1
Start: 0
AP: 2 "a" "b"
Acceptance: 3 Fin(0) & Inf(1) & Inf(2)
--BODY--
State: 0
[0 & 1] 0 {1 2}
[0 & !1] 0 {1}
[!0 & 1] 0 {2}
[!0 & !1] 0 {0}
--END--
"""


def test_generalized_rabin_is_refused_as_read_and_degeneralized_on_request():
    with pytest.raises(HOAError, match="generalized Rabin"):
        read_hoa(GENERALIZED)
    automaton = read_hoa(GENERALIZED, degeneralize=True)
    assert automaton.num_pairs == 1 and automaton.num_states == 2
    assert same_language_as_spot_reads_it(GENERALIZED, automaton)


STREETT = GENERALIZED.replace("Acceptance: 3 Fin(0) & Inf(1) & Inf(2)",
                              "Acceptance: 3 (Fin(0) | Inf(1)) & (Fin(1) | Inf(2))")

NONDETERMINISTIC = """HOA: v1
States: 2
Start: 0
AP: 1 "a"
Acceptance: 1 Inf(0)
--BODY--
State: 0
[t] 0
[0] 1
State: 1
[0] 1 {0}
--END--
"""


@pytest.mark.parametrize(
    "text, message",
    [
        (NONDETERMINISTIC, "not deterministic"),
        (STREETT, "generalized Rabin"),
        ("HOA: v1\nStates: 2\nfoo\n--BODY--\n--END--\n", "cannot parse HOA"),
        (GENERALIZED.replace("Inf(2)", "Inf(7)"), "larger than the count of acceptance sets"),
    ],
)
def test_bad_hoa_gives_clear_errors(text, message):
    with pytest.raises(HOAError, match=message):
        read_hoa(text)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(HOAError, match="cannot read HOA file"):
        read_hoa(tmp_path / "missing.hoa")
