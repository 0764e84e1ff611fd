"""The dynamics of the paper's two case studies, checked transition by transition."""

import numpy as np
import pytest

from deepcsrl.games import CONTROLLER, ENVIRONMENT, GameError, adversary_game, load_map, robust_game


def distribution(grid_game, state, action):
    game = grid_game.game
    out = {}
    for target, p in zip(game.successors[state, action], game.probabilities[state, action]):
        if p > 0:
            cell = tuple(grid_game.robot_cell[target])
            if grid_game.dynamics == "adversary":
                cell = (cell, tuple(grid_game.adversary_cell[target]))
            out[cell] = out.get(cell, 0) + p
    return out


@pytest.fixture(scope="module")
def robust():
    return robust_game(load_map("robust"))


@pytest.fixture(scope="module")
def adversary():
    return adversary_game(load_map("adversary"))


def env_state_after(grid_game, cell, direction):
    game = grid_game.game
    s, a = grid_game.state(cell), "NSEW".index(direction)
    (target,) = game.successors[s, a][game.probabilities[s, a] > 0]
    assert game.owner[target] == ENVIRONMENT
    return int(target)


def test_robust_perturbations(robust):
    s = env_state_after(robust, (2, 2), "N")
    assert robust.game.label_set(s) == {"e"}  # labeled like the cell
    none, both, right, left = (distribution(robust, s, a) for a in range(4))
    assert none == {(1, 2): 1.0}
    assert both == pytest.approx({(1, 2): 0.8, (2, 3): 0.1, (2, 1): 0.1})
    assert right == pytest.approx({(1, 2): 0.9, (2, 3): 0.1})
    assert left == pytest.approx({(1, 2): 0.9, (2, 1): 0.1})


def test_robust_blocked_moves_stay(robust):
    # from (1,2) moving N is blocked by the obstacle at (0,2); Right of N is E
    s = env_state_after(robust, (1, 2), "N")
    assert distribution(robust, s, 2) == pytest.approx({(1, 2): 0.9, (1, 3): 0.1})
    # from (0,0) moving W: off the grid; Left of W is S
    s = env_state_after(robust, (0, 0), "W")
    assert distribution(robust, s, 3) == pytest.approx({(0, 0): 0.9, (1, 0): 0.1})


def test_robust_start_and_names(robust):
    game = robust.game
    assert game.owner[game.start] == CONTROLLER and tuple(robust.robot_cell[game.start]) == (0, 0)
    assert game.action_names == ("N", "S", "E", "W")
    assert game.environment_action_names == ("None", "Both", "Right", "Left")
    with pytest.raises(GameError, match="obstacle"):
        robust.state((0, 2))


def test_adversary_moves_and_turns(adversary):
    game = adversary.game
    s = adversary.state((3, 2), (4, 4))
    assert game.owner[s] == CONTROLLER
    moved = distribution(adversary, s, "NSEW".index("N"))
    # robot from (3,2) N: (2,2) is an obstacle, so the intended move stays; sides E/W 0.1 each
    assert moved == pytest.approx({((3, 2), (4, 4)): 0.8, ((3, 3), (4, 4)): 0.1,
                                   ((3, 1), (4, 4)): 0.1})
    after = game.successors[s, 0][0]
    assert game.owner[after] == ENVIRONMENT
    adversary_moves = distribution(adversary, int(after), "NSEW".index("W"))
    # adversary from (4,4) W: N is (3,4), S is off the grid
    assert adversary_moves == pytest.approx({((3, 2), (4, 3)): 0.8, ((3, 2), (3, 4)): 0.1,
                                             ((3, 2), (4, 4)): 0.1})


def test_adversary_traps_absorb_both_agents(adversary):
    s = adversary.state((1, 0), (1, 2))  # both in traps
    for a in range(4):
        assert distribution(adversary, s, a) == {((1, 0), (1, 2)): 1.0}


def test_adversary_labels(adversary):
    game = adversary.game
    assert game.aps == ("a", "b", "c", "d", "e")
    assert game.label_set(adversary.state((0, 0), (4, 4))) == {"b", "d"}
    assert game.label_set(adversary.state((3, 4), (3, 4))) == {"a", "c", "e"}
    # also right after the robot's half of the turn
    caught_env = np.flatnonzero((adversary.robot_cell == adversary.adversary_cell).all(1)
                                & (game.owner == ENVIRONMENT))
    assert all("a" in game.label_set(s) for s in caught_env)
    start = game.start
    assert tuple(adversary.robot_cell[start]) == (0, 3)
    assert tuple(adversary.adversary_cell[start]) == (4, 1)
