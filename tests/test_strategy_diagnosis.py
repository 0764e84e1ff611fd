"""The diagnosis every evaluation reports: wrong controller states where plays from the start go
(``wrong_states``) and where plays from any grid cell go (``grid_wrong_states``), counted against
the exact discounted game's Q-values on the adversary case study; and the minimal set of
corrections ``study_deep.py critical`` reports."""

import numpy as np
import pytest

from deepcsrl.configs import compose
from deepcsrl.exact import certified_probability
from deepcsrl.exact.certify import fix_strategy
from deepcsrl.exact.diagnose import diagnose_strategy, minimal_corrections
from deepcsrl.exact.mdp import MDP, reachable_from
from deepcsrl.experiment import build_setup, optimum
from deepcsrl.games.game import CONTROLLER, ENVIRONMENT
from deepcsrl.run.evaluation import Evaluator, Record, Snapshot


@pytest.fixture(scope="module")
def adversary():
    cfg = compose(["+exp=adversary"])
    setup = build_setup(cfg)
    bounds = optimum(cfg, setup)
    evaluator = Evaluator(setup, bounds.product, bounds)
    exact_q = evaluator.exact_q  # [P, A*], nan where an action is not available
    best = np.where(np.isnan(exact_q), -np.inf, exact_q).argmax(axis=1)  # [P]
    return evaluator, best


def reached(product, strategy, starts):
    sources = np.zeros(product.num_states, dtype=bool)
    sources[starts] = True
    mask = fix_strategy(product, strategy, CONTROLLER)
    return reachable_from(MDP(product.successors, product.probabilities, mask), sources)


def test_the_exact_greedy_strategy_has_no_wrong_state_anywhere(adversary):
    evaluator, best = adversary
    result = evaluator.certify(Snapshot(0, best, best, {}))
    assert result.wrong_states == 0 and result.grid_wrong_states == 0
    assert result.start == pytest.approx(0.2, abs=1e-9)


def test_a_wrong_action_off_the_start_plays_counts_only_for_the_grid(adversary):
    evaluator, best = adversary
    product, exact_q = evaluator.product, evaluator.exact_q
    from_start = reached(product, best, [product.start])
    from_grid = reached(product, best, evaluator.sources)
    # a controller state only plays from other cells reach, with an action worse than the best
    gaps = np.nanmax(exact_q, axis=1)[:, None] - exact_q  # [P, A*]
    candidates = [x for x in np.flatnonzero(from_grid & ~from_start
                                            & (product.owner == CONTROLLER)
                                            & ~product.is_dummy)
                  if np.nanmax(gaps[x]) > 1e-6]
    assert candidates, "the case study has such states (its grid reaches beyond the start's plays)"
    state = candidates[0]
    wrong = best.copy()
    wrong[state] = int(np.nanargmax(gaps[state]))
    result = evaluator.certify(Snapshot(0, wrong, wrong, {}))
    assert result.wrong_states == 0 and result.grid_wrong_states == 1
    direct = diagnose_strategy(product, wrong, exact_q, starts=evaluator.sources)
    assert direct.wrong_states == 1 and direct.worst_gap == pytest.approx(np.nanmax(gaps[state]))
    record = Record()
    record.add(result)
    assert record.history[0]["grid_wrong_states"] == 1 and record.history[0]["wrong_states"] == 0


def test_the_environments_half_is_diagnosed_against_its_own_best_the_smallest(adversary):
    evaluator, best = adversary
    product, exact_q = evaluator.product, evaluator.exact_q
    environment = np.flatnonzero((product.owner == ENVIRONMENT) & ~product.is_dummy)
    exact = best.copy()  # the fixture's argmax is the environment's worst action
    exact[environment] = np.where(np.isnan(exact_q), np.inf, exact_q)[environment].argmin(axis=1)
    assert diagnose_strategy(product, exact, exact_q, player=ENVIRONMENT).wrong_states == 0
    mask = fix_strategy(product, exact, ENVIRONMENT)
    seen = reachable_from(MDP(product.successors, product.probabilities, mask),
                          np.eye(1, product.num_states, product.start, dtype=bool)[0])
    spread = np.nanmax(exact_q, axis=1) - np.nanmin(exact_q, axis=1)  # [P]
    state = next(e for e in environment if seen[e] and spread[e] > 1e-3)
    wrong = exact.copy()
    wrong[state] = best[state]
    found = diagnose_strategy(product, wrong, exact_q, player=ENVIRONMENT)
    assert found.wrong_states == 1 and found.worst_gap == pytest.approx(spread[state])
    assert found.reachable_states > 0
    # the controller's diagnosis does not look at the environment's actions
    assert (diagnose_strategy(product, wrong, exact_q).wrong_states
            == diagnose_strategy(product, exact, exact_q).wrong_states == 0)


def test_minimal_corrections_keeps_exactly_what_is_needed_in_few_calls():
    rng = np.random.default_rng(3)
    candidates = list(rng.permutation(5000))
    required = set(candidates[i] for i in (10, 2000, 4999))
    kept, calls = minimal_corrections(candidates, lambda trial: required <= set(trial))
    assert set(kept) == required
    assert calls <= 3 * 4 * int(np.log2(5000)) + 20  # one at a time: 5,000
    # "any two of these four": the last two in the candidates' order are kept
    group = [candidates[i] for i in (5, 6, 700, 800)]
    kept, _ = minimal_corrections(candidates, lambda trial: len(set(group) & set(trial)) >= 2)
    assert kept == group[2:]


def test_minimal_corrections_of_a_spoiled_strategy_still_certify_the_optimum(adversary):
    """The exact optimal strategy with 20 reachable controller states spoiled: the corrections
    kept restore the optimum at the start (and here each kept one is needed on its own)."""
    evaluator, best = adversary
    product = evaluator.product
    rng = np.random.default_rng(0)
    controller = np.flatnonzero(reached(product, best, [product.start])
                                & (product.owner == CONTROLLER) & ~product.is_dummy)
    spoiled = rng.choice(controller, 20, replace=False)
    strategy = best.copy()
    for s in spoiled:  # another available game action
        others = [a for a in np.flatnonzero(product.action_mask[s, :product.num_game_actions])
                  if a != best[s]]
        strategy[s] = others[0] if others else best[s]

    def at_start(corrected):
        fixed = strategy.copy()
        fixed[corrected] = best[corrected]
        return certified_probability(product, fixed, sources=[product.start])[product.start]

    optimum = at_start(spoiled)
    assert at_start([]) < optimum - 1e-6  # the spoiling matters
    kept, _ = minimal_corrections(list(spoiled), lambda trial: at_start(trial) >= optimum - 1e-9)
    assert 0 < len(kept) < len(spoiled)
    assert at_start(kept) >= optimum - 1e-9
    for s in kept:
        assert at_start([x for x in kept if x != s]) < optimum - 1e-9


def test_value_ratios_compare_learned_with_exact_values_at_live_controller_states():
    from test_tabular_minimax_q import gamble

    from deepcsrl.exact import solve_discounted
    from deepcsrl.exact.diagnose import value_ratios
    from deepcsrl.logic import translate
    from deepcsrl.product import Discounts, build_product

    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    exact = solve_discounted(product).values  # [P]
    live = (product.owner == CONTROLLER) & ~product.is_dummy & (exact > 1e-3)
    assert 0 < live.sum() < product.num_states  # some states are left out
    assert np.allclose(value_ratios(product, exact, exact), 1.0)
    halved = value_ratios(product, np.where(live, exact / 2, 7.0), exact)
    assert len(halved) == live.sum() and np.allclose(halved, 0.5)  # the others never count
    with pytest.raises(ValueError, match=r"must be \[P\]"):
        value_ratios(product, exact[:-1], exact)


def test_every_evaluation_reports_how_far_the_values_have_caught_up(adversary):
    from types import SimpleNamespace

    import torch

    evaluator, best = adversary
    exact_q = np.nan_to_num(evaluator.exact_q, nan=-1.0)  # [P, A*]

    class ExactTimes:
        """A learner whose Q-values are the exact ones times ``factor`` (its greedy: the best)."""

        env_steps = 7

        def __init__(self, factor):
            self.factor = factor

        def strategy(self, env, tolerance=0.0):
            return best

        def q_values(self, states):
            return torch.as_tensor(exact_q)[states] * self.factor

    env = SimpleNamespace(device=torch.device("cpu"))
    for factor in (1.0, 0.75):
        result = evaluator(ExactTimes(factor), env)
        assert result.value_ratio == pytest.approx(factor)
    record = Record()
    record.add(result)
    assert record.history[0]["value_ratio"] == pytest.approx(0.75)
    # a snapshot without values (e.g. one saved in a checkpoint before they were read) has none
    assert np.isnan(evaluator.certify(Snapshot(0, best, best, {})).value_ratio)
