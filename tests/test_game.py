"""Stochastic games as arrays: construction and validation errors that name state and action."""

import numpy as np
import pytest

from deepcsrl.games import CONTROLLER, ENVIRONMENT, GameError, StochasticGame, game_from_transitions


def tiny(**changes):
    description = dict(
        aps=["p"],
        owner=[CONTROLLER, ENVIRONMENT],
        transitions={(0, 0): {1: 1.0}, (0, 1): {0: 0.5, 1: 0.5}, (1, 0): {0: 1.0}},
        labels=[["p"], []],
        action_names=["left", "right"],
    )
    description.update(changes)
    return game_from_transitions(**description)


def test_builds_padded_arrays():
    game = tiny()
    assert game.num_states == 2 and game.num_actions == 2 and game.max_branching == 2
    np.testing.assert_array_equal(game.action_mask, [[True, True], [True, False]])
    assert game.probabilities[0, 1].tolist() == [0.5, 0.5]
    assert game.labels.tolist() == [1, 0]
    assert game.label_set(0) == {"p"}
    assert game.action_name(0, 1) == "right"


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"transitions": {(0, 0): {1: 0.7}, (1, 0): {0: 1.0}}},
         "state 0, action left: probabilities sum to 0.7"),
        ({"transitions": {(0, 0): {1: 1.5, 0: -0.5}, (1, 0): {0: 1.0}}},
         "state 0, action left: negative"),
        ({"transitions": {(0, 0): {1: 1.0}}}, "state 1 has no action"),
        ({"transitions": {(0, 0): {5: 1.0}, (1, 0): {0: 1.0}}},
         "state 0, action left: successor outside"),
        ({"labels": [["p", "zz"], []]}, "state 0: unknown proposition 'zz'"),
        ({"owner": [CONTROLLER, 7]}, "state 1: owner must be"),
        ({"start": 3}, "start state 3"),
    ],
)
def test_invalid_games_name_the_problem(changes, message):
    with pytest.raises(GameError, match=message):
        tiny(**changes)


def test_arrays_are_read_only():
    game = tiny()
    with pytest.raises(ValueError):
        game.probabilities[0, 0, 0] = 0.3


def test_shape_errors():
    with pytest.raises(GameError, match="successors must have shape"):
        StochasticGame(("p",), np.zeros(2), np.ones((2, 1), bool), np.zeros((2, 2, 1)),
                       np.ones((2, 1, 1)), np.zeros(2))
