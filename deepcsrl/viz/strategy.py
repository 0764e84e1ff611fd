"""The paper's Fig. 4 style: a grid with the value as a heat-map and the strategy as arrows, one
panel per (DRA state, copy) the strategy can reach from the start."""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")  # files only; no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from deepcsrl.exact.certify import fix_strategy  # noqa: E402
from deepcsrl.exact.mdp import MDP, reachable_from  # noqa: E402
from deepcsrl.games.game import CONTROLLER  # noqa: E402
from deepcsrl.games.grid import ABSORBING, OBSTACLE, STEP, GridGame  # noqa: E402
from deepcsrl.product import ProductGame  # noqa: E402

MAX_PANELS = 12


def reachable_memory(product: ProductGame, strategy: np.ndarray) -> list[tuple[int, int]]:
    """(DRA state, copy) pairs of controller states reachable from the start under the strategy
    (against every environment behaviour), in order."""
    controller = product.owner == CONTROLLER
    mask = fix_strategy(product, strategy, CONTROLLER)
    start = np.zeros(product.num_states, dtype=bool)
    start[product.start] = True
    reached = reachable_from(MDP(product.successors, product.probabilities, mask), start)
    reached &= controller & ~product.is_dummy
    pairs = {(int(q), int(c)) for q, c in zip(product.dra_state[reached], product.copy[reached])}
    return sorted(pairs)


def plot_grid_strategy(
    grid: GridGame,
    product: ProductGame,
    strategy: np.ndarray,
    values: np.ndarray,
    path: str | os.PathLike,
    title: str = "",
    adversary_cell=None,
) -> list[tuple[int, int]]:
    """Draw the strategy and values on the grid; returns the (DRA state, copy) panels drawn.

    Args:
        strategy: ``int [P]`` controller actions; values: ``float [P]`` (e.g. certified
            probabilities). adversary_cell: where the adversary stands in every panel (adversary
            game; default its start cell).
    """
    if grid.dynamics == "adversary" and adversary_cell is None:
        adversary_cell = tuple(grid.adversary_cell[grid.game.start])
    panels = reachable_memory(product, strategy)[:MAX_PANELS]
    columns = min(len(panels), 4)
    rows = -(-len(panels) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(3.4 * columns, 3.4 * rows + 0.4),
                                squeeze=False)
    cmap = plt.get_cmap("Blues")
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    for ax, (q, copy) in zip(axes.ravel(), panels):
        ax.set_title(f"DRA state {q}, copy {copy + 1}", fontsize=9)
        _draw_panel(ax, grid, product, strategy, values, q, copy, adversary_cell, cmap)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return panels


def _draw_panel(ax, grid: GridGame, product: ProductGame, strategy: np.ndarray,
                values: np.ndarray, q: int, copy: int, adversary_cell, cmap) -> None:
    """One panel: the cells' colours as one image, the strategy's moves as one set of arrows
    (at N = 20 a patch and an annotation per cell took ~4 s of ``solve.py``'s figure)."""
    gmap = grid.map
    colours = np.ones((gmap.rows, gmap.cols, 4))  # white where there is no value
    arrows = []  # (column, row, d column, d row)
    for r in range(gmap.rows):
        for c in range(gmap.cols):
            kind = gmap.kinds[r][c]
            if kind == OBSTACLE:
                colours[r, c] = (0.25, 0.25, 0.25, 1.0)
                continue
            s = grid.state((r, c), adversary_cell) if adversary_cell is not None \
                else grid.state((r, c))
            p = product.encode(s, q, copy)
            value = float(values[p]) if p >= 0 else np.nan
            if np.isfinite(value):
                colours[r, c] = cmap(0.1 + 0.8 * value)
            if kind == ABSORBING:
                ax.add_patch(plt.Circle((c, r), 0.3, fill=False, ec="0.3"))
            props = "".join(sorted(gmap.labels[r][c]))
            if props:
                ax.text(c - .42, r + .42, props, fontsize=6, va="bottom", ha="left")
            if np.isfinite(value) and gmap.rows <= 10:
                ax.text(c + .45, r - .45, f"{value:.2f}", fontsize=5, va="top", ha="right",
                        color="white" if value > 0.6 else "black")
            if p < 0:
                continue
            name = product.action_name(p, int(strategy[p]))
            if name in STEP:
                dr, dc = STEP[name]
                arrows.append((c - 0.2 * dc, r - 0.2 * dr, 0.52 * dc, 0.52 * dr))
            else:
                ax.text(c, r, name.replace("eps_", "ε"), fontsize=7, ha="center",
                        va="center", color="darkorange")
    ax.imshow(colours, extent=(-0.5, gmap.cols - 0.5, gmap.rows - 0.5, -0.5),
              interpolation="nearest", zorder=0)
    # cell borders
    ax.set_xticks(np.arange(gmap.cols + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(gmap.rows + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="0.7", linewidth=1.0)
    ax.tick_params(which="minor", length=0)
    if arrows:
        x, y, u, v = np.array(arrows).T
        ax.quiver(x, y, u, v, angles="xy", scale_units="xy", scale=1, color="darkorange",
                  width=0.006, headwidth=4, headlength=4, headaxislength=3.5, zorder=2)
    if adversary_cell is not None:
        ax.plot(adversary_cell[1], adversary_cell[0], "x", color="red", ms=10, mew=2)
    ax.set_xlim(-0.5, gmap.cols - 0.5)
    ax.set_ylim(gmap.rows - 0.5, -0.5)
    ax.set_aspect("equal")
    ax.set_xticks(range(gmap.cols))
    ax.set_yticks(range(gmap.rows))
    ax.tick_params(length=0, labelsize=7)
