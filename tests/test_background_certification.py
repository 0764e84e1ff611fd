"""Certification in another process (``train.background_certification``) gives the same history
as certification in the training process, and the same best checkpoint."""

import numpy as np
import pytest
import torch

from deepcsrl.configs import compose
from deepcsrl.experiment import ConfigError
from deepcsrl.training import train

TINY = ["+exp=robust", "agent=tabular", "agent.total_steps=100000", "agent.num_envs=256",
        "train.log_every=5", "train.eval_every=20000", "seed=3"]
COMPARED = ("env_steps", "certified_probability", "certified_grid_mean", "wrong_states",
            "worst_gap")


@pytest.mark.slow  # 13 s: two runs and a spawned process; CI runs it (.ci/run)
def test_background_gives_the_same_history_and_best_as_foreground(tmp_path):
    here = train(compose([*TINY, "train.background_certification=false"]), tmp_path / "here")
    there = train(compose([*TINY, "train.background_certification=true"]), tmp_path / "there")
    assert len(here["history"]) == len(there["history"]) == 5
    for mine, theirs in zip(here["history"], there["history"]):
        assert {k: mine[k] for k in COMPARED} == {k: theirs[k] for k in COMPARED}
    assert here["best"] == there["best"] and here["start"] == there["start"]
    # best_checkpoint.pt holds the learner as it was when its strategy was read, not later
    best_here = torch.load(tmp_path / "here" / "best_checkpoint.pt", weights_only=False)
    best_there = torch.load(tmp_path / "there" / "best_checkpoint.pt", weights_only=False)
    assert best_there["learner"]["env_steps"] == here["best"]["env_steps"]
    np.testing.assert_array_equal(best_here["learner"]["q"].numpy(),
                                  best_there["learner"]["q"].numpy())
    # the last checkpoint (written before the final evaluation) misses nothing that was pending
    last_here = torch.load(tmp_path / "here" / "checkpoint.pt", weights_only=False)
    last_there = torch.load(tmp_path / "there" / "checkpoint.pt", weights_only=False)
    assert len(last_there["history"]) == len(last_here["history"]) == len(there["history"]) - 1


def test_bad_choice_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="train.background_certification='sometimes'"):
        train(compose([*TINY, "train.background_certification=sometimes"]), tmp_path)
