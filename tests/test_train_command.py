"""scripts/train.py end to end with tiny budgets: files written, exact optimum reported, resume."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
TINY = ["+exp=robust", "agent=tabular", "agent.total_steps=120000", "agent.num_envs=256",
        "train.log_every=10", "train.eval_every=50000", "seed=3", "train.final_check=false"]
"""A finished tabular run in ~8 s. Without the final strategy's simulated check (~3 s a run,
tests/test_final_check.py), which the results test below runs as the default does."""
TINY_DEEP = ["+exp=adversary", "agent.total_steps=40000", "agent.num_envs=64", "agent.n_step=4",
             "agent.hidden=32", "agent.batch_size=256", "agent.learning_starts=2000",
             "agent.buffer_size=50000", "agent.gradient_steps=8", "train.log_every=5",
             "train.eval_every=15000", "seed=3"]


def train(run_dir, *overrides):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), *overrides,
         f"hydra.run.dir={run_dir}"],
        capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_writes_results_checkpoints_and_tensorboard(tmp_path):
    result = train(tmp_path, *TINY, "train.report_tolerances=[0.001]", "train.final_check=true")
    assert result.returncode == 0, result.stderr
    data = json.loads((tmp_path / "train_result.json").read_text())
    assert data["agent"] == "tabular" and data["env_steps"] >= 120000 and data["finished"]
    check = data["strategy"]["final_check"]  # simulated from the start, 2 x 1000 steps a play
    assert check["plays"] == 1024 and check["burn_in"] == check["window"] == 1000
    assert check["seconds"] > 0
    assert 0.0 <= check["accepting"]["0.0"] <= 1.0
    assert check["value_at_start"] == pytest.approx(data["start"]["q_value"])
    assert data["strategy"]["tolerance"] == check["tolerance"]
    assert data["start"]["optimum_lower"] == pytest.approx(1.0)  # robust: optimum 1
    assert data["start"]["optimum_upper"] == pytest.approx(1.0)
    assert 0.0 <= data["start"]["certified_probability"] <= 1.0
    assert len(data["grid"]["certified_probability"]) == 5
    assert data["best"]["env_steps"] > 0 and len(data["history"]) >= 2
    assert (tmp_path / "strategy.png").stat().st_size > 10_000
    assert (tmp_path / "curve.png").stat().st_size > 10_000
    # not a terminal: progress as log lines, and one line per evaluation
    log_text = (tmp_path / "train.log").read_text()
    assert "env steps (" in log_text
    assert "1 / 2 discount settings (50%)" in log_text  # the exact solve's progress (robust)
    assert log_text.count("evaluation at") == len(data["history"])
    for name in ("checkpoint.pt", "best_checkpoint.pt"):
        assert torch.load(tmp_path / name, weights_only=False)["learner"]["q"].shape[0] > 0
    events = list((tmp_path / "tensorboard").glob("events.out.tfevents.*"))
    assert events
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags, images = set(), 0
    for event in events:
        accumulator = EventAccumulator(str(event), size_guidance={"images": 0})
        accumulator.Reload()
        tags |= set(accumulator.Tags()["scalars"])
        if "eval/strategy" in accumulator.Tags()["images"]:
            images += len(accumulator.Images("eval/strategy"))
    assert {"losses/td_loss", "charts/epsilon", "charts/SPS", "charts/q_start",
            "eval/certified_probability", "eval/wrong_states", "eval/worst_gap",
            "eval/grid_wrong_states", "eval/value_ratio",
            "eval/seconds", "eval/mixed_certified_probability/tolerance_0.001"} <= tags
    assert all(0 <= h["mixed_certified_probability"]["0.001"] <= 1 for h in data["history"])
    assert all(np.isfinite(h["value_ratio"]) for h in data["history"])
    assert images == len(data["history"])  # every evaluation, the final one included


@pytest.mark.slow  # 16 s: three runs; CI runs it (.ci/run)
def test_resume_gives_the_same_q_table_as_an_uninterrupted_run(tmp_path):
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    assert train(whole, *TINY).returncode == 0
    first = train(parts, *TINY, "train.stop_after_steps=50000")
    assert first.returncode == 0, first.stderr
    stopped = torch.load(parts / "checkpoint.pt", weights_only=False)["learner"]
    assert 50000 <= stopped["env_steps"] < 120000
    second = train(parts, *TINY, "train.resume=true")
    assert second.returncode == 0, second.stderr
    a = torch.load(whole / "checkpoint.pt", weights_only=False)["learner"]
    b = torch.load(parts / "checkpoint.pt", weights_only=False)["learner"]
    assert a["env_steps"] == b["env_steps"]
    assert torch.equal(a["q"], b["q"])


@pytest.mark.slow  # ~25 s: a deep run; CI runs it (.ci/run)
def test_deep_is_the_default_agent_and_writes_its_files(tmp_path):
    result = train(tmp_path, *TINY_DEEP)
    assert result.returncode == 0, result.stderr
    data = json.loads((tmp_path / "train_result.json").read_text())
    assert data["agent"] == "deep" and data["finished"]
    assert data["start"]["optimum_lower"] == pytest.approx(0.2)  # adversary: optimum 0.2
    assert data["configured_discounts_optimal"]["at_start"]
    assert len(data["grid"]["certified_probability"]) == 5 and len(data["history"]) >= 2
    saved = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    assert saved["agent"] == "deep" and saved["learner"]["gradient_steps"] > 0
    assert (tmp_path / "best_checkpoint.pt").exists() and (tmp_path / "strategy.png").exists()


@pytest.mark.slow  # 30 s: four deep runs; CI runs it (.ci/run)
def test_deep_resume_gives_the_same_network_as_an_uninterrupted_run(tmp_path):
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    grid = "agent.encoding=grid"  # the factored encoding, exercised end to end here
    assert train(whole, *TINY_DEEP, grid).returncode == 0
    first = train(parts, *TINY_DEEP, grid, "train.stop_after_steps=20000")
    assert first.returncode == 0, first.stderr
    second = train(parts, *TINY_DEEP, grid, "train.resume=true")
    assert second.returncode == 0, second.stderr
    a = torch.load(whole / "checkpoint.pt", weights_only=False)["learner"]
    b = torch.load(parts / "checkpoint.pt", weights_only=False)["learner"]
    assert a["env_steps"] == b["env_steps"] and a["gradient_steps"] == b["gradient_steps"]
    for name, tensor in a["network"].items():
        assert torch.equal(tensor, b["network"][name]), name
    # a replay mode whose columns the saved buffer lacks: refused by name, no traceback
    refused = train(parts, *TINY_DEEP, grid, "train.resume=true", "agent.repeat_returns=bounds")
    assert refused.returncode == 2 and "Traceback" not in refused.stderr, refused.stderr
    assert "checkpoint.pt" in refused.stderr and "repeat_returns" in refused.stderr


@pytest.mark.slow  # ~12 s; CI runs it (.ci/run)
def test_an_interrupted_run_still_writes_its_checkpoint_and_results(tmp_path):
    run_dir, log = tmp_path / "run", tmp_path / "output.txt"
    with log.open("w") as output:  # a file, not a pipe: nobody reads while it runs
        process = subprocess.Popen(
            [sys.executable, str(ROOT / "scripts" / "train.py"), *TINY,
             "agent.total_steps=10000000000", f"hydra.run.dir={run_dir}"],
            stdout=output, stderr=subprocess.STDOUT, cwd=ROOT)
        deadline = time.monotonic() + 120
        while not (run_dir / "best_checkpoint.pt").exists():  # learning has begun
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=120)
    assert process.returncode == 128 + signal.SIGTERM, log.read_text()[-2000:]
    assert "interrupted at" in log.read_text()
    data = json.loads((run_dir / "train_result.json").read_text())
    assert data["interrupted"] and not data["finished"]
    assert 0 < data["env_steps"] < 10000000000
    saved = torch.load(run_dir / "checkpoint.pt", weights_only=False)
    assert saved["learner"]["env_steps"] == data["env_steps"]


def test_bad_resumes_fail_clearly(tmp_path, tiny_run):
    # (bad option values: tests/test_bad_options.py, in process and through the command)
    result = train(tmp_path / "fresh", "+exp=robust", "train.resume=true")
    assert result.returncode == 2 and "no " in result.stderr and "checkpoint.pt" in result.stderr
    # a checkpoint of one agent (tiny_run: tabular) is not resumed by another
    result = train(tiny_run, *TINY_DEEP[1:], "+exp=robust", "train.resume=true")
    assert result.returncode == 2 and "agent.name='tabular'" in result.stderr
