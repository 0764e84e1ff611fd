"""The Storm backend of maximal reachability: the same values as the native policy iteration,
accepted only when proven near the maximum, a fallback when it gives up, and clear errors when
asked for without stormpy."""

import logging

import numpy as np
import pytest
from case_studies import case_study_product
from random_games import random_game, random_strategy

from deepcsrl.configs import compose
from deepcsrl.errors import DeepCSRLError, SolverError
from deepcsrl.exact import best_response_probability, certified_probability, solve_discounted
from deepcsrl.exact import storm as storm_backend
from deepcsrl.exact.mdp import MDP, max_reachability_values
from deepcsrl.experiment import ConfigError, build_setup
from deepcsrl.logic import translate
from deepcsrl.product import build_product

if not storm_backend.available():
    pytest.skip("the Storm backend needs stormpy 2 (the [storm] extra)", allow_module_level=True)


def chain_mdp():
    """State 0: action 0 reaches the target 1 w.p. 0.3 (twice listed: 0.1 + 0.2) or the sink 2,
    action 1 loops on 0; state 3 can only loop; state 4 has no available action at all."""
    successors = np.array([[[1, 1, 2], [0, 0, 0]], [[1, 0, 0], [0, 0, 0]],
                           [[2, 0, 0], [0, 0, 0]], [[3, 0, 0], [0, 0, 0]],
                           [[0, 0, 0], [0, 0, 0]]])
    probabilities = np.array([[[0.1, 0.2, 0.7], [1, 0, 0]], [[1, 0, 0], [0, 0, 0]],
                              [[1, 0, 0], [0, 0, 0]], [[1, 0, 0], [0, 0, 0]],
                              [[0, 0, 0], [0, 0, 0]]], dtype=float)
    mask = np.array([[True, True], [True, False], [True, False], [True, False],
                     [False, False]])
    return MDP(successors, probabilities, mask), np.array([False, True, False, False, False])


def test_a_small_mdp_with_merged_successors_and_a_state_without_actions():
    mdp, target = chain_mdp()
    np.testing.assert_allclose(storm_backend.max_reachability(mdp, target),
                               [0.3, 1.0, 0.0, 0.0, 0.0], atol=1e-12)


@pytest.mark.filterwarnings("ignore:no state of the game carries")
def test_backends_agree_on_random_games_certification_and_best_response():
    rng = np.random.default_rng(3)
    formulas = ["GF p", "FG q", "GF p & FG !q", "(GF p & FG q) | (GF q & FG !p)", "p U q"]
    strict = 0
    for case in range(25):
        product = build_product(random_game(rng), translate(formulas[case % len(formulas)]))
        strategy = random_strategy(rng, product) if case % 2 else \
            solve_discounted(product).strategy
        native = certified_probability(product, strategy, backend="native")
        storm = certified_probability(product, strategy, backend="storm")
        np.testing.assert_allclose(storm, native, atol=1e-10)
        strict += int(((native > 1e-6) & (native < 1 - 1e-6)).sum())
        environment = solve_discounted(product).strategy
        np.testing.assert_allclose(best_response_probability(product, environment, "storm"),
                                   best_response_probability(product, environment, "native"),
                                   atol=1e-10)
    assert strict >= 20  # not only 0/1 answers, which Storm's graph precomputation decides


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_backends_agree_on_the_case_studies_optimal_strategies(case):
    product = case_study_product(case)
    strategy = solve_discounted(product).strategy
    native = certified_probability(product, strategy, backend="native")
    storm = certified_probability(product, strategy, backend="storm")
    np.testing.assert_allclose(storm, native, atol=1e-10)
    assert storm[product.start] == pytest.approx({"robust": 1.0, "adversary": 0.2}[case],
                                                  abs=1e-9)


def walk_mdp(m=30):
    """A fair random walk on 1..m between the target 0 and the sink m+1; state 1 may also jump
    to the sink (a choice, so that Storm's min-max solver runs). Maximal reachability from i is
    1 - i/(m+1), which value iteration approaches only over many sweeps."""
    n = m + 2
    successors, probabilities = np.zeros((n, 2, 2), int), np.zeros((n, 2, 2))
    mask = np.zeros((n, 2), dtype=bool)
    for i in range(1, m + 1):
        successors[i, 0], probabilities[i, 0], mask[i, 0] = [i - 1, i + 1], [0.5, 0.5], True
    successors[1, 1], probabilities[1, 1, 0], mask[1, 1] = [n - 1, n - 1], 1.0, True
    for i in (0, n - 1):
        successors[i, 0], probabilities[i, 0, 0], mask[i, 0] = i, 1.0, True
    target = np.zeros(n, dtype=bool)
    target[0] = True
    return MDP(successors, probabilities, mask), target, 1 - np.arange(n) / (m + 1)


def test_values_stopped_short_of_the_maximum_raise_and_auto_falls_back_to_native(
        monkeypatch, caplog):
    mdp, target, exact = walk_mdp()
    np.testing.assert_allclose(max_reachability_values(mdp, target, "storm"), exact, atol=1e-10)
    monkeypatch.setattr(storm_backend, "MAX_ITERATIONS", 10)  # value iteration stops early
    with pytest.raises(SolverError, match="could not be proven within 1e-09"):
        max_reachability_values(mdp, target, "storm")
    with caplog.at_level(logging.WARNING, logger="deepcsrl.exact.mdp"):
        values = max_reachability_values(mdp, target, "auto")
    np.testing.assert_allclose(values, exact, atol=1e-12)
    assert "native policy iteration instead" in caplog.text


def test_storm_values_below_the_maximum_by_more_than_the_margin_are_refused(monkeypatch):
    mdp, target, exact = walk_mdp()
    solved = storm_backend.max_reachability(mdp, target)
    for short, accepted in ((1e-10, True), (1e-7, False)):
        lowered = np.where(target, 1.0, np.maximum(solved - short, 0.0))
        monkeypatch.setattr(storm_backend, "max_reachability", lambda *_, v=lowered: v)
        if accepted:
            np.testing.assert_allclose(max_reachability_values(mdp, target, "storm"), lowered)
        else:
            with pytest.raises(SolverError, match="could not be proven"):
                max_reachability_values(mdp, target, "storm")


def test_unknown_or_unavailable_backends_are_refused(monkeypatch):
    mdp, target = chain_mdp()
    with pytest.raises(DeepCSRLError, match="exact.backend='fast' is not one of"):
        max_reachability_values(mdp, target, "fast")
    with pytest.raises(ConfigError, match=r"exact\.backend='fast'"):
        build_setup(compose(["+exp=robust", "exact.backend=fast"]))
    monkeypatch.setattr(storm_backend, "available", lambda: False)
    with pytest.raises(DeepCSRLError, match=r"pip install 'stormpy>=2'"):
        max_reachability_values(mdp, target, "storm")
    # auto without stormpy solves natively
    np.testing.assert_allclose(max_reachability_values(mdp, target, "auto"),
                               [0.3, 1.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_storm_past_its_time_limit_gives_way_to_native(monkeypatch):
    mdp, target, exact = walk_mdp()
    monkeypatch.setattr(storm_backend, "MIN_SECONDS", 0.0)
    monkeypatch.setattr(storm_backend, "SECONDS_PER_STATE", 0.0)  # no time at all
    with pytest.raises(SolverError, match="took longer than 0 s"):
        max_reachability_values(mdp, target, "storm")
    np.testing.assert_allclose(max_reachability_values(mdp, target, "auto"), exact, atol=1e-12)


def test_restricted_certifications_try_native_first_and_fall_back_to_storm(monkeypatch, caplog):
    import deepcsrl.exact.mdp as mdp_module

    rng = np.random.default_rng(11)
    product = build_product(random_game(rng), translate("GF p & FG !q"))
    strategy = random_strategy(rng, product)
    whole = certified_probability(product, strategy, backend="native")
    calls = []

    def storm_called(mdp, target):
        calls.append("storm")
        return storm_solve(mdp, target)

    def native_called(*args, **kwargs):
        calls.append("native")
        return native_solve(*args, **kwargs)

    storm_solve, native_solve = storm_backend.max_reachability, mdp_module.max_reachability
    monkeypatch.setattr(storm_backend, "max_reachability", storm_called)
    monkeypatch.setattr(mdp_module, "max_reachability", native_called)
    sources = [product.start]
    restricted = certified_probability(product, strategy, sources, backend="auto")
    assert calls == ["native"]  # a run's evaluation: native policy iteration alone
    assert restricted[product.start] == pytest.approx(whole[product.start], abs=1e-12)
    calls.clear()
    certified_probability(product, strategy, backend="auto")
    assert calls == ["storm"]  # the whole product (the optimum's): Storm first

    def native_fails(*args, **kwargs):
        calls.append("native")
        raise SolverError("policy iteration gave up")

    monkeypatch.setattr(mdp_module, "max_reachability", native_fails)
    calls.clear()
    with caplog.at_level(logging.WARNING, logger="deepcsrl.exact.mdp"):
        fallback = certified_probability(product, strategy, sources, backend="auto")
    assert calls == ["native", "storm"] and "solving by Storm instead" in caplog.text
    assert fallback[product.start] == pytest.approx(whole[product.start], abs=1e-10)
