"""Labeled turn-based stochastic games as arrays, grid worlds and the paper's case studies
(knows nothing about automata)."""

from deepcsrl.games.game import (
    CONTROLLER,
    ENVIRONMENT,
    GameError,
    StochasticGame,
    game_from_transitions,
)
from deepcsrl.games.grid import (
    GridGame,
    GridMap,
    adversary_family_map,
    adversary_game,
    load_map,
    parse_map,
    robust_game,
)

__all__ = [
    "CONTROLLER",
    "ENVIRONMENT",
    "GameError",
    "GridGame",
    "GridMap",
    "StochasticGame",
    "adversary_family_map",
    "adversary_game",
    "game_from_transitions",
    "load_map",
    "parse_map",
    "robust_game",
]
