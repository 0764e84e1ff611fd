"""Relabeled siblings under consistent targets: a controller's game step that the environment
answered is relabeled as the pair of steps, so that a stall stays a stall in every DRA state and
copy (bootstraps from its own action) instead of a one-step sibling worth ``≈ γ·V``."""

import numpy as np
import pytest
import torch
from case_studies import case_study_product

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import q_values, solve_discounted
from deepcsrl.games import CONTROLLER, ENVIRONMENT, load_map, robust_game
from deepcsrl.learn.deep import answered_siblings
from deepcsrl.learn.relabel import Relabeler
from deepcsrl.learn.rollout import greedy_actions
from deepcsrl.product import Discounts


@pytest.fixture(scope="module")
def robust():
    return case_study_product("robust", Discounts(0.9, 0.99, 0.9999))  # φ1: 4 DRA states, 1 pair


def random_rollout(env, steps):
    """``state, action, next_state, ended`` of uniformly random play, ``[steps, N]`` each."""
    rows = []
    for _ in range(steps):
        state = env.state
        mask = env.action_mask[state].double()
        action = torch.multinomial(mask, 1, generator=env.generator)[:, 0]
        step = env.step(action)
        rows.append((state, action, step.next_state, step.truncated | step.terminated))
    return [torch.stack(x) for x in zip(*rows)]


def siblings_with_answers(env, steps=6):
    state, action, next_state, ended = random_rollout(env, steps)
    relabeler = Relabeler(env)
    relabeled = relabeler.expand(state.view(-1), action.view(-1), next_state.view(-1))
    answers = relabeler.answers(relabeled, state, action, next_state, ended)
    return (state, action, next_state, ended), relabeled, answers


def test_answers_continue_each_sibling_with_the_plays_next_game_step(robust):
    env = BatchedProductEnv(robust, 256, seed=0)
    env.reset()
    (state, action, next_state, ended), relabeled, answers = siblings_with_answers(env)
    T, N = state.shape
    M = relabeled.state.shape[1]
    valid = answers.valid.view(T, N, M)
    assert not valid[-1].any()  # the last step's answer is in the next rollout
    assert valid[..., 1:].any()
    # column 0 answers the original: the play's own next step
    own = valid[:-1, :, 0]
    assert torch.equal(answers.action.view(T, N, M)[:-1, :, 0][own], action[1:][own])
    assert torch.equal(answers.next_state.view(T, N, M)[:-1, :, 0][own], next_state[1:][own])
    # only controller game steps answered by the environment's game step, in the same play
    owner = torch.as_tensor(robust.owner.copy())
    answered = valid.any(dim=2)
    assert (owner[state][answered] == CONTROLLER).all()
    assert (owner[state[1:]][answered[:-1]] == ENVIRONMENT).all()
    assert not (ended[answered]).any()
    # every answer is a real product transition from the sibling's environment state
    y = relabeled.next_state[answers.valid].numpy()
    b, z = answers.action[answers.valid].numpy(), answers.next_state[answers.valid].numpy()
    reachable = ((robust.successors[y, b] == z[:, None]) & (robust.probabilities[y, b] > 0))
    assert reachable.any(axis=1).all()


def test_stall_siblings_close_loops_and_other_pairs_run_on_two_steps(robust):
    env = BatchedProductEnv(robust, 512, seed=1)
    env.reset()
    (state, action, next_state, ended), relabeled, answers = siblings_with_answers(env, steps=8)
    keep = relabeled.valid[:, 1:]
    s, a, y = (x[:, 1:][keep] for x in (relabeled.state, relabeled.action, relabeled.next_state))
    r, d = env.reward_discount(s, a)
    sibling = {"state": s, "action": a, "reward": r, "discount": d, "next_state": y,
               "loop": torch.zeros_like(s, dtype=torch.bool)}
    exact = torch.as_tensor(np.nan_to_num(q_values(robust, solve_discounted(robust).values)))
    b, z, answered = (x[:, 1:][keep] for x in (answers.action, answers.next_state, answers.valid))
    rows = answered_siblings(sibling, b, z, answered, lambda x: exact[x], env)

    # the environment answered with its optimal action (exact ties broken by the state's ranks)
    greedy = greedy_actions(exact, env.action_mask, env.owner, env.tie_rank)
    paired = answered & (greedy[y] == b)
    assert paired.any() and (~paired).any()
    r2, d2 = env.reward_discount(y[paired], b[paired])
    torch.testing.assert_close(rows["reward"][paired], r[paired] + d[paired] * r2)
    torch.testing.assert_close(rows["discount"][paired], d[paired] * d2)
    assert torch.equal(rows["next_state"][paired], z[paired])
    for name in ("reward", "discount", "next_state"):  # the rest stay one-step siblings
        assert torch.equal(rows[name][~paired], sibling[name][~paired])
    # loops: exactly the pairs that come back to the sibling's own product state
    assert torch.equal(rows["loop"], paired & (z == s))
    assert rows["loop"].any()
    loops = rows["loop"]
    assert (robust.game_state[s[loops].numpy()] == robust.game_state[z[loops].numpy()]).all()
    # with loop_steps=1 a two-step return is no loop
    short = answered_siblings(sibling, b, z, answered, lambda x: exact[x], env, loop_steps=1)
    assert not short["loop"].any()


def test_the_stall_in_every_dra_state_is_a_loop_where_the_automaton_returns(robust):
    """Pushing N at (0, 1) (the environment holds the robot there) in DRA state 1: each other
    DRA state's sibling of the stall is a loop exactly where reading the two labels brings the
    automaton back (here: DRA state 0, where a play that keeps pushing stays)."""
    grid = robust_game(load_map("robust"))
    cell = grid.state((0, 1))
    env = BatchedProductEnv(robust, 1, seed=0)
    x0 = int(robust.encode(cell, 1, 0))
    push_north, hold = 0, 0  # the environment's first action at e keeps the robot where it was
    e = int(robust.successors[x0, push_north, 0])
    assert robust.probabilities[x0, push_north, 0] == 1 and robust.owner[e] == ENVIRONMENT
    held = int(robust.successors[e, hold, 0])  # the same cell, the automaton moved on
    assert robust.game_state[held] == cell and robust.probabilities[e, hold, 0] == 1
    state = torch.tensor([[x0], [e]])
    action = torch.tensor([[push_north], [hold]])
    next_state = torch.tensor([[e], [held]])
    ended = torch.zeros_like(state, dtype=torch.bool)
    relabeler = Relabeler(env)
    relabeled = relabeler.expand(state.view(-1), action.view(-1), next_state.view(-1))
    answers = relabeler.answers(relabeled, state, action, next_state, ended)
    keep = relabeled.valid[0, 1:]
    s = relabeled.state[0, 1:][keep]
    sibling = {"state": s, "action": relabeled.action[0, 1:][keep],
               "reward": torch.zeros(len(s), dtype=torch.float64),
               "discount": torch.ones(len(s), dtype=torch.float64),
               "next_state": relabeled.next_state[0, 1:][keep],
               "loop": torch.zeros_like(s, dtype=torch.bool)}
    A = robust.action_mask.shape[1]
    # Q rising with the action index: the environment's strict argmin is action 0, hold
    hold_is_greedy = lambda x: torch.arange(A, dtype=torch.float64).expand(len(x), A)  # noqa: E731
    rows = answered_siblings(sibling, answers.action[0, 1:][keep],
                             answers.next_state[0, 1:][keep], answers.valid[0, 1:][keep],
                             hold_is_greedy, env)
    q = robust.dra_state[s.numpy()]
    label = robust.next_dra_state
    back = label[robust.game_state[e], label[cell, q]] == q
    assert len(s) == robust.automaton.num_states - 1 and back.sum() == 1
    np.testing.assert_array_equal(rows["loop"].numpy(), back)
