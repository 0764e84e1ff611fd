"""Deep minimax-Q: n-step transitions, minimax double-Q targets, encodings, and learning a tiny
game to its exact optimum."""

import numpy as np
import pytest
import torch
from test_tabular_minimax_q import gamble
from torch import nn

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.envs.batched import tie_ranks
from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.games import CONTROLLER, ENVIRONMENT, adversary_game, load_map, robust_game
from deepcsrl.learn.deep import (
    DeepConfig,
    DeepLearner,
    minimax_targets,
    n_step_transitions,
    train_deep,
)
from deepcsrl.learn.networks import (
    QNetwork,
    grid_game_features,
    one_hot_game_features,
    product_features,
    relative_grid_features,
)
from deepcsrl.learn.replay import Batch
from deepcsrl.logic import translate
from deepcsrl.product import Discounts, build_product


def test_n_step_transitions_run_on_through_greedy_steps_only():
    # T = 3 steps of 3 plays; play 1 explores at step 1, play 2 is truncated after step 0
    rewards = torch.tensor([[1.0, 1.0, 1.0], [2.0, 2.0, 2.0], [4.0, 4.0, 4.0]], dtype=torch.float64)
    discounts = torch.tensor([[0.5, 0.5, 0.5], [0.25, 0.25, 0.25], [0.1, 0.1, 0.1]],
                             dtype=torch.float64)
    next_states = torch.tensor([[10, 20, 30], [11, 21, 31], [12, 22, 32]])
    greedy = torch.tensor([[True, True, True], [True, False, True], [True, True, True]])
    cut = torch.tensor([[False, False, True], [False, False, False], [False, False, False]])
    states = torch.tensor([[9, 19, 29], [10, 20, 30], [11, 21, 31]])
    returns, products, ends, loops = n_step_transitions(rewards, discounts, states, next_states,
                                                        greedy, cut, consistent=True)
    assert not loops.any()  # no state comes back
    # play 0 runs on to the end: 1 + .5 (2 + .25 · 4)
    assert returns[0, 0] == pytest.approx(1 + 0.5 * (2 + 0.25 * 4))
    assert products[0, 0] == pytest.approx(0.5 * 0.25 * 0.1) and ends[0, 0] == 12
    # play 1: the exploring action at step 1 ends step 0's transition right after step 0
    assert returns[0, 1] == 1.0 and products[0, 1] == 0.5 and ends[0, 1] == 20
    assert returns[1, 1] == pytest.approx(2 + 0.25 * 4) and ends[1, 1] == 22
    # play 2: a truncation is not crossed
    assert returns[0, 2] == 1.0 and ends[0, 2] == 30
    assert returns[1, 2] == pytest.approx(2 + 0.25 * 4) and ends[1, 2] == 32
    # the last step is always a one-step transition
    assert torch.equal(ends[2], next_states[2]) and torch.equal(returns[2], rewards[2])


def test_consistent_transitions_stop_where_the_play_returns_and_bootstrap_its_action():
    # one play, T = 4: states 5 -> 6 -> 5 -> 6 -> 7, all greedy; step 0's run returns to 5 after
    # step 1, step 1's run returns to 6 after step 2; steps 2 and 3 run to the end
    rewards = torch.tensor([[1.0], [2.0], [4.0], [8.0]], dtype=torch.float64)
    discounts = torch.tensor([[0.5], [0.5], [0.5], [0.5]], dtype=torch.float64)
    states = torch.tensor([[5], [6], [5], [6]])
    next_states = torch.tensor([[6], [5], [6], [7]])
    greedy = torch.ones(4, 1, dtype=torch.bool)
    cut = torch.zeros(4, 1, dtype=torch.bool)
    returns, products, ends, loops = n_step_transitions(rewards, discounts, states, next_states,
                                                        greedy, cut, consistent=True)
    assert loops[:, 0].tolist() == [True, True, False, False]
    assert ends[:, 0].tolist() == [5, 6, 7, 7]
    assert returns[0, 0] == pytest.approx(1 + 0.5 * 2) and products[0, 0] == pytest.approx(0.25)
    assert returns[1, 0] == pytest.approx(2 + 0.5 * 4) and products[1, 0] == pytest.approx(0.25)
    assert returns[2, 0] == pytest.approx(4 + 0.5 * 8) and products[2, 0] == pytest.approx(0.25)
    # without consistency every run goes on to the rollout's end
    _, _, plain_ends, plain_loops = n_step_transitions(rewards, discounts, states, next_states,
                                                       greedy, cut)
    assert not plain_loops.any() and plain_ends[:, 0].tolist() == [7, 7, 7, 7]


def reference_transitions(rewards, discounts, states, next_states, greedy, cut, consistent,
                          repeated, owner, repeat_players):
    """n_step_transitions written as the loops its docstring describes, one (t, play) at a time."""
    T, N = rewards.shape
    returns = torch.zeros(T, N, dtype=torch.float64)
    products = torch.ones(T, N, dtype=torch.float64)
    ends, loops = torch.zeros(T, N, dtype=torch.int64), torch.zeros(T, N, dtype=torch.bool)
    for n in range(N):
        for t in range(T):
            mover = int(owner[t, n])
            u, total, product = t, 0.0, 1.0
            while True:
                total += product * float(rewards[u, n])
                product *= float(discounts[u, n])
                if consistent and next_states[u, n] == states[t, n]:
                    loops[t, n] = True
                    break
                runs_on = u + 1 < T and not cut[u, n] and (
                    greedy[u + 1, n] or (mover in repeat_players and repeated[u + 1, n]
                                         and owner[u + 1, n] == mover))
                if not runs_on:
                    break
                u += 1
            returns[t, n], products[t, n], ends[t, n] = total, product, next_states[u, n]
    return returns, products, ends, loops


@pytest.mark.parametrize("consistent", [False, True])
@pytest.mark.parametrize("repeat_players", [None, (CONTROLLER,), (ENVIRONMENT,),
                                            (CONTROLLER, ENVIRONMENT)])
def test_n_step_transitions_match_the_step_by_step_definition(consistent, repeat_players):
    generator = torch.Generator().manual_seed(3)
    T, N = 24, 9
    rand = lambda *shape: torch.rand(*shape, generator=generator)  # noqa: E731
    greedy, cut, repeated = rand(T, N) < 0.7, rand(T, N) < 0.05, rand(T, N) < 0.3
    states = torch.randint(0, 4, (T, N), generator=generator)
    next_states = torch.randint(0, 4, (T, N), generator=generator)
    owner = torch.randint(0, 2, (T, N), generator=generator)
    rewards, discounts = rand(T, N).double(), 0.5 + 0.5 * rand(T, N).double()
    repeats = ({} if repeat_players is None else
               {"repeated": repeated, "owner": owner, "repeat_players": repeat_players})
    got = n_step_transitions(rewards, discounts, states, next_states, greedy, cut, consistent,
                             **repeats)
    want = reference_transitions(rewards, discounts, states, next_states, greedy, cut,
                                 consistent, repeated, owner, repeat_players or ())
    assert torch.allclose(got[0], want[0]) and torch.allclose(got[1], want[1])
    assert torch.equal(got[2], want[2]) and torch.equal(got[3], want[3])


def test_a_loop_bootstraps_from_the_action_it_took():
    table = torch.tensor([[5.0, 9.0], [0.0, 0.0]])
    batch = Batch(state=torch.tensor([0, 0]), action=torch.tensor([0, 0]),
                  reward=torch.tensor([1.0, 1.0]), discount=torch.tensor([0.5, 0.5]),
                  next_state=torch.tensor([0, 0]), next_owner=torch.tensor([0, 0]),
                  next_mask=torch.ones(2, 2, dtype=torch.bool), loop=torch.tensor([True, False]))
    y = minimax_targets(batch, Fixed(table), Fixed(table), double_q=True,
                        tie_rank=tie_ranks(torch.arange(2), 2))
    assert y.tolist() == [1 + 0.5 * 5.0, 1 + 0.5 * 9.0]  # Q(s, a) vs V(s)


class Fixed(nn.Module):
    """A 'network' returning a fixed Q-table row per state."""

    def __init__(self, table):
        super().__init__()
        self.table = torch.tensor(table)

    def forward(self, state):
        return self.table[state]


def test_targets_max_at_controller_min_at_environment_with_double_q():
    online = Fixed([[0.0, 0.0, 0.0], [1.0, 3.0, 2.0], [1.0, 3.0, 2.0]])
    target = Fixed([[0.0, 0.0, 0.0], [10.0, 20.0, 30.0], [10.0, 20.0, 30.0]])
    batch = Batch(loop=torch.zeros(3, dtype=torch.bool),
                  state=torch.tensor([0, 0, 0]), action=torch.tensor([0, 0, 0]),
                  reward=torch.tensor([1.0, 1.0, 1.0]), discount=torch.tensor([0.5, 0.5, 0.25]),
                  next_state=torch.tensor([1, 2, 1]),
                  next_owner=torch.tensor([CONTROLLER, ENVIRONMENT, CONTROLLER]),
                  next_mask=torch.tensor([[True, True, True], [True, True, True],
                                          [True, False, True]]))
    # online picks argmax 1 / argmin 0 / argmax among {0, 2} = 2; the target network values them
    ranks = tie_ranks(torch.arange(3), 3)
    assert minimax_targets(batch, online, target, double_q=True, tie_rank=ranks).tolist() == [
        1 + 0.5 * 20, 1 + 0.5 * 10, 1 + 0.25 * 30]
    # without double Q the target network picks too
    assert minimax_targets(batch, online, target, double_q=False, tie_rank=ranks).tolist() == [
        1 + 0.5 * 30, 1 + 0.5 * 10, 1 + 0.25 * 30]


def test_grid_features_are_one_to_one_and_small():
    for grid in (robust_game(load_map("robust")),
                 adversary_game(load_map("adversary"), (0, 3), (4, 1))):
        features = grid_game_features(grid.robot_cell, grid.adversary_cell)
        assert len(np.unique(features, axis=0)) == grid.game.num_states
        assert (features.max(axis=0) + 1).sum() < grid.game.num_states
    assert one_hot_game_features(4).tolist() == [[0], [1], [2], [3]]


def test_relative_grid_features_add_the_adversarys_offsets_from_the_robot():
    grid = adversary_game(load_map("adversary"), (0, 3), (4, 1))
    features = relative_grid_features(grid.robot_cell, grid.adversary_cell)  # [S, 7]
    assert (features[:, :5] == grid_game_features(grid.robot_cell, grid.adversary_cell)).all()
    offsets = features[:, 5:] - features[:, 5:].min(axis=0)  # the shift is the same everywhere
    shifted = grid.adversary_cell - grid.robot_cell
    assert (offsets == shifted - shifted.min(axis=0)).all()
    assert features.min() >= 0 and features[:, 5:].max() <= 9  # 2 * 5 - 1 offsets per axis
    # the same relative position in different cells shares the feature values
    together = (grid.adversary_cell == grid.robot_cell).all(axis=1)
    assert len(np.unique(features[together, 5:], axis=0)) == 1
    alone = robust_game(load_map("robust"))  # no adversary: a constant 0
    assert (relative_grid_features(alone.robot_cell, alone.adversary_cell)[:, 5:] == 0).all()


def test_network_sums_one_embedding_per_feature():
    features = torch.tensor([[0, 0], [1, 0], [0, 1]])
    net = QNetwork(features, num_actions=2, hidden=4, layers=1)
    # one shared table: rows 0-1 for feature 0's values, rows 2-3 for feature 1's
    assert net.index.tolist() == [[0, 2], [1, 2], [0, 3]]
    with torch.no_grad():
        net.embedding.weight.copy_(torch.arange(16.0).view(4, 4))
        summed = net.embedding(net.index)
    assert summed[1].tolist() == [12.0, 14.0, 16.0, 18.0]  # row 1 + row 2
    assert net(torch.tensor([0, 1, 2])).shape == (3, 2)


def test_layer_norm_normalises_every_hidden_pre_activation():
    features = torch.tensor([[0, 0], [1, 0], [0, 1]])
    net = QNetwork(features, num_actions=2, hidden=4, layers=2, layer_norm=True)
    norms = [m for m in net.head if isinstance(m, torch.nn.LayerNorm)]
    assert len(norms) == 2  # one before each ReLU
    pre_activation = net.head[0](net.embedding(net.index) + net.bias)  # [3, 4]
    assert torch.allclose(pre_activation.mean(dim=1), torch.zeros(3), atol=1e-6)
    assert torch.allclose(pre_activation.var(dim=1, unbiased=False), torch.ones(3), atol=1e-3)
    assert not any(isinstance(m, torch.nn.LayerNorm)
                   for m in QNetwork(features, num_actions=2, hidden=4).head)


def test_product_encoding_gives_every_product_state_its_own_embedding():
    from deepcsrl.learn.networks import product_state_features

    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 4, max_steps=20, seed=0)
    features = product_state_features(env)
    assert features.tolist() == [[p] for p in range(product.num_states)]
    net = QNetwork(features, env.num_actions)
    assert net.embedding.weight.shape[0] == product.num_states  # one row per product state


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="loss"):
        DeepConfig(loss="l1")
    with pytest.raises(ValueError, match="target_tau"):
        DeepConfig(target_tau=0.0)
    with pytest.raises(ValueError, match="n_step"):
        DeepConfig(n_step=0)


def certified_after_learning_the_tiny_game(**options) -> float:
    """Deep minimax-Q on the tiny gamble game (64 plays × 4 steps × 400 iterations) with
    ``options`` on top of small sizes: the FINAL greedy strategy's certified probability at the
    start (the optimum is 0.6)."""
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0)
    config = DeepConfig(**{**dict(total_steps=64 * 4 * 400, num_envs=64, n_step=4, hidden=32,
                                  buffer_size=20000, batch_size=256, learning_starts=1000,
                                  learning_rate=3e-3, gradient_steps=8, epsilon_start=0.5,
                                  epsilon_end=0.3), **options})
    learner = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed=0)
    env.reset()
    train_deep(env, config, learner)
    return float(certified_probability(product, learner.strategy(env))[product.start])


@pytest.mark.parametrize("n_step, relabel, action_gap", [
    pytest.param(1, False, 0.0, marks=pytest.mark.slow),  # 24-28 s; CI runs it (.ci/run)
    pytest.param(4, True, 0.9, marks=pytest.mark.slow),  # 16 s; CI runs it (.ci/run)
])
def test_learns_a_tiny_game_to_its_exact_optimum(n_step, relabel, action_gap):
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 64, max_steps=20, seed=0)
    # the defaults (consistent targets, clipped bootstraps, step size falling to 0) but for the
    # sizes; the FINAL strategy is judged
    config = DeepConfig(total_steps=64 * n_step * 1000, num_envs=64, n_step=n_step,
                        relabel=relabel, action_gap=action_gap, hidden=32, buffer_size=20000,
                        batch_size=256, learning_starts=1000, learning_rate=3e-3,
                        gradient_steps=8, epsilon_start=0.5, epsilon_end=0.3)
    features = product_features(env, one_hot_game_features(product.game.num_states))
    learner = DeepLearner(env, config, features, seed=0)
    env.reset()
    train_deep(env, config, learner)
    exact = solve_discounted(product)
    # advantage learning's fixed point: V* kept, other actions 1/(1-β) times as far from it
    v = exact.values[:, None]
    expected = v + (exact.q_values - v) / (1 - action_gap)
    states = torch.arange(product.num_states)
    learned = np.where(product.action_mask, learner.q_values(states).numpy(), np.nan)
    best = exact.q_values == v
    assert np.abs(learned - expected)[best].max() < 0.05  # unscaled values
    assert np.nanmax(np.abs(learned - expected)[~best]) < 0.05 / (1 - action_gap)
    strategy = learner.strategy(env)
    assert certified_probability(product, strategy)[product.start] == pytest.approx(0.6)


def test_advantage_learning_target_subtracts_the_gap_to_the_best_action():
    table = Fixed([[1.0, 3.0, 2.0], [1.0, 3.0, 2.0]])  # state 0 controller, state 1 environment
    batch = Batch(loop=torch.zeros(2, dtype=torch.bool),
                  state=torch.tensor([0, 1]), action=torch.tensor([2, 2]),
                  reward=torch.tensor([0.0, 0.0]), discount=torch.tensor([0.0, 0.0]),
                  next_state=torch.tensor([0, 0]), next_owner=torch.tensor([0, 0]),
                  next_mask=torch.ones(2, 3, dtype=torch.bool))
    owner = torch.tensor([CONTROLLER, ENVIRONMENT])
    mask = torch.ones(2, 3, dtype=torch.bool)
    y = minimax_targets(batch, table, table, True, tie_ranks(torch.arange(2), 3), action_gap=0.5,
                        mask=mask, owner=owner)
    # controller: V = 3, Q = 2 → -0.5 · 1; environment: V = 1, Q = 2 → -0.5 · (-1)
    assert y.tolist() == [-0.5, 0.5]


@pytest.mark.parametrize("end", [None, 0.0])
def test_advantage_learning_beta_follows_its_schedule(end):
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 16, max_steps=20, seed=0)
    config = DeepConfig(total_steps=16 * 4 * 10, num_envs=16, n_step=4, hidden=8,
                        buffer_size=1000, batch_size=32, learning_starts=0, gradient_steps=1,
                        action_gap=0.8, action_gap_end=end)
    learner = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed=0)
    env.reset()
    seen = []
    train_deep(env, config, learner, lambda _, stats: seen.append(stats["action_gap"]),
               log_every=1)
    # β of iteration i is set from the env steps before it: 0.8 · (1 − i/10) when falling to 0
    expected = [0.8] * 10 if end is None else [0.8 * (1 - i / 10) for i in range(10)]
    assert seen == pytest.approx(expected)
    with pytest.raises(ValueError, match="action_gap_end"):
        DeepConfig(action_gap_end=1.0)


@pytest.mark.parametrize("decay", [1.0, 0.4])
def test_learning_rate_is_held_then_falls_over_the_last_fraction_of_the_run(decay):
    product = build_product(gamble(), translate("GF b"), Discounts(0.5, 0.9, 0.95))
    env = BatchedProductEnv(product, 16, max_steps=20, seed=0)
    config = DeepConfig(total_steps=16 * 4 * 10, num_envs=16, n_step=4, hidden=8,
                        buffer_size=1000, batch_size=32, learning_starts=0, gradient_steps=1,
                        learning_rate=1e-3, learning_rate_end=1e-4, learning_rate_decay=decay)
    learner = DeepLearner(env, config, product_features(env, one_hot_game_features(4)), seed=0)
    env.reset()
    seen = []
    train_deep(env, config, learner, lambda _, stats: seen.append(stats["learning_rate"]),
               log_every=1)
    # iteration i is set from the env steps before it (fraction i/10 of the run); the step size
    # holds until 1 - decay and then falls linearly to the end value at the run's end
    expected = [1e-3 + (1e-4 - 1e-3) * min(max((i / 10 - (1 - decay)) / decay, 0), 1)
                for i in range(10)]
    assert seen == pytest.approx(expected)
    assert seen[:6] == pytest.approx([1e-3] * 6) if decay == 0.4 else seen[1] < 1e-3
    assert learner.optimizer.param_groups[0]["lr"] == pytest.approx(expected[-1])
    with pytest.raises(ValueError, match="learning_rate_decay"):
        DeepConfig(learning_rate_decay=0.0)


def test_loop_steps_keeps_only_short_returns_as_loops():
    # one play, T = 5: 5 -> 6 -> 6 -> 7 -> 5 -> 8; step 1 stalls in 6 (a one-step loop), step 0's
    # run comes back to 5 only after four steps
    rewards = torch.ones(5, 1, dtype=torch.float64)
    discounts = torch.full((5, 1), 0.5, dtype=torch.float64)
    states = torch.tensor([[5], [6], [6], [7], [5]])
    next_states = torch.tensor([[6], [6], [7], [5], [8]])
    greedy = torch.ones(5, 1, dtype=torch.bool)
    cut = torch.zeros(5, 1, dtype=torch.bool)
    run = lambda **kw: n_step_transitions(rewards, discounts, states, next_states, greedy, cut,  # noqa: E731
                                          consistent=True, **kw)
    _, _, ends, loops = run()
    assert loops[:, 0].tolist() == [True, True, False, False, False]
    assert ends[:, 0].tolist() == [5, 6, 8, 8, 8]
    _, _, ends, loops = run(loop_steps=2)
    assert loops[:, 0].tolist() == [False, True, False, False, False]
    assert ends[:, 0].tolist() == [8, 6, 8, 8, 8]
