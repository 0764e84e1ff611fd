"""A run's pictures: ``strategy.png`` (the latest evaluated strategy on the grid) and
``curve.png`` (certified probabilities at every evaluation so far)."""

from __future__ import annotations

from pathlib import Path

from deepcsrl.experiment import Setup
from deepcsrl.product import ProductGame
from deepcsrl.run.evaluation import Evaluation, Evaluator


class RunFigures:
    def __init__(self, out_dir: Path, setup: Setup, product: ProductGame, evaluator: Evaluator,
                 label: str) -> None:
        self.setup, self.product, self.evaluator, self.label = setup, product, evaluator, label
        self.strategy_path, self.curve_path = out_dir / "strategy.png", out_dir / "curve.png"

    def strategy(self, result: Evaluation) -> Path:
        """``strategy.png`` of an evaluation (a mixed strategy drawn by its most likely
        action)."""
        from deepcsrl.viz import plot_grid_strategy

        shown = result.strategy
        shown = shown.argmax(axis=1) if shown.ndim == 2 else shown
        plot_grid_strategy(self.setup.grid, self.product, shown, result.certified,
                           self.strategy_path,
                           title=f"{self.label} after {result.env_steps:,} steps: certified "
                                 f"{result.start:.4f} (optimum {self.evaluator.optimum:.4f})"
                                 if self.evaluator.bounds is not None else
                                 f"{self.label} after {result.env_steps:,} steps: certified "
                                 f"{result.start:.4f} (optimum not solved)")
        return self.strategy_path

    def curve(self, history: list[dict], title: str) -> None:
        from deepcsrl.viz import plot_run_curve

        plot_run_curve(history, self.evaluator.optimum, self.evaluator.optimum_grid_mean,
                       self.curve_path, title=title)
