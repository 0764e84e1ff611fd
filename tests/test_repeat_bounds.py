"""``repeat_returns=bounds``: returns through εz-greedy's repeats become one-sided bounds (a lower
bound on the controller's Q, an upper one on the environment's) beside the targets, which stop at
repeats."""

import pytest
import torch
from test_deep_minimax_q import certified_after_learning_the_tiny_game

from deepcsrl.games import CONTROLLER, ENVIRONMENT
from deepcsrl.learn.deep import DeepConfig, bounded_targets, rollout_transitions
from deepcsrl.learn.rollout import Rollout


def one_play() -> tuple[Rollout, torch.Tensor]:
    """One play, T = 6, states 0..5 each entered once, the players taking turns: the controller
    explores at 0, the environment answers greedily at 1, the controller repeats its action at 2,
    the environment explores at 3, the controller answers greedily at 4 and the environment
    repeats at 5. Returns the rollout and ``owner [P]``."""
    column = lambda values, dtype=None: torch.tensor(values, dtype=dtype)[:, None]  # noqa: E731
    played = Rollout(state=column([0, 1, 2, 3, 4, 5]), action=column([1, 0, 1, 2, 0, 2]),
                     greedy=column([False, True, False, False, True, False]),
                     repeated=column([False, False, True, False, False, True]),
                     reward=column([1.0, 2.0, 4.0, 8.0, 16.0, 32.0], torch.float32),
                     discount=torch.full((6, 1), 0.5), next_state=column([1, 2, 3, 4, 5, 6]),
                     truncated=torch.zeros(6, 1, dtype=torch.bool),
                     terminated=torch.zeros(6, 1, dtype=torch.bool))
    owner = torch.tensor([CONTROLLER, ENVIRONMENT] * 3 + [CONTROLLER])
    return played, owner


def rows_for(repeat_returns: str) -> dict[str, torch.Tensor]:
    played, owner = one_play()
    config = DeepConfig(exploration_repeat_mu=2.0, consistent=False, relabel=False,
                        repeat_returns=repeat_returns)
    return rollout_transitions(played, owner, config)


def test_targets_stop_at_repeats_and_returns_through_them_are_added_as_bounds():
    bounded, none, both = rows_for("bounds"), rows_for("none"), rows_for("both")
    steps = 6
    for name in none:  # the first T·N rows are the targets of repeat_returns=none
        assert torch.equal(bounded[name][:steps], none[name]), name
    assert not bounded["bound"][:steps].any()
    # the controller's exploring step 0 runs on through its repeat at 2 (to the environment's
    # exploring move at 3), the environment's step 3 through its repeat at 5; the other steps'
    # returns are the same either way and get no second row
    assert none["next_state"].tolist() == [2, 2, 3, 5, 5, 6]
    assert both["next_state"].tolist() == [3, 2, 3, 6, 5, 6]
    through = [0, 3]
    assert bounded["bound"][steps:].all() and len(bounded["state"]) == steps + len(through)
    for name in set(none) - {"bound"}:
        assert torch.equal(bounded[name][steps:], both[name][through]), name
    assert bounded["reward"][steps:].tolist() == pytest.approx([1 + 0.5 * (2 + 0.5 * 4),
                                                                8 + 0.5 * (16 + 0.5 * 32)])


def test_without_bounds_a_rollout_gives_one_row_per_step_and_no_bound():
    for mode in ("both", "controller", "environment", "none"):
        rows = rows_for(mode)
        assert len(rows["state"]) == 6 and not rows["bound"].any()


def test_a_bound_moves_q_only_from_the_wrong_side():
    q = torch.tensor([0.5, 0.5, 0.5, 0.5, 0.5, 0.5], requires_grad=True)
    y = torch.tensor([0.7, 0.3, 0.7, 0.3, 0.7, 0.3])
    bound = torch.tensor([True, True, True, True, False, False])
    owner = torch.tensor([CONTROLLER, CONTROLLER, ENVIRONMENT, ENVIRONMENT, CONTROLLER,
                          ENVIRONMENT])
    targets = bounded_targets(q, y, bound, owner)
    # controller: a lower bound of 0.7 pulls Q up, 0.3 holds already; environment: an upper
    # bound of 0.3 pulls Q down, 0.7 holds; plain rows keep their targets
    assert targets.tolist() == pytest.approx([0.7, 0.5, 0.5, 0.3, 0.7, 0.3])
    assert not targets.requires_grad
    ((q - targets) ** 2).sum().backward()
    assert (q.grad[[1, 2]] == 0).all() and (q.grad[[0, 3, 4, 5]] != 0).all()


@pytest.mark.slow  # ~10 s; CI runs it (.ci/run)
def test_the_deep_learner_learns_a_tiny_game_to_its_optimum_with_bounds():
    assert certified_after_learning_the_tiny_game(
        exploration_repeat_mu=2.0, repeat_returns="bounds") == pytest.approx(0.6)
