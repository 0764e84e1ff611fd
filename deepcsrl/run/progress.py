"""What a run shows while it learns (or solves): a progress bar on a terminal, plain log lines
otherwise.

On a terminal (stderr is a TTY) a tqdm bar counts env steps towards ``total_steps`` with SPS, ETA,
ε and the latest and best certified probability at the start. Anywhere else (a log file, a SLURM
job, a joblib worker) one log line every ``every_s`` seconds says the same, so log files stay
readable instead of holding one long ``\\r`` line.
"""

from __future__ import annotations

import logging
import sys
import time

log = logging.getLogger("deepcsrl.progress")


class Progress:
    """``update(env_steps, **shown)`` after every logged iteration; ``close()`` at the end."""

    def __init__(self, total_steps: int, initial_steps: int = 0, every_s: float = 30.0,
                 terminal: bool | None = None, unit: str = "env steps") -> None:
        self.total_steps, self.every_s, self.unit = int(total_steps), float(every_s), unit
        self.terminal = sys.stderr.isatty() if terminal is None else terminal
        self._last_line = -float("inf")
        self._bar = None
        if self.terminal:
            from tqdm import tqdm

            self._bar = tqdm(total=self.total_steps, initial=initial_steps, unit=f" {unit}",
                             unit_scale=True, dynamic_ncols=True, smoothing=0.1,
                             file=sys.stderr)
        self._steps = initial_steps

    def update(self, env_steps: int, **shown: float) -> None:
        """Advance to ``env_steps``; ``shown`` (e.g. ``epsilon=0.1, certified=0.2``) is printed
        beside the count."""
        text = "  ".join(f"{name}={_short(value)}" for name, value in shown.items())
        if self._bar is not None:
            self._bar.update(env_steps - self._steps)
            self._bar.set_postfix_str(text, refresh=False)
        elif time.monotonic() - self._last_line >= self.every_s or env_steps >= self.total_steps:
            self._last_line = time.monotonic()
            log.info("%s / %s %s (%.0f%%)  %s", f"{env_steps:,}", f"{self.total_steps:,}",
                     self.unit, 100.0 * env_steps / max(self.total_steps, 1), text)
        self._steps = env_steps

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _short(value) -> str:
    if isinstance(value, float):
        return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.4f}"
    return str(value)
