"""Greedy choice among exactly tied actions: ``first`` (the lowest index, ``argmax``'s rule, the
default) or ``ranked``, a fixed order per state (a hash of the state and action), so that no
action is favoured everywhere and a tied state's choice is the same wherever and whenever it is
asked for; the option refused by name and carried from the config to the plays."""

import numpy as np
import pytest
import torch
from case_studies import case_study_product

from deepcsrl.configs import compose
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.envs.batched import tie_rank_table, tie_ranks
from deepcsrl.experiment import ConfigError
from deepcsrl.games import CONTROLLER, ENVIRONMENT
from deepcsrl.learn import DeepConfig, TabularConfig
from deepcsrl.learn.deep import DeepLearner
from deepcsrl.learn.networks import product_state_features
from deepcsrl.learn.rollout import greedy_actions, greedy_strategy
from deepcsrl.learn.tabular import TabularLearner
from deepcsrl.run.config import build_run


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


def test_first_is_argmax_s_rule():
    generator = torch.Generator().manual_seed(0)
    q = torch.randint(0, 3, (5_000, 6), generator=generator).double()  # many exact ties
    mask = torch.rand(5_000, 6, generator=generator) < 0.7
    mask[:, 5] = True
    owner = torch.randint(0, 2, (5_000,), generator=generator)
    argmax = torch.where(mask, q, -torch.inf).argmax(dim=-1)  # the first maximal index
    argmin = torch.where(mask, q, torch.inf).argmin(dim=-1)
    want = torch.where(owner == CONTROLLER, argmax, argmin)
    first = tie_rank_table(5_000, 6, "first")
    assert torch.equal(greedy_actions(q, mask, owner, first), want)
    ranked = greedy_actions(q, mask, owner, tie_rank_table(5_000, 6, "ranked"))
    assert (ranked != want).float().mean() > 0.2  # the other rule does differ on ties...
    value = q.gather(1, want[:, None])[:, 0]
    assert torch.equal(q.gather(1, ranked[:, None])[:, 0], value)  # ... never on the value
    assert mask.gather(1, ranked[:, None]).all()


def test_an_unknown_rule_is_refused_by_name():
    with pytest.raises(ValueError, match="tie_break='lowest' is not one of"):
        DeepConfig(tie_break="lowest")
    with pytest.raises(ValueError, match="tie_break='lowest' is not one of"):
        TabularConfig(tie_break="lowest")
    with pytest.raises(ValueError, match="tie_break='lowest'"):
        tie_rank_table(3, 2, "lowest")


@pytest.mark.parametrize("case", ["robust", "adversary"])
def test_learners_break_ties_by_the_env_s_ranks(case):
    product = case_study_product(case)
    env = BatchedProductEnv(product, 4, tie_break="ranked")
    assert torch.equal(env.tie_rank.long(), tie_ranks(torch.arange(env.num_states),
                                                       env.num_actions))
    # an untrained Q-table is one tie everywhere: its strategy follows the ranks
    tabular = TabularLearner.fresh(env, TabularConfig(num_envs=4, q_init=1.0,
                                                      tie_break="ranked"))
    by_rank = torch.where(env.action_mask, env.tie_rank, -1).argmax(dim=-1).numpy()
    np.testing.assert_array_equal(tabular.strategy(env), by_rank)
    controller = (product.owner == CONTROLLER) & (product.action_mask.sum(axis=1) > 1)
    assert (by_rank[controller] == 0).mean() < 0.5  # not action 0 (N) nearly everywhere


def test_deep_breaks_the_ties_of_dead_states_by_rank():
    product = case_study_product("adversary")  # G !a: its DRA has a rejecting sink
    env = BatchedProductEnv(product, 4, tie_break="ranked")
    by_rank = torch.where(env.action_mask, env.tie_rank, -1).argmax(dim=-1).numpy()
    # deep reports exactly 0 at dead states, whatever the network says: ties broken by rank
    deep = DeepLearner(env, DeepConfig(num_envs=4, tie_break="ranked"),
                       product_state_features(env))
    strategy, dead = deep.strategy(env), product.is_dead
    assert dead.sum() > 100
    np.testing.assert_array_equal(strategy[dead], by_rank[dead])
    # and a strategy asked for twice is the same (memoryless, no coin flipped per call)
    np.testing.assert_array_equal(greedy_strategy(deep.q_values, env), strategy)


@pytest.mark.parametrize("agent", ["tabular", "deep"])
def test_the_train_config_chooses_the_plays_rule(tmp_path, agent):
    base = ["+exp=robust", f"agent={agent}", "train.optimum=skip"]
    env = build_run(compose(base), tmp_path / "default").env
    assert torch.equal(env.tie_rank, tie_rank_table(env.num_states, env.num_actions, "first"))
    env = build_run(compose([*base, "agent.tie_break=ranked"]), tmp_path / "ranked").env
    assert torch.equal(env.tie_rank, tie_rank_table(env.num_states, env.num_actions, "ranked"))
    with pytest.raises(ConfigError, match="tie_break='coin' is not one of"):
        build_run(compose([*base, "agent.tie_break=coin"]), tmp_path / "bad")
    assert not (tmp_path / "bad").exists()
