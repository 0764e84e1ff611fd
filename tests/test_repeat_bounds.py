"""``repeat_returns=bounds``: each replay row keeps the return that stops at εz-greedy's repeats
and the one through them, and its target is the larger of the two at controller states (a
repeated action's return bounds the controller's Q from below), the smaller at the
environment's."""

import pytest
import torch
from test_deep_minimax_q import certified_after_learning_the_tiny_game

from deepcsrl.games import CONTROLLER, ENVIRONMENT
from deepcsrl.learn.deep import DeepConfig, rollout_transitions, tightened_targets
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


FIELDS = ("reward", "discount", "next_state", "loop")


def test_rows_keep_the_return_that_stops_at_repeats_and_the_one_through_them():
    bounded, none, both = rows_for("bounds"), rows_for("none"), rows_for("both")
    # the controller's exploring step 0 runs on through its repeat at 2 (to the environment's
    # exploring move at 3) and the environment's step 3 through its repeat at 5
    assert none["next_state"].tolist() == [2, 2, 3, 5, 5, 6]
    assert both["next_state"].tolist() == [3, 2, 3, 6, 5, 6]
    for name in FIELDS:
        assert torch.equal(bounded[name], none[name]), name
        assert torch.equal(bounded[f"bound_{name}"], both[name]), name
    assert bounded["bound_reward"][[0, 3]].tolist() == pytest.approx(
        [1 + 0.5 * (2 + 0.5 * 4), 8 + 0.5 * (16 + 0.5 * 32)])


def test_without_bounds_a_rollout_gives_rows_without_bounding_transitions():
    for mode in ("both", "controller", "environment", "none"):
        rows = rows_for(mode)
        assert len(rows["state"]) == 6 and not any(name.startswith("bound_") for name in rows)


def test_the_bound_raises_the_controller_s_target_and_lowers_the_environment_s():
    y = torch.tensor([0.5, 0.5, 0.5, 0.5])
    bound = torch.tensor([0.7, 0.3, 0.7, 0.3])
    owner = torch.tensor([CONTROLLER, CONTROLLER, ENVIRONMENT, ENVIRONMENT])
    assert tightened_targets(y, bound, owner).tolist() == pytest.approx([0.7, 0.5, 0.5, 0.3])


@pytest.mark.slow  # ~10 s; CI runs it (.ci/run)
def test_the_deep_learner_learns_a_tiny_game_to_its_optimum_with_bounds():
    assert certified_after_learning_the_tiny_game(
        exploration_repeat_mu=2.0, repeat_returns="bounds") == pytest.approx(0.6)


@pytest.mark.parametrize("mode", ["both", "controller", "environment", "bounds"])
def test_after_repeat_returns_until_returns_stop_at_repeats(mode):
    played, owner = one_play()
    config = DeepConfig(exploration_repeat_mu=2.0, consistent=False, relabel=False,
                        repeat_returns=mode, repeat_returns_until=0.5, total_steps=100)
    during, after = (rollout_transitions(played, owner, config, steps) for steps in (49, 50))
    assert during["next_state"].tolist() == rows_for(mode)["next_state"].tolist()
    none = rows_for("none")
    for name in FIELDS:  # as if nobody's returns ran through repeats (a bound: the row's own)
        assert torch.equal(after[name], none[name]), name
        if mode == "bounds":
            assert torch.equal(after[f"bound_{name}"], none[name]), name
    with pytest.raises(ValueError, match="repeat_returns_until"):
        DeepConfig(repeat_returns_until=0.0)
