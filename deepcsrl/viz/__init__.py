"""Pictures of strategies and values (computes no results)."""

from deepcsrl.viz.strategy import plot_grid_strategy

__all__ = ["plot_grid_strategy"]
