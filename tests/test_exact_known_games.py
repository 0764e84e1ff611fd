"""The exact module on games whose answers are known by hand, and on the case studies."""

import numpy as np
import pytest

from deepcsrl.exact import (
    best_response_probability,
    certified_probability,
    optimum_bounds,
    solve_discounted,
)
from deepcsrl.exact.mdp import MDP, end_components, evaluate_reachability, max_reachability
from deepcsrl.games import (
    CONTROLLER,
    ENVIRONMENT,
    adversary_game,
    game_from_transitions,
    load_map,
    robust_game,
)
from deepcsrl.logic import read_hoa, translate
from deepcsrl.product import build_product

PHI1 = "GF b & GF c & (FG d | FG e)"


def gamble():
    """s0: 'safe' reaches the b-loop w.p. 0.6 (else a trap); 'risky' hands the choice to the
    environment, which picks the trap. GF b: optimum 0.6, by 'safe'."""
    C, E = CONTROLLER, ENVIRONMENT
    return game_from_transitions(
        ["b"], [C, E, C, C],
        {(0, 0): {2: 0.6, 3: 0.4}, (0, 1): {1: 1.0},
         (1, 0): {2: 1.0}, (1, 1): {3: 1.0},
         (2, 0): {2: 1.0}, (3, 0): {3: 1.0}},
        [[], [], ["b"], []], action_names=["safe", "risky"])


def test_gamble_optimum_and_strategy():
    game = gamble()
    bounds = optimum_bounds(game, translate("GF b"))
    product = bounds.product
    assert bounds.exact
    assert bounds.at(product.start) == pytest.approx((0.6, 0.6), abs=1e-12)
    strategy = bounds.attempts[-1].solution.strategy
    assert product.action_name(product.start, strategy[product.start]) == "safe"
    risky = np.where(np.arange(product.num_states) == product.start, 1, strategy)
    assert certified_probability(product, risky)[product.start] == pytest.approx(0.0)


def test_environment_cycling_through_c_defeats_fin_c():
    """Environment states e1 (b) and e2 (c): it may stay in e1 or alternate. GF b & FG !c holds
    only if it stays; the worst case alternates forever. The Streett refinement must see that."""
    E = ENVIRONMENT
    game = game_from_transitions(["b", "c"], [E, E],
                                 {(0, 0): {0: 1.0}, (0, 1): {1: 1.0}, (1, 0): {0: 1.0}},
                                 [["b"], ["c"]])
    product = build_product(game, translate("GF b & FG !c"))
    controller_free = np.zeros(product.num_states, dtype=int)
    assert certified_probability(product, controller_free).max() == 0.0
    # against the environment strategy "stay in e1" the best response satisfies it from e1
    stay = np.zeros(product.num_states, dtype=int)
    e1 = product.encode(0, product.automaton.initial)
    assert best_response_probability(product, stay)[e1] == 1.0


# The paper's Fig. 6: s0 (environment) picks α -> s1 or β -> s2; s1 and s2 go back (θ).
# Pairs (C1, B1) = (∅, {s1}) and (C2, B2) = ({s1}, {s2}): neither pair can be won alone, yet
# every play satisfies one of them. Here as a one-state DRA reading p (at s1) and r (at s2).
FIG6_DRA = """HOA: v1
States: 1
Start: 0
AP: 2 "p" "r"
Acceptance: 4 (Fin(0) & Inf(1)) | (Fin(2) & Inf(3))
--BODY--
State: 0
[0] 0 {1 2}
[!0 & 1] 0 {3}
[!0 & !1] 0
--END--
"""


def fig6_game():
    C, E = CONTROLLER, ENVIRONMENT
    return game_from_transitions(["p", "r"], [E, C, C],
                                 {(0, 0): {1: 1.0}, (0, 1): {2: 1.0}, (1, 0): {0: 1.0},
                                  (2, 0): {0: 1.0}},
                                 [[], ["p"], ["r"]], environment_action_names=["alpha", "beta"])


def test_fig6_formula_holds_although_no_single_pair_is_winnable():
    product = build_product(fig6_game(), read_hoa(FIG6_DRA))
    assert product.num_pairs == 2
    never_switch = np.zeros(product.num_states, dtype=int)
    assert np.allclose(certified_probability(product, never_switch)[~product.is_dummy], 1.0)
    # switching forever (s1 in copy 1 -> copy 2 -> copy 1 ...) never plays θ: probability 0
    A = product.num_game_actions
    s1 = [product.encode(1, 0, c) for c in range(2)]
    loop = never_switch.copy()
    loop[s1[0]], loop[s1[1]] = A + 1, A + 0
    probability = certified_probability(product, loop)
    assert probability[s1[0]] == 0.0 and probability[s1[1]] == 0.0
    bounds = optimum_bounds(fig6_game(), read_hoa(FIG6_DRA))
    assert np.allclose(bounds.upper[~product.is_dummy], 1.0)


def test_end_components_and_reachability_on_a_small_mdp():
    # 0 -a-> {0: .5, 1: .5}; 0 -b-> 2; 1 -> 1; 2 -> {0, 3} ; 3 -> 3
    successors = np.array([[[0, 1], [2, 0]], [[1, 0], [1, 0]], [[0, 3], [0, 3]],
                           [[3, 0], [3, 0]]])
    probabilities = np.array([[[.5, .5], [1, 0]], [[1, 0], [0, 0]], [[.5, .5], [0, 0]],
                              [[1, 0], [0, 0]]])
    mask = probabilities.sum(axis=2) > 0
    mdp = MDP(successors, probabilities, mask)
    component, _ = end_components(mdp, np.ones(4, dtype=bool))
    assert component[1] >= 0 and component[3] >= 0 and component[1] != component[3]
    # 0 -b-> 2 comes back only w.p. 0.5 (else 3), and a leaks into 1: no EC through 0 or 2
    assert component[0] == -1 and component[2] == -1
    values, strategy = max_reachability(mdp, np.array([False, True, False, False]))
    assert values.tolist() == pytest.approx([1.0, 1.0, 0.5, 0.0])  # from 0 keep trying a
    assert strategy[0] == 0


def test_a_strategy_that_loops_away_from_the_target_is_worth_zero_there():
    # 0 -a-> 1, 0 -b-> 2 (target); 1 -a-> 0, 1 -b-> 2: both can reach the target, but the
    # strategy (a, a) loops 0 <-> 1 forever: a singular system unless the loop is seen as 0
    successors = np.array([[[1], [2]], [[0], [2]], [[2], [2]]])
    probabilities = np.array([[[1.0], [1.0]], [[1.0], [1.0]], [[1.0], [0.0]]])
    mdp = MDP(successors, probabilities, probabilities.sum(axis=2) > 0)
    target = np.array([False, False, True])
    values = evaluate_reachability(mdp, np.array([0, 0, 0]), target, np.zeros(3, dtype=bool))
    assert values.tolist() == [0.0, 0.0, 1.0]
    assert evaluate_reachability(mdp, np.array([0, 1, 0]), target,
                                 np.zeros(3, dtype=bool)).tolist() == [1.0, 1.0, 1.0]


def test_policy_iteration_backs_off_when_an_evaluation_fails(monkeypatch, caplog):
    """A strategy whose linear system cannot be solved (on large products: nearly absorbing loops
    closed by switches on round-off gains) sends max_reachability back to the last strategy it
    evaluated, with coarser switching; the first evaluation failing is an error."""
    import deepcsrl.exact.mdp as mdp_module
    from deepcsrl.errors import SolverError

    # 0 -a-> {1 (target), 3 (sink)}, 0 -b-> 2 -> {1: 0.9, 3: 0.1}: policy iteration starts
    # with a (one step closer), then switches to b (nothing reaches 1 almost surely)
    successors = np.array([[[1, 3], [2, 0]], [[1, 0], [1, 0]], [[1, 3], [1, 0]],
                           [[3, 0], [3, 0]]])
    probabilities = np.array([[[.5, .5], [1, 0]], [[1, 0], [0, 0]], [[.9, .1], [0, 0]],
                              [[1, 0], [0, 0]]])
    mdp = MDP(successors, probabilities, probabilities.sum(axis=2) > 0)
    target = np.array([False, True, False, False])
    evaluate, calls = mdp_module.evaluate_reachability, []

    def failing_on(call):
        def evaluate_or_fail(*args, **kwargs):
            calls.append(1)
            if len(calls) == call:
                raise SolverError("sparse solve did not converge (simulated)")
            return evaluate(*args, **kwargs)
        return evaluate_or_fail

    monkeypatch.setattr(mdp_module, "evaluate_reachability", failing_on(2))
    with caplog.at_level("WARNING"):
        values, strategy = max_reachability(mdp, target)
    assert np.allclose(values, [0.9, 1.0, 0.9, 0.0]) and strategy[0] == 1 and len(calls) == 3
    assert "back to the last strategy evaluated" in caplog.text
    calls.clear()
    monkeypatch.setattr(mdp_module, "evaluate_reachability", failing_on(1))
    with pytest.raises(SolverError, match="simulated"):
        max_reachability(mdp, target)


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_case_studies_are_solved_exactly_at_every_state(case):
    if case == "robust":
        grid, formula = robust_game(load_map("robust")), PHI1
    else:
        grid, formula = adversary_game(load_map("adversary")), f"({PHI1}) & G !a"
    bounds = optimum_bounds(grid.game, translate(formula))
    assert bounds.exact, f"gap {bounds.gap}"
    start = bounds.product.start
    lower, upper = bounds.at(start)
    assert lower == pytest.approx(upper, abs=1e-9)
    if case == "robust":  # the paper: b and c can be visited forever inside the e zone
        assert np.allclose(bounds.lower[~bounds.product.is_dummy], 1.0)


def test_strategy_iteration_converges_with_paper_discounts():
    product = build_product(adversary_game(load_map("adversary")).game,
                            translate(f"({PHI1}) & G !a"))
    solution = solve_discounted(product)
    assert solution.residual < 1e-9
    q = np.where(product.action_mask, solution.q_values, np.nan)
    chosen = q[np.arange(product.num_states), solution.strategy]
    controller = product.owner == CONTROLLER
    assert np.allclose(chosen[controller], np.nanmax(q, axis=1)[controller], atol=1e-9)
    assert np.allclose(chosen[~controller], np.nanmin(q, axis=1)[~controller], atol=1e-9)
