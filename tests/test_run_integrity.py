"""A run is never silently corrupted and never loses its results: resumes refuse another run's
checkpoint, fresh runs refuse a dir holding a run, bad checkpoints are named, a diverged run
still writes its results, an interrupted run stops at a clean boundary and resumes bit for bit,
and the reported numbers (history, best, seconds) count what happened."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from test_train_command import ROOT, TINY, train


def test_resume_with_another_formula_is_refused_and_the_run_dir_keeps_describing_its_run(
        tiny_run):
    before = (tiny_run / ".hydra" / "config.yaml").read_text()
    result = train(tiny_run, *TINY, "train.resume=true", 'spec.formula="GF b & GF c"')
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "spec.formula=" in result.stderr and "another run" in result.stderr
    assert (tiny_run / ".hydra" / "config.yaml").read_text() == before
    result = train(tiny_run, *TINY, "train.resume=true", "agent.num_envs=128")
    assert result.returncode == 2 and "agent.num_envs=256 there, 128 here" in result.stderr


def test_a_run_dir_in_use_is_refused_and_kept_as_it_is(tiny_run):
    from deepcsrl.run.checkpoints import LOCK_NAME, run_dir_lock

    before = {p.name: p.read_bytes() for p in tiny_run.rglob("*") if p.is_file()}
    with run_dir_lock(tiny_run):  # as a train command running there holds it
        assert f"pid {os.getpid()}" in (tiny_run / LOCK_NAME).read_text()
        result = train(tiny_run, *TINY, "train.resume=true")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "is in use by a train command running now" in result.stderr
    assert f"pid {os.getpid()}" in result.stderr
    after = {p.name: p.read_bytes() for p in tiny_run.rglob("*")
             if p.is_file() and p.suffix != ".log"}  # (the refusal is logged)
    assert after == {name: data for name, data in before.items() if not name.endswith(".log")}
    assert not (tiny_run / LOCK_NAME).exists()  # released and removed


def test_the_lock_refuses_a_second_holder_until_released(tmp_path):
    from deepcsrl.experiment import ConfigError
    from deepcsrl.run.checkpoints import run_dir_lock

    with run_dir_lock(tmp_path):
        with pytest.raises(ConfigError, match="in use by a train command"):
            with run_dir_lock(tmp_path):
                pass
    with run_dir_lock(tmp_path):  # free again
        pass


@pytest.mark.slow  # ~20 s: two commands, one a run; CI runs it (.ci/run)
def test_a_fresh_run_refuses_a_dir_that_holds_a_run_unless_told_to_overwrite(tiny_run):
    result = train(tiny_run, *TINY)
    assert result.returncode == 2 and "already holds a run" in result.stderr
    assert "train.resume=true" in result.stderr and "train.overwrite=true" in result.stderr
    assert train(tiny_run, *TINY, "train.overwrite=true").returncode == 0


@pytest.mark.slow  # ~12 s: two runs; CI runs it (.ci/run)
def test_runs_started_together_get_their_own_default_run_dirs(tmp_path):
    command = [sys.executable, str(ROOT / "scripts" / "train.py"), *TINY,
               "agent.total_steps=20000"]
    processes = [subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL) for _ in range(2)]
    assert [p.wait(timeout=300) for p in processes] == [0, 0]
    results = list((tmp_path / "outputs").rglob("train_result.json"))
    assert len(results) == 2 and results[0].parent != results[1].parent


@pytest.mark.parametrize("content", [
    pytest.param(b"", marks=pytest.mark.slow),  # 8 s each; CI runs them (.ci/run)
    pytest.param(b"not a checkpoint\n", marks=pytest.mark.slow), "truncated"])
def test_a_corrupt_checkpoint_is_named_before_any_solving(tiny_run, content):
    checkpoint = tiny_run / "checkpoint.pt"
    data = checkpoint.read_bytes()
    checkpoint.write_bytes(data[: len(data) // 2] if content == "truncated" else content)
    result = train(tiny_run, *TINY, "train.resume=true")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "checkpoint.pt is not a readable checkpoint" in result.stderr
    assert "best_checkpoint.pt may still be good" in result.stderr


def test_a_diverged_run_stops_with_a_message_and_still_writes_its_results(tmp_path):
    result = train(tmp_path, *TINY, "agent.q_init=1e308",
                   "agent.total_steps=5000000")
    assert result.returncode == 1, result.stderr[-2000:]
    assert "diverged by" in result.stderr and "too large" in result.stderr
    text = (tmp_path / "train_result.json").read_text()
    assert "NaN" not in text and "Infinity" not in text  # strict JSON: non-finite -> null
    data = json.loads(text)
    assert data["diverged"] and data["env_steps"] < 5000000
    assert not (tmp_path / "checkpoint.pt").exists()  # nothing diverged was saved as good


@pytest.mark.slow  # ~12 s; CI runs it (.ci/run)
def test_a_run_shorter_than_eval_every_still_has_a_best_and_a_history(tmp_path):
    assert train(tmp_path, *TINY, "train.eval_every=10000000").returncode == 0
    data = json.loads((tmp_path / "train_result.json").read_text())
    assert len(data["history"]) == 1 and data["history"][0]["env_steps"] == data["env_steps"]
    assert data["best"]["certified_probability"] == data["start"]["certified_probability"] >= 0
    assert (tmp_path / "best_checkpoint.pt").exists()


@pytest.mark.slow  # ~20 s; CI runs it (.ci/run)
def test_evaluations_keep_their_cadence_when_eval_every_is_shorter_than_logging(tmp_path):
    # a callback every 10 iterations of 256 steps (2,560 steps), an evaluation asked every 1,000
    result = train(tmp_path, *TINY, "agent.total_steps=15000", "train.eval_every=1000")
    assert result.returncode == 0
    steps = [h["env_steps"] for h in json.loads((tmp_path / "train_result.json").read_text())
             ["history"]]
    assert steps == sorted(set(steps)) and len(steps) >= 6  # every callback evaluates


@pytest.mark.slow  # ~30 s (three runs); CI runs it after the default suite (.ci/run)
def test_interrupted_and_resumed_equals_uninterrupted_and_times_add_up(tmp_path):
    long = [*TINY, "agent.num_envs=4096", "agent.total_steps=8000000", "train.log_every=2",
            "train.eval_every=1000000"]
    run, reference = tmp_path / "run", tmp_path / "reference"
    with (tmp_path / "log.txt").open("w") as output:
        process = subprocess.Popen(
            [sys.executable, str(ROOT / "scripts" / "train.py"), *long, f"hydra.run.dir={run}"],
            stdout=output, stderr=subprocess.STDOUT, cwd=ROOT)
        deadline = time.monotonic() + 120
        while not (run / "best_checkpoint.pt").exists():
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        process.send_signal(signal.SIGINT)
        process.wait(timeout=120)
    assert process.returncode == 128 + signal.SIGINT
    first = json.loads((run / "train_result.json").read_text())
    assert first["interrupted"] and 0 < first["env_steps"] < 8000000
    assert train(run, *long, "train.resume=true").returncode == 0
    assert train(reference, *long).returncode == 0
    resumed = torch.load(run / "checkpoint.pt", weights_only=False)["learner"]
    straight = torch.load(reference / "checkpoint.pt", weights_only=False)["learner"]
    assert resumed["env_steps"] >= 8000000 and resumed["env_steps"] == straight["env_steps"]
    assert torch.equal(resumed["q"], straight["q"])
    data = json.loads((run / "train_result.json").read_text())
    assert data["seconds"] > first["seconds"]  # both processes' learning time
    assert data["sps"] == pytest.approx(data["env_steps"] / data["seconds"])
    assert data["startup_seconds"] > 0


def test_non_finite_report_fields_become_null():
    from deepcsrl.io import finite_or_none as _finite_or_none

    report = {"a": float("nan"), "b": [1.0, float("inf"), {"c": -float("inf")}], "d": "x"}
    assert _finite_or_none(report) == {"a": None, "b": [1.0, None, {"c": None}], "d": "x"}


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_a_deep_run_resumes_on_cuda(tmp_path):
    from test_train_command import TINY_DEEP

    cuda = [*TINY_DEEP, "device=cuda"]
    assert train(tmp_path, *cuda, "train.stop_after_steps=20000").returncode == 0
    result = train(tmp_path, *cuda, "train.resume=true")
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads((tmp_path / "train_result.json").read_text())["finished"]



@pytest.mark.parametrize("override", ["agent.hidden=8", "agent.layers=2", "agent.layer_norm=true",
                                      "agent.encoding=grid", "agent.average_horizon=10"])
def test_every_shape_defining_agent_option_is_part_of_the_run_identity(override):
    from deepcsrl.configs import compose
    from deepcsrl.run.checkpoints import run_identity

    key = override.split("=")[0]
    assert run_identity(compose([override]))[key] != run_identity(compose([]))[key]
