"""Progress: a tqdm bar on a terminal, periodic log lines elsewhere (readable log files)."""

import io
import logging

import pytest

from deepcsrl.run.progress import Progress


def test_without_a_terminal_it_logs_at_most_every_interval_and_at_the_end(caplog):
    caplog.set_level(logging.INFO, logger="deepcsrl.progress")
    progress = Progress(total_steps=1000, every_s=3600, terminal=False)
    for step in range(100, 1001, 100):
        progress.update(step, SPS=12345.6, certified=0.25)
    progress.close()
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 2  # the first update, then the last step; nothing in between
    assert lines[0].startswith("100 / 1,000 env steps (10%)")
    assert lines[1].startswith("1,000 / 1,000 env steps (100%)")
    assert "SPS=12,346" in lines[1] and "certified=0.2500" in lines[1]
    assert "\r" not in "".join(lines)


def test_on_a_terminal_it_draws_a_bar(monkeypatch):
    pytest.importorskip("tqdm")
    stream = io.StringIO()
    monkeypatch.setattr("sys.stderr", stream)
    progress = Progress(total_steps=1000, initial_steps=200, terminal=True)
    progress.update(600, epsilon=0.1)
    progress.close()
    text = stream.getvalue()
    assert "600/1.00k" in text and "epsilon=0.1000" in text
