"""The product and k-copy game: automaton timing, marks, rewards, discounts, ε-moves, indices."""

import numpy as np
import pytest

from deepcsrl.exact import certified_probability, evaluate_strategy, solve_discounted
from deepcsrl.games import CONTROLLER, ENVIRONMENT, game_from_transitions, load_map, robust_game
from deepcsrl.logic import read_hoa, translate
from deepcsrl.product import Discounts, ProductError, build_product

D = Discounts(0.99, 0.9999, 0.999999)


def two_state_game(aps=("p",), labels=(["p"], [])):
    # s0 -> s1 -> s0, both controller states with one action
    return game_from_transitions(aps, [CONTROLLER, CONTROLLER],
                                 {(0, 0): {1: 1.0}, (1, 0): {0: 1.0}}, labels)


def test_automaton_reads_the_label_of_the_current_state():
    game = two_state_game()
    dra = translate("p")  # accepts iff p holds at position 0
    product = build_product(game, dra, D)
    start = product.encode(0, dra.initial)
    assert start == product.start
    after = product.successors[start, 0, 0]
    s, q, _ = product.decode(after)
    assert s == 1 and q == dra.delta[dra.initial, dra.letter({"p"})]
    # p held at s0, so from the start the formula holds; from s1 with q0 it fails
    probability = certified_probability(product, np.zeros(product.num_states, dtype=int))
    assert probability[start] == 1.0
    assert probability[product.encode(1, dra.initial)] == 0.0


def test_rewards_and_discounts_per_state():
    game = two_state_game()
    product = build_product(game, translate("GF p"), D)
    at_p, at_not_p = product.encode(0, 0), product.encode(1, 0)
    assert product.in_b[at_p] and not product.in_c[at_p]
    assert product.reward[at_p] == pytest.approx(1 - D.gamma_b)
    assert product.discount[at_p] == D.gamma_b
    assert product.reward[at_not_p] == 0 and product.discount[at_not_p] == D.gamma
    fg = build_product(game, translate("FG !p"), D)
    c_state = fg.encode(0, fg.automaton.initial)
    assert fg.in_c[c_state] and fg.discount[c_state] == D.gamma_c and fg.reward[c_state] == 0


BOTH_MARKS = """HOA: v1
States: 1
Start: 0
AP: 1 "p"
Acceptance: 2 Fin(0) & Inf(1)
--BODY--
State: 0
[0] 0 {0 1}
[!0] 0 {1}
--END--
"""


def test_c_wins_over_b():
    product = build_product(two_state_game(), read_hoa(BOTH_MARKS), D)
    both = product.encode(0, 0)  # the p-edge carries both marks
    assert product.in_c[both] and not product.in_b[both]
    assert product.discount[both] == D.gamma_c and product.reward[both] == 0
    only_b = product.encode(1, 0)
    assert product.in_b[only_b] and product.reward[only_b] == pytest.approx(1 - D.gamma_b)


def one_state_game(label):
    return game_from_transitions(["a", "b", "c", "d"], [CONTROLLER], {(0, 0): {0: 1.0}}, [label])


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_k_copy_structure_and_switch_values():
    dra = translate("(GF a & FG b) | (GF c & FG d)")
    assert dra.num_pairs == 2
    product = build_product(one_state_game(["a", "b"]), dra, D)
    A = product.num_game_actions
    assert product.num_actions == A + 2 and product.num_copies == 4
    real = [product.encode(0, 0, c) for c in range(2)]
    dummies = [product.encode(0, 0, 2 + j) for j in range(2)]
    assert min(real + dummies) >= 0
    for c in range(2):
        for j in range(2):  # ε_j from copy c enters the dummy for copy j, ε' then copy j
            dummy = product.successors[real[c], A + j, 0]
            assert dummy == dummies[j] and product.owner[dummy] == ENVIRONMENT
            assert product.action_mask[dummy].tolist() == [True] + [False] * (A + 1)
            assert product.successors[dummy, 0, 0] == real[j]
    assert product.in_c[dummies].all() and not product.in_b[dummies].any()
    # the copy whose pair is GF a & FG b is in B; the other (needs FG d) is in C
    good = next(p for p in real if product.in_b[p])
    bad = next(p for p in real if product.in_c[p])
    solution = solve_discounted(product)
    assert solution.values[good] == pytest.approx(1.0, abs=1e-9)
    # a switch is worth exactly γ_C · V(target): no reward, no discount of its own
    assert solution.values[bad] == pytest.approx(D.gamma_c * 1.0, abs=1e-9)
    assert solution.q_values[bad, A + int(product.copy[good])] == pytest.approx(D.gamma_c)


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_switching_forever_is_worth_nothing():
    dra = translate("(GF a & FG b) | (GF c & FG d)")
    product = build_product(one_state_game(["a", "b"]), dra, D)
    A = product.num_game_actions
    # every real state switches to the other copy; B states never take a game action
    strategy = np.where(product.is_dummy, 0, A + (1 - product.copy.clip(0, 1)))
    values = evaluate_strategy(product, strategy)
    assert np.abs(values).max() < 1e-12


def test_indices_round_trip_on_a_case_study():
    grid = robust_game(load_map("robust"))
    product = build_product(grid.game, translate("(GF b & FG d) | (GF c & FG e)"), D)
    index = np.arange(product.num_states)
    assert (product.encode(*product.decode(index)) == index).all()
    assert product.encode(0, 0, 99) == -1 and product.encode(10**6, 0) == -1
    # kept: everything reachable from (s, q0, copy 1) for every game state s
    assert (product.encode(np.arange(grid.game.num_states), product.automaton.initial) >= 0).all()


def test_unknown_and_unused_propositions():
    with pytest.raises(ProductError, match=r"proposition\(s\) \['q'\] that the game does not have"):
        build_product(two_state_game(), translate("GF q"), D)
    game = two_state_game(aps=("p", "q"))
    with pytest.warns(UserWarning, match="no state of the game carries proposition 'q'"):
        build_product(game, translate("GF q"), D)


def test_size_limit_and_bad_discounts():
    grid = robust_game(load_map("robust"))
    with pytest.raises(ProductError, match="up to 480 states .* above max_states=100"):
        build_product(grid.game, translate("GF b & GF c & (FG d | FG e)"), D, max_states=100)
    with pytest.raises(ProductError, match="gamma_c < gamma_b < gamma"):
        Discounts(0.9, 0.8, 0.99)
