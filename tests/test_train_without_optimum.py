"""``train.optimum=skip``: a run that never solves for the optimum still certifies every strategy
and says the optimum is unknown."""

import json
import logging

import pytest

import deepcsrl.run.config as run_config
from deepcsrl.configs import compose
from deepcsrl.experiment import ConfigError
from deepcsrl.training import train

TINY = ["+exp=robust", "agent=tabular", "agent.total_steps=60000", "agent.num_envs=256",
        "train.log_every=10", "train.eval_every=50000", "seed=3", "train.final_check=false"]


def test_skip_trains_and_certifies_without_the_optimum(tmp_path, monkeypatch, caplog):
    def no_solving(cfg, setup):
        raise AssertionError("train.optimum=skip must not solve for the optimum")

    monkeypatch.setattr(run_config, "optimum", no_solving)
    with caplog.at_level(logging.INFO):
        result = train(compose([*TINY, "train.optimum=skip"]), tmp_path)
    assert "optimum unknown" in caplog.text
    written = json.loads((tmp_path / "train_result.json").read_text())
    assert written["start"]["optimum_lower"] is None and written["start"]["optimum_upper"] is None
    assert written["configured_discounts_optimal"] is None
    assert written["grid"]["optimum_lower"] is None and written["grid"]["optimum_mean"] is None
    assert 0.0 <= written["start"]["certified_probability"] <= 1.0
    assert len(result["history"]) == 2
    assert all(h["wrong_states"] is None for h in written["history"])  # nothing to diagnose with
    assert (tmp_path / "curve.png").stat().st_size > 0
    assert (tmp_path / "strategy.png").stat().st_size > 0


def test_same_certified_values_with_and_without_the_optimum(tmp_path):
    solved = train(compose(TINY), tmp_path / "solved")
    skipped = train(compose([*TINY, "train.optimum=skip"]), tmp_path / "skipped")
    assert [h["certified_probability"] for h in solved["history"]] == \
           [h["certified_probability"] for h in skipped["history"]]
    assert solved["start"]["optimum_lower"] == 1.0


def test_unknown_optimum_choice_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="train.optimum='maybe' is not one of"):
        train(compose([*TINY, "train.optimum=maybe"]), tmp_path)
