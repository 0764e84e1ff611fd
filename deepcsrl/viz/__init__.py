"""Pictures of strategies, values and learning curves (computes no results)."""

from deepcsrl.viz.curves import plot_run_curve, plot_sweep_curves
from deepcsrl.viz.strategy import plot_grid_strategy

__all__ = ["plot_grid_strategy", "plot_run_curve", "plot_sweep_curves"]
