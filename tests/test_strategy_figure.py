"""The strategy figure: one panel per (DRA state, copy) the strategy reaches, written to a PNG."""

import matplotlib.image
import numpy as np
from case_studies import PHI1

from deepcsrl.exact import certified_probability, solve_discounted
from deepcsrl.games import load_map, robust_game
from deepcsrl.logic import translate
from deepcsrl.product import build_product
from deepcsrl.viz import plot_grid_strategy
from deepcsrl.viz.strategy import reachable_memory


def test_the_optimal_robust_strategy_is_drawn_panel_by_panel(tmp_path):
    grid = robust_game(load_map("robust"))
    product = build_product(grid.game, translate(PHI1))
    strategy = solve_discounted(product).strategy
    values = certified_probability(product, strategy)
    path = tmp_path / "strategy.png"
    panels = plot_grid_strategy(grid, product, strategy, values, path, title="robust")
    assert panels == reachable_memory(product, strategy) and len(panels) == 4
    image = matplotlib.image.imread(path)
    assert image.shape[1] > 3 * image.shape[0]  # four panels side by side
    rgb = image[..., :3]
    obstacle = (np.abs(rgb - 0.25) < 0.02).all(axis=-1)  # the obstacle's cell, 0.25 grey
    orange = (np.abs(rgb - (1.0, 0.55, 0.0)) < 0.05).all(axis=-1)  # the moves' arrows
    assert obstacle.sum() > 1000 and orange.sum() > 100
