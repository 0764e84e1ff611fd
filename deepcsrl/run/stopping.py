"""When a run stops early: a signal (Ctrl-C, SIGTERM) or values that diverged."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

import numpy as np

log = logging.getLogger("deepcsrl.training")


class StopRequest:
    """Ctrl-C (SIGINT) and SIGTERM set a flag instead of raising in the middle of an update; the
    learner stops at the end of its current iteration, so the checkpoint then written continues
    bit for bit. ``signal`` is the number of the first signal received (None if none)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __bool__(self) -> bool:
        return self.signal is not None

    @contextlib.contextmanager
    def installed(self):
        """Catch the signals while the block runs (main thread only; elsewhere nothing)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return

        def request(signum, frame):
            if self.signal is not None:  # a second Ctrl-C: stop now
                raise KeyboardInterrupt
            self.signal = signum
            log.warning("signal %d: stopping at the end of this iteration (again to abort)",
                        signum)

        previous = {sig: signal.signal(sig, request) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


def divergence(step: int, td_loss: float, q_start: float, learning: bool) -> str | None:
    """Why a run must stop at ``step`` because its numbers are no longer finite, or None.
    ``learning``: whether updates have begun (deep's loss is nan until they do)."""
    if (learning and not np.isfinite(td_loss)) or not np.isfinite(q_start):
        return (f"the values diverged by {step:,} env steps (td_loss={td_loss}, Q at the "
                f"start={q_start}): the step size (alpha or learning_rate) is likely too large")
    return None


class StopRule:
    """Everything that ends a run before ``total_steps``: a signal (``signal``), values that
    diverged (``diverged``, a message), or ``train.stop_after_steps``."""

    def __init__(self, stop_after_steps: int | None = None) -> None:
        self.request = StopRequest()
        self.stop_after_steps = stop_after_steps
        self.diverged: str | None = None

    @property
    def signal(self) -> int | None:
        return self.request.signal

    def installed(self):
        return self.request.installed()

    def signalled(self) -> bool:
        """Checked by the learner after every iteration."""
        return bool(self.request)

    def diverges(self, step: int, td_loss: float, q_start: float, learning: bool) -> bool:
        """Checked at every logged iteration; True (and ``diverged`` says why) once the values
        are no longer finite."""
        self.diverged = divergence(step, td_loss, q_start, learning)
        return self.diverged is not None

    def within_budget(self, step: int) -> bool:
        """False once ``stop_after_steps`` env steps are spent."""
        return self.stop_after_steps is None or step < int(self.stop_after_steps)
