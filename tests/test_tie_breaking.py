"""Greedy choice among exactly tied actions: a fixed order per state (a hash of the state and
action), so that no action is favoured everywhere and a tied state's choice is the same wherever
and whenever it is asked for."""

import numpy as np
import pytest
import torch
from case_studies import case_study_product

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.games import CONTROLLER, ENVIRONMENT
from deepcsrl.learn import DeepConfig, TabularConfig
from deepcsrl.learn.deep import DeepLearner
from deepcsrl.learn.networks import product_state_features
from deepcsrl.learn.rollout import greedy_actions, greedy_strategy, tie_ranks
from deepcsrl.learn.tabular import TabularLearner


def test_ranks_are_a_permutation_per_state_and_a_pure_function_of_the_state():
    states = torch.arange(50_000)
    ranks = tie_ranks(states, 7)
    assert ranks.shape == (50_000, 7)
    assert torch.equal(ranks.sort(dim=-1).values, torch.arange(7).expand(50_000, 7))
    # the same rows whatever batch a state is asked in, and in whatever order
    some = torch.tensor([49_999, 3, 12_345, 3])
    assert torch.equal(tie_ranks(some, 7), ranks[some])
    assert not torch.equal(ranks[0], ranks[1])  # not one order for every state


def test_a_strict_best_wins_whatever_its_rank():
    q = torch.tensor([[0.1, 0.9, 0.5], [0.1, 0.9, 0.5], [0.1, 0.9, 0.5]], dtype=torch.float64)
    mask = torch.tensor([[True, True, True], [True, True, True], [True, False, True]])
    owner = torch.tensor([CONTROLLER, ENVIRONMENT, CONTROLLER])
    for ranks in (torch.tensor([[2, 0, 1]] * 3), torch.tensor([[0, 1, 2]] * 3)):
        assert greedy_actions(q, mask, owner, ranks).tolist() == [1, 0, 2]


def test_a_tie_goes_to_the_highest_ranked_available_tied_action():
    q = torch.tensor([[0.5, 0.9, 0.9, 0.9], [0.2, 0.2, 0.7, 0.2]])
    mask = torch.tensor([[True, True, True, False], [True, True, True, True]])
    owner = torch.tensor([CONTROLLER, ENVIRONMENT])
    ranks = torch.tensor([[3, 0, 1, 2], [1, 3, 2, 0]])
    # controller: 1, 2 tie (3 is unavailable, 0 is worse, though both rank higher); environment:
    # the minimum 0.2 ties at 0, 1, 3 (2 ranks higher but is not tied)
    assert greedy_actions(q, mask, owner, ranks).tolist() == [2, 1]


def test_all_tied_states_choose_every_available_action_about_equally_often():
    P, A = 40_000, 5
    mask = torch.ones(P, A, dtype=torch.bool)
    mask[:, 4] = False  # one action unavailable everywhere: never chosen
    owner = torch.zeros(P, dtype=torch.int64)
    chosen = greedy_actions(torch.zeros(P, A), mask, owner, tie_ranks(torch.arange(P), A))
    shares = torch.bincount(chosen, minlength=A).double() / P
    assert shares[4] == 0
    assert torch.allclose(shares[:4], torch.full((4,), 0.25, dtype=torch.float64), atol=0.01)


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_learners_break_ties_by_the_env_s_ranks(case):
    product = case_study_product(case)
    env = BatchedProductEnv(product, 4)
    assert torch.equal(env.tie_rank.long(), tie_ranks(torch.arange(env.num_states),
                                                       env.num_actions))
    # an untrained Q-table is one tie everywhere: its strategy follows the ranks
    tabular = TabularLearner.fresh(env, TabularConfig(num_envs=4, q_init=1.0))
    by_rank = torch.where(env.action_mask, env.tie_rank, -1).argmax(dim=-1).numpy()
    np.testing.assert_array_equal(tabular.strategy(env), by_rank)
    controller = (product.owner == CONTROLLER) & (product.action_mask.sum(axis=1) > 1)
    assert (by_rank[controller] == 0).mean() < 0.5  # not action 0 (N) nearly everywhere


def test_deep_breaks_the_ties_of_dead_states_by_rank():
    product = case_study_product("adversary")  # G !a: its DRA has a rejecting sink
    env = BatchedProductEnv(product, 4)
    by_rank = torch.where(env.action_mask, env.tie_rank, -1).argmax(dim=-1).numpy()
    # deep reports exactly 0 at dead states, whatever the network says: ties broken by rank
    deep = DeepLearner(env, DeepConfig(num_envs=4), product_state_features(env))
    strategy, dead = deep.strategy(env), product.is_dead
    assert dead.sum() > 100
    np.testing.assert_array_equal(strategy[dead], by_rank[dead])
    # and a strategy asked for twice is the same (memoryless, no coin flipped per call)
    np.testing.assert_array_equal(greedy_strategy(deep.q_values, env), strategy)
