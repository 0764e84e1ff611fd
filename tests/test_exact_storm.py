"""Certified probabilities agree with Storm's Pmin on the MDP a strategy induces."""

import numpy as np
import pytest
from case_studies import case_study
from ltl_lasso import random_formula, to_text
from random_games import random_game, random_strategy
from storm_check import storm_pmin

from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.games import CONTROLLER
from deepcsrl.logic import translate
from deepcsrl.product import build_product

pytest.importorskip("stormpy", reason="the Storm cross-check needs the [verify] extra")



def compare(product, strategy, formula, tmp_path) -> np.ndarray:
    """Our certified probabilities where Storm has a value; asserts they agree to 1e-6, with
    either backend of our maximal reachability (Storm's LTL model checking builds its own
    automaton and product, so it checks our end components and product either way)."""
    storm = storm_pmin(product, strategy, formula, tmp_path)
    checked = ~np.isnan(storm)
    assert checked.any()
    for backend in ("native", "storm"):
        ours = certified_probability(product, strategy, backend=backend)
        worst = np.abs(ours[checked] - storm[checked]).max()
        assert worst <= 1e-6, f"{formula}, backend {backend}: max difference {worst} from Storm"
    return ours[checked]


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_random_games_formulas_and_strategies(tmp_path):
    rng = np.random.default_rng(11)
    values, multi_pair = [], 0
    templates = ["GF p", "FG q", "GF p & FG !q", "(GF p & FG q) | (GF q & FG !p)",
                 "G(p -> F q)", "p U q", "F G p | G F q", "(GF p -> GF q) & (FG p | GF !q)"]
    for case in range(36):
        game = random_game(rng)
        formula = templates[case % len(templates)] if case < 16 else to_text(
            random_formula(rng, ["p", "q"], depth=3))
        product = build_product(game, translate(formula))
        multi_pair += product.num_pairs > 1
        # odd cases: a random strategy (with random copy switches); even: the discounted optimum
        strategy = random_strategy(rng, product) if case % 2 else solve_discounted(product).strategy
        values.append(compare(product, strategy, formula, tmp_path))
    values = np.concatenate(values)
    assert len(values) > 200 and multi_pair >= 2
    assert ((values > 1e-6) & (values < 1 - 1e-6)).sum() >= 30  # not only 0/1 answers


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_case_studies_with_their_discounted_optimal_strategies(case, tmp_path):
    game, formula = case_study(case)
    product = build_product(game, translate(formula))
    strategy = solve_discounted(product).strategy
    compare(product, strategy, formula, tmp_path)


def random_distribution(rng, product, switch_probability=0.2):
    """A randomized controller strategy: uniform over a random non-empty subset of each
    controller state's game actions, or (sometimes) a pure ε-switch."""
    distribution = np.zeros(product.action_mask.shape)
    pure = random_strategy(rng, product, switch_probability)
    for p in range(product.num_states):
        allowed = np.flatnonzero(product.action_mask[p])
        game_actions = allowed[allowed < product.num_game_actions]
        if product.owner[p] != CONTROLLER or pure[p] >= product.num_game_actions \
                or len(game_actions) == 0:
            distribution[p, pure[p]] = 1.0
            continue
        chosen = rng.choice(game_actions, size=int(rng.integers(min(2, len(game_actions)),
                                                             len(game_actions) + 1)),
                            replace=False)
        weights = rng.integers(1, 4, size=len(chosen)).astype(float)
        distribution[p, chosen] = weights / weights.sum()
    return distribution


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_randomized_strategies_agree_with_storm(tmp_path):
    rng = np.random.default_rng(5)
    templates = ["GF p", "FG q", "GF p & FG !q", "(GF p & FG q) | (GF q & FG !p)",
                 "G(p -> F q)", "F G p | G F q"]
    values, mixed_states, multi_pair = [], 0, 0
    for case in range(30):
        game = random_game(rng)
        formula = templates[case % len(templates)]
        product = build_product(game, translate(formula))
        multi_pair += product.num_pairs > 1
        distribution = random_distribution(rng, product)
        mixed_states += int(((distribution > 0).sum(axis=1) > 1).sum())
        values.append(compare(product, distribution, formula, tmp_path))
    values = np.concatenate(values)
    assert mixed_states > 30 and multi_pair >= 2
    assert ((values > 1e-6) & (values < 1 - 1e-6)).sum() >= 15
