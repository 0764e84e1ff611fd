"""A checkpoint does not wait for the certification in flight: it carries its snapshot, and a run
resumed from it certifies that snapshot first, so its history equals an uninterrupted run's."""

from collections import deque

import numpy as np
import pytest
import torch

import deepcsrl.training as training
from deepcsrl.configs import compose
from deepcsrl.training import train

TINY = ["+exp=robust", "agent=tabular", "agent.total_steps=100000", "agent.num_envs=256",
        "train.log_every=5", "train.eval_every=20000", "train.checkpoint_every_s=1e-9", "seed=3",
        "train.background_certification=true", "train.final_check=false"]
COMPARED = ("env_steps", "certified_probability", "certified_grid_mean", "wrong_states")
LATE = 3
"""Callbacks a certification stays in flight."""


class LateCertifier:
    """Stands in for :class:`BackgroundCertifier` in this process: each certification comes back
    ``LATE`` callbacks after its submission, so checkpoints are written while it is in flight."""

    def __init__(self, evaluator) -> None:
        self.evaluator = evaluator
        self.pending = deque()  # [snapshot, keep, callbacks left]

    def submit(self, snapshot, keep=None):
        self.pending.append([snapshot, keep, LATE])
        return self.finished()

    def finished(self, wait: bool = False):
        for entry in self.pending:
            entry[2] -= 1
        done = []
        while self.pending and (wait or self.pending[0][2] <= 0):
            snapshot, keep, _ = self.pending.popleft()
            done.append((self.evaluator.certify(snapshot), keep))
        return done

    def in_flight(self):
        return [(snapshot, keep) for snapshot, keep, _ in self.pending]

    def close(self) -> None:
        pass


@pytest.mark.slow  # ~22 s; CI runs it (.ci/run)
def test_a_checkpoint_carries_what_is_in_flight_and_a_resume_certifies_it(tmp_path, monkeypatch):
    monkeypatch.setattr(training, "BackgroundCertifier", LateCertifier)
    written = training.write_checkpoint
    kept = tmp_path / "with_pending.pt"

    def write_and_keep_one_with_pending(path, state, extra):
        written(path, state, extra)
        # one written while learning had gone on past the snapshot still in flight
        if (path.name == "checkpoint.pt" and extra["pending"] and not kept.exists()
                and extra["pending"][0][0].env_steps < state["learner"]["env_steps"]):
            kept.write_bytes(path.read_bytes())

    monkeypatch.setattr(training, "write_checkpoint", write_and_keep_one_with_pending)
    whole = train(compose(TINY), tmp_path / "whole")
    assert len(whole["history"]) == 5

    saved = torch.load(kept, weights_only=False)
    (snapshot, keep), = saved["pending"]
    # the evaluation in flight is not in the checkpoint's history, and it was read before it
    assert snapshot.env_steps not in [entry["env_steps"] for entry in saved["history"]]
    assert snapshot.env_steps < saved["learner"]["env_steps"]
    assert keep["learner"]["env_steps"] == snapshot.env_steps

    resumed_dir = tmp_path / "resumed"
    resumed_dir.mkdir()
    (resumed_dir / "checkpoint.pt").write_bytes(kept.read_bytes())
    resumed = train(compose([*TINY, "train.resume=true"]), resumed_dir)
    assert [{k: e[k] for k in COMPARED} for e in resumed["history"]] == \
        [{k: e[k] for k in COMPARED} for e in whole["history"]]
    assert resumed["best"] == whole["best"]
    np.testing.assert_array_equal(
        torch.load(resumed_dir / "checkpoint.pt", weights_only=False)["learner"]["q"].numpy(),
        torch.load(tmp_path / "whole" / "checkpoint.pt", weights_only=False)["learner"]["q"])
