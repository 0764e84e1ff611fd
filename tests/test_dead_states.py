"""Dead automaton states: found from the automaton alone, worth exactly 0 in the product (checked
with the exact solver), plays restarted when they enter one, and learners bootstrapping 0 there."""

import numpy as np
import pytest
import torch
from random_games import random_game, random_strategy

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.games import CONTROLLER, ENVIRONMENT, game_from_transitions
from deepcsrl.learn import DeepConfig, DeepLearner, TabularConfig, train_deep, train_tabular
from deepcsrl.learn.networks import one_hot_game_features, product_features
from deepcsrl.learn.rollout import epsilon_greedy_rollout
from deepcsrl.logic import RabinAutomaton, translate
from deepcsrl.product import Discounts, build_product


def test_dead_states_are_those_that_cannot_reach_a_rewarding_edge():
    # one proposition (letters 0, 1), one pair. 0 --1--> 0 is in B only (rewarding);
    # 1 moves to 2 on every letter; 2 loops; 3's only edges are in B and C (no reward).
    delta = np.array([[1, 0], [2, 2], [2, 2], [3, 0]])
    inf = np.zeros((4, 2, 1), dtype=bool)
    fin = np.zeros((4, 2, 1), dtype=bool)
    inf[0, 1, 0] = True
    inf[3, 0, 0] = fin[3, 0, 0] = True  # in both: counts as C only, earns nothing
    automaton = RabinAutomaton(("p",), delta, fin, inf)
    # 3 still reaches 0 on letter 1, so it is live; 1 and 2 never earn again
    assert automaton.dead_states().tolist() == [False, True, True, False]
    delta[3, 1] = 3  # now 3 only loops on its marked-both edge
    assert RabinAutomaton(("p",), delta, fin, inf).dead_states().tolist() == [
        False, True, True, True]


def test_the_rejecting_sink_of_a_safety_formula_is_dead():
    automaton = translate("GF b & G !a")
    dead = automaton.dead_states()
    assert dead.sum() == 1
    sink = int(np.flatnonzero(dead)[0])
    assert automaton.delta[automaton.initial, automaton.letter({"a"})] == sink
    assert not dead[automaton.initial]
    assert not translate("GF b").dead_states().any()


@pytest.mark.parametrize("formula, has_dead", [
    ("GF p & G !q", True), ("FG p & G !q", True), ("F q & G !p", True), ("GF p & GF q", False),
    ("(GF p & FG !q) | (GF q & FG !p)", False)])
def test_dead_product_states_are_worth_zero_and_closed_under_successors(formula, has_dead):
    rng = np.random.default_rng(7)
    found_dead = 0
    for _ in range(6):
        product = build_product(random_game(rng), translate(formula), Discounts(0.9, 0.99, 0.999))
        dead = product.is_dead
        found_dead += int(dead.sum())
        successors = product.successors[dead][product.probabilities[dead] > 0]
        assert dead[successors].all()  # once dead, always dead
        values = solve_discounted(product).values
        assert np.all(values[dead] == 0.0)
        for strategy in (solve_discounted(product).strategy, random_strategy(rng, product)):
            assert np.all(certified_probability(product, strategy)[dead] == 0.0)
    assert (found_dead > 0) == has_dead  # where there are dead states, the checks bit


def hazard():
    """From s0 the controller risks the hazard {a} (0.4) for the goal {b} (0.6), or asks the
    environment, which then picks the hazard. s2 ({b}) and s3 ({a}) are absorbing."""
    C, E = CONTROLLER, ENVIRONMENT
    return game_from_transitions(
        ["a", "b"], [C, E, C, C],
        {(0, 0): {2: 0.6, 3: 0.4}, (0, 1): {1: 1.0}, (1, 0): {2: 1.0}, (1, 1): {3: 1.0},
         (2, 0): {2: 1.0}, (3, 0): {3: 1.0}},
        [[], [], ["b"], ["a"]])


@pytest.fixture(scope="module")
def hazard_product():
    return build_product(hazard(), translate("GF b & G !a"), Discounts(0.5, 0.9, 0.95))


def test_plays_that_enter_a_dead_state_end_there_and_restart(hazard_product):
    product = hazard_product
    assert product.is_dead.any()
    env = BatchedProductEnv(product, 512, max_steps=50, seed=0, restart_dead=True)
    starts = env.reset()
    assert not env.dead[starts].any()
    terminated = 0
    for _ in range(20):
        step = env.step(torch.zeros(512, dtype=torch.int64))
        assert torch.equal(step.terminated, env.dead[step.next_state])
        assert not env.dead[step.state].any()  # every play goes on from a live state
        assert torch.all(env.elapsed[step.terminated] == 0)
        terminated += int(step.terminated.sum())
    assert terminated > 0
    plain = BatchedProductEnv(product, 512, max_steps=50, seed=0)
    plain.reset()
    for _ in range(20):
        assert not plain.step(torch.zeros(512, dtype=torch.int64)).terminated.any()


def test_a_rollout_ends_where_the_play_restarted(hazard_product):
    env = BatchedProductEnv(hazard_product, 256, max_steps=50, seed=1, restart_dead=True)
    env.reset()
    played = epsilon_greedy_rollout(env, lambda s: torch.zeros(len(s), env.num_actions), 1.0,
                                    8, torch.float32)
    assert played.terminated.any()
    assert torch.equal(played.ended, played.truncated | played.terminated)
    assert torch.equal(played.terminated, env.dead[played.next_state])


def test_tabular_never_bootstraps_a_dead_state_and_learns_the_exact_values(hazard_product):
    product = hazard_product
    env = BatchedProductEnv(product, 256, max_steps=20, seed=0, restart_dead=True)
    # optimistic: a dead entry's 1 would leak into its predecessors' targets (γ · 1 = 0.95)
    config = TabularConfig(total_steps=256 * 4000, num_envs=256, alpha_start=0.5,
                           alpha_end=0.0, epsilon_start=0.5, epsilon_end=0.5, q_init=1.0,
                           restart_dead=True)
    learner = train_tabular(env, config)
    exact = solve_discounted(product)
    learned = np.where(product.action_mask, learner.q.numpy(), np.nan)
    assert np.all(learned[product.is_dead[:, None] & product.action_mask] == 0.0)
    hazard_state = product.encode(3, product.automaton.initial)  # {a}: its successor is dead
    assert learned[hazard_state, 0] < 1e-9
    assert np.nanmax(np.abs(learned - exact.q_values)) < 0.05
    assert certified_probability(product, learner.strategy(env))[product.start] == \
        pytest.approx(0.6)


def test_deep_stores_dead_successors_without_a_bootstrap(hazard_product):
    product = hazard_product
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0, restart_dead=True)
    config = DeepConfig(total_steps=64 * 4 * 20, num_envs=64, n_step=4, hidden=16,
                        buffer_size=10_000, batch_size=64, learning_starts=10**9,
                        restart_dead=True)
    learner = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed=0)
    env.reset()
    train_deep(env, config, learner)
    stored = learner.buffer.size
    next_state = learner.buffer.storage["next_state"][:stored]
    discount = learner.buffer.storage["discount"][:stored]
    into_dead = env.dead[next_state]
    assert into_dead.any()
    assert torch.all(discount[into_dead] == 0) and torch.all(discount[~into_dead] > 0)
    # plays never live in dead states, and no sibling was relabeled into one
    assert not env.dead[learner.buffer.storage["state"][:stored]].any()
    q = learner.q_values(torch.arange(product.num_states))
    assert torch.all(q[env.dead] == 0)


def test_relabeling_makes_no_siblings_in_dead_states(hazard_product):
    from deepcsrl.learn.relabel import Relabeler

    env = BatchedProductEnv(hazard_product, 256, max_steps=50, seed=2)
    env.reset()
    played = epsilon_greedy_rollout(env, lambda s: torch.zeros(len(s), env.num_actions), 1.0,
                                    8, torch.float32)
    relabeled = Relabeler(env).expand(played.state.view(-1), played.action.view(-1),
                                      played.next_state.view(-1))
    siblings = relabeled.state[:, 1:][relabeled.valid[:, 1:]]
    assert len(siblings) > 0 and not env.dead[siblings].any()
