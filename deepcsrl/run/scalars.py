"""TensorBoard scalars, images and hyper-parameters of a run (tags namespaced ``losses/``,
``charts/``, ``eval/``), and the env steps per second between logged iterations."""

from __future__ import annotations

import math
import time
from pathlib import Path

from deepcsrl.run.evaluation import Evaluation


class ScalarLogger:
    """One ``SummaryWriter`` under ``out_dir / "tensorboard"``."""

    def __init__(self, out_dir: Path, env_steps: int) -> None:
        from torch.utils.tensorboard import SummaryWriter

        self.writer = SummaryWriter(str(out_dir / "tensorboard"))
        self._time, self._steps = time.perf_counter(), env_steps

    def iteration(self, step: int, stats: dict, q_start: float) -> float:
        """Log a training iteration's statistics; returns the env steps per second since the
        previous one."""
        now = time.perf_counter()
        sps = (step - self._steps) / max(now - self._time, 1e-9)
        self._time, self._steps = now, step
        self.writer.add_scalar("losses/td_loss", stats["td_loss"], step)
        self.writer.add_scalar("charts/epsilon", stats["epsilon"], step)
        for name in ("alpha", "learning_rate", "action_gap", "horizon_shortening",
                     "gradient_steps"):
            if name in stats:
                self.writer.add_scalar(f"charts/{name}", stats[name], step)
        self.writer.add_scalar("charts/SPS", sps, step)
        self.writer.add_scalar("charts/q_start", q_start, step)
        return sps

    def evaluation(self, result: Evaluation, best_probability: float) -> None:
        step = result.env_steps
        self.writer.add_scalar("eval/seconds", result.seconds, step)
        self.writer.add_scalar("eval/certified_probability", result.start, step)
        self.writer.add_scalar("eval/certified_grid_mean", result.grid_mean, step)
        if result.wrong_states is not None:  # diagnosed against the exact optimum
            self.writer.add_scalar("eval/wrong_states", result.wrong_states, step)
            self.writer.add_scalar("eval/worst_gap", result.worst_gap, step)
        if result.grid_wrong_states is not None:
            self.writer.add_scalar("eval/grid_wrong_states", result.grid_wrong_states, step)
        if math.isfinite(result.value_ratio):
            self.writer.add_scalar("eval/value_ratio", result.value_ratio, step)
        for tau, value in result.mixed.items():
            self.writer.add_scalar(f"eval/mixed_certified_probability/tolerance_{tau}", value,
                                   step)
        self.writer.add_scalar("eval/best_certified_probability", best_probability, step)

    def image(self, tag: str, path: Path, step: int) -> None:
        """A PNG file as an image (the strategy figure)."""
        import matplotlib.image

        self.writer.add_image(tag, matplotlib.image.imread(path)[..., :3], step,
                              dataformats="HWC")

    def hparams(self, hparams: dict, final: dict) -> None:
        self.writer.add_hparams(hparams, final, run_name=".")

    def close(self) -> None:
        self.writer.close()
