"""εz-greedy exploration (``exploration_repeat_mu``): repeated exploratory actions in the shared
rollout, and deep n-step transitions that run on through a player's own repeats."""

import pytest
import torch
from test_deep_minimax_q import certified_after_learning_the_tiny_game

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.games import CONTROLLER, ENVIRONMENT, adversary_game, load_map
from deepcsrl.learn.deep import DeepConfig, n_step_transitions
from deepcsrl.learn.networks import QNetwork, product_state_features
from deepcsrl.learn.rollout import (
    Rollout,
    draw_from_cdf,
    epsilon_greedy_rollout,
    greedy_actions,
    tabulated,
    uniform_available,
    zeta_weights,
)
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product


def adversary_env(num_envs=64, seed=0):
    grid = adversary_game(load_map("adversary"))
    product = build_product(grid.game, translate("GF b & GF c & G !a"),
                            Discounts(0.99, 0.999, 0.99999))
    env = BatchedProductEnv(product, num_envs, max_steps=1000, seed=seed)
    env.reset()
    return env


def q_of(env, seed=0):
    """A fixed random Q-table, so that greedy actions are known at every state."""
    generator = torch.Generator().manual_seed(seed)
    table = torch.rand(env.num_states, env.num_actions, generator=generator)
    return lambda states: table[states]


def test_without_repeats_the_rollout_is_plain_epsilon_greedy_and_unchanged():
    plays = []
    for mu in (0.0, None):
        env = adversary_env()
        kwargs = {} if mu is None else {"repeat_mu": mu}
        plays.append(epsilon_greedy_rollout(env, q_of(env), 0.3, 16, torch.float32, **kwargs))
    assert not plays[0].repeated.any()
    for name in ("state", "action", "next_state", "reward"):
        assert torch.equal(getattr(plays[0], name), getattr(plays[1], name))


@pytest.mark.parametrize("mu", [0.0, 2.0])
def test_a_rollout_draws_its_numbers_whatever_is_played(mu):
    """Every random number of a rollout is drawn at its start: two different players consume
    the same seed's generator alike (a checkpoint between rollouts needs only its state), while
    their plays differ."""
    plays, states = [], []
    for seed in (0, 1):
        env = adversary_env()
        plays.append(epsilon_greedy_rollout(env, q_of(env, seed), 0.3, 16, torch.float32, mu))
        states.append(env.generator.get_state())
    assert torch.equal(states[0], states[1])
    assert not torch.equal(plays[0].action, plays[1].action)


@pytest.mark.parametrize("mu", [0.0, 2.0])
def test_acting_from_a_table_of_every_state_s_q_plays_exactly_as_the_network(mu):
    # train_deep acts from tabulated(network) on small products: the same play, bit for bit
    plays = []
    for tabulate in (False, True):
        env = adversary_env()
        torch.manual_seed(0)
        network = QNetwork(product_state_features(env), env.num_actions)
        acting = tabulated(network, env) if tabulate else network
        plays.append(epsilon_greedy_rollout(env, acting, 0.3, 32, torch.float32, mu))
    for name in Rollout.__dataclass_fields__:
        assert torch.equal(getattr(plays[0], name), getattr(plays[1], name)), name


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_random_actions_are_uniform_over_the_available_ones_as_multinomial_draws_them(dtype):
    generator = torch.Generator().manual_seed(5)
    mask = torch.rand(4000, 5, generator=generator) < 0.5
    mask[:, 2] |= ~mask.any(dim=1)  # every row has an available action
    race = torch.empty(mask.shape, dtype=dtype).exponential_(
        1.0, generator=torch.Generator().manual_seed(1))
    drawn = uniform_available(mask, race)
    # the same draws as torch.multinomial from the same generator's exponentials
    expected = torch.multinomial(mask.to(dtype), 1, generator=torch.Generator().manual_seed(1))
    assert torch.equal(drawn, expected[:, 0])
    assert mask[torch.arange(len(mask)), drawn].all()  # never an unavailable action
    # uniform over the 3 available actions of one mask, 60,000 draws
    row = torch.tensor([[True, False, True, True, False]]).expand(60000, 5)
    race = torch.empty(row.shape, dtype=dtype).exponential_(1.0, generator=generator)
    counts = torch.bincount(uniform_available(row, race), minlength=5)
    assert counts[[1, 4]].sum() == 0
    shares = counts[[0, 2, 3]].double() / 60000
    assert torch.allclose(shares, torch.full((3,), 1 / 3, dtype=torch.float64), atol=0.01)


def test_a_repeated_action_is_the_run_s_first_and_the_other_player_acts_greedily_meanwhile():
    env = adversary_env(num_envs=256)
    q = q_of(env)
    played = epsilon_greedy_rollout(env, q, 0.3, 32, torch.float32, repeat_mu=1.5)
    owner = env.owner[played.state]  # [T, N]
    greedy = greedy_actions(q(played.state), env.action_mask[played.state], owner,
                            env.tie_rank[played.state])
    assert played.repeated.float().mean() > 0.05  # runs happen (μ = 1.5: long ones)
    T, N = played.state.shape
    for n in range(N):
        moves = {CONTROLLER: [], ENVIRONMENT: []}  # each player's steps so far
        for t in range(T):
            who = int(owner[t, n])
            if played.repeated[t, n]:  # the action of the same player's previous move
                assert moves[who] and int(played.action[t, n]) == int(
                    played.action[moves[who][-1], n])
            moves[who].append(t)
        for t in range(T):  # a run is open while its player's next move repeats
            other = [u for u in range(t + 1, T) if int(owner[u, n]) != int(owner[t, n])]
            if other and played.repeated[other[0], n]:
                assert int(played.action[t, n]) == int(greedy[t, n])
    # repeats stay among the available actions
    assert env.action_mask[played.state.view(-1), played.action.view(-1)].all()


def test_repeats_are_longer_the_smaller_mu():
    fractions = []
    for mu in (4.0, 1.5):
        env = adversary_env(num_envs=256)
        played = epsilon_greedy_rollout(env, q_of(env), 0.1, 32, torch.float32, repeat_mu=mu)
        fractions.append(float(played.repeated.float().mean()))
    assert fractions[0] < fractions[1]
    weights = zeta_weights(2.0, 3)
    assert weights.tolist() == pytest.approx([1.0, 0.25, 1 / 9])


def test_run_lengths_are_drawn_with_the_zeta_probabilities():
    weights = zeta_weights(2.0, 3)
    probabilities = weights / weights.sum()
    cdf = probabilities.cumsum(0)
    generator = torch.Generator().manual_seed(0)
    drawn = draw_from_cdf(cdf, torch.rand(400_000, generator=generator, dtype=torch.float64))
    frequencies = torch.bincount(drawn, minlength=3).double() / len(drawn)
    assert frequencies.tolist() == pytest.approx(probabilities.tolist(), abs=3e-3)
    # the edges: 0 draws the first length, anything at or above the last cdf entry the last
    edges = draw_from_cdf(cdf, torch.tensor([0.0, float(cdf[0]) - 1e-12, float(cdf[0]),
                                             1.0 - 1e-16, 1.0], dtype=torch.float64))
    assert edges.tolist() == [0, 0, 1, 2, 2]


def test_n_step_transitions_run_on_through_the_starting_player_s_repeats_only():
    # one play, T = 5: controller explores at 0, environment greedy at 1, controller repeats at
    # 2, environment greedy at 3, controller explores anew at 4
    owner = torch.tensor([[CONTROLLER], [ENVIRONMENT], [CONTROLLER], [ENVIRONMENT], [CONTROLLER]])
    greedy = torch.tensor([[False], [True], [False], [True], [False]])
    repeated = torch.tensor([[False], [False], [True], [False], [False]])
    rewards = torch.tensor([[1.0], [2.0], [4.0], [8.0], [16.0]], dtype=torch.float64)
    discounts = torch.full((5, 1), 0.5, dtype=torch.float64)
    states = torch.tensor([[0], [1], [2], [3], [4]])
    next_states = states + 1
    cut = torch.zeros(5, 1, dtype=torch.bool)
    returns, products, ends, _ = n_step_transitions(rewards, discounts, states, next_states,
                                                    greedy, cut, repeated=repeated, owner=owner)
    # the controller's run from step 0 goes through its repeat at 2 and the greedy reply at 3,
    # and stops before the new exploratory move at 4
    assert returns[0, 0] == pytest.approx(1 + 0.5 * (2 + 0.5 * (4 + 0.5 * 8)))
    assert products[0, 0] == pytest.approx(0.5 ** 4) and ends[0, 0] == 4
    # the environment's transition from step 1 stops before the controller's repeat
    assert returns[1, 0] == 2.0 and ends[1, 0] == 2
    # without repeats, the controller's transition from 0 stops before step 2 as before
    plain, _, plain_ends, _ = n_step_transitions(rewards, discounts, states, next_states,
                                                 greedy, cut)
    assert plain[0, 0] == pytest.approx(1 + 0.5 * 2) and plain_ends[0, 0] == 2


def test_repeat_players_choose_whose_transitions_run_through_their_repeats():
    # one play, T = 4: the environment explores at 1 and repeats at 3, the controller is greedy
    owner = torch.tensor([[CONTROLLER], [ENVIRONMENT], [CONTROLLER], [ENVIRONMENT]])
    greedy = torch.tensor([[True], [False], [True], [False]])
    repeated = torch.tensor([[False], [False], [False], [True]])
    rewards = torch.tensor([[1.0], [2.0], [4.0], [8.0]], dtype=torch.float64)
    discounts = torch.full((4, 1), 0.5, dtype=torch.float64)
    states = torch.arange(4)[:, None]
    cut = torch.zeros(4, 1, dtype=torch.bool)
    args = (rewards, discounts, states, states + 1, greedy, cut)
    both, _, both_ends, _ = n_step_transitions(*args, repeated=repeated, owner=owner)
    # ends are the states bootstrapped from: step u's successor, u + 1 here
    assert both_ends[1, 0] == 4 and both[1, 0] == pytest.approx(2 + 0.5 * (4 + 0.5 * 8))
    for players in ((CONTROLLER,), ()):  # the environment's run stops before its repeat
        returns, _, ends, _ = n_step_transitions(*args, repeated=repeated, owner=owner,
                                                 repeat_players=players)
        assert ends[1, 0] == 3 and returns[1, 0] == pytest.approx(2 + 0.5 * 4)
        assert ends[0, 0] == 1  # the controller's greedy move stops before the exploring one
    returns, _, ends, _ = n_step_transitions(*args, repeated=repeated, owner=owner,
                                             repeat_players=(ENVIRONMENT,))
    assert ends[1, 0] == 4 and returns[1, 0] == pytest.approx(both[1, 0])  # as with both
    assert DeepConfig(repeat_returns="environment").repeat_returns == "environment"
    with pytest.raises(ValueError, match="repeat_returns"):
        DeepConfig(repeat_returns="adversary")


def test_mu_must_be_zero_or_above_one():
    with pytest.raises(ValueError, match="exploration_repeat_mu"):
        DeepConfig(exploration_repeat_mu=1.0)
    with pytest.raises(ValueError, match="exploration_repeat_mu"):
        DeepConfig(exploration_repeat_mu=-2.0)
    assert DeepConfig(exploration_repeat_mu=2.0).exploration_repeat_mu == 2.0


@pytest.mark.slow  # 7-12 s; CI runs it (.ci/run)
def test_the_deep_learner_learns_a_tiny_game_to_its_optimum_with_repeats():
    assert certified_after_learning_the_tiny_game(exploration_repeat_mu=2.0) == pytest.approx(0.6)
