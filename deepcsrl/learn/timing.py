"""Wall time per phase of a training iteration (act, n-step, relabel, store, sample, targets,
update), for benchmarks and for users who want to see where a run's time goes."""

from __future__ import annotations

import contextlib
import time
from collections import defaultdict

import torch


class PhaseTimer:
    """``with timer("act"): ...`` adds the block's wall time to ``timer.seconds["act"]``.

    On a GPU each block ends with a synchronisation, so the figures are real but the run is
    slower than without the timer; on the CPU it costs nothing measurable.
    """

    def __init__(self, device: torch.device | str = "cpu") -> None:
        self.device = torch.device(device)
        self.seconds: dict[str, float] = defaultdict(float)

    @contextlib.contextmanager
    def __call__(self, phase: str):
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        started = time.perf_counter()
        try:
            yield
        finally:
            if self.device.type == "cuda":
                torch.cuda.synchronize(self.device)
            self.seconds[phase] += time.perf_counter() - started

    def shares(self) -> dict[str, float]:
        """Each phase's fraction of the timed total."""
        total = sum(self.seconds.values()) or 1.0
        return {phase: seconds / total for phase, seconds in self.seconds.items()}


def untimed(phase: str):
    """The timer of a run that times nothing."""
    return contextlib.nullcontext()
