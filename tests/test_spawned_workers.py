"""A run's spawned workers (the certification process, the process actor) neither start the run
again nor hang it: a launcher script without an ``if __name__ == "__main__":`` guard runs to the
end, and so does a run whose certification worker dies while it starts.

Each test starts a real ``spawn`` (a subprocess under a time limit, so a regression fails instead
of hanging the suite); the hang they guard against was a parent blocked forever writing the
worker's arguments into spawn's pipe after the worker had died (see ``deepcsrl.processes``)."""

import json
import os
import pickle
import subprocess
import sys

import pytest

from deepcsrl.processes import Parcel, starting_worker

TINY = ["+exp=robust", "train.log_every=1", "train.background_certification=true",
        "solve.cache_dir=null", "train.final_check=false"]


def launch(tmp_path, script: str, overrides: list[str]) -> tuple[subprocess.CompletedProcess, dict]:
    launcher = tmp_path / "launch.py"
    launcher.write_text(script)
    run_dir = tmp_path / "run"
    result = subprocess.run([sys.executable, str(launcher), *overrides, f"hydra.run.dir={run_dir}"],
                            capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    return result, json.loads((run_dir / "train_result.json").read_text())


@pytest.mark.slow  # 12-23 s: three interpreters start; CI runs it (.ci/run)
def test_an_unguarded_launcher_runs_once_with_both_workers(tmp_path):
    unguarded = "from deepcsrl.commands.train import main\nmain()\n"
    result, summary = launch(tmp_path, unguarded, [
        *TINY, "agent.total_steps=120000", "agent.eval_every=40000", "agent.act_ahead=true",
        "agent.actor_process=true"])
    assert [entry["env_steps"] for entry in summary["history"]] == [40960, 81920, 122880]
    assert all(entry.get("error") is None and entry["certified_probability"] is not None
               for entry in summary["history"])
    # each worker (the actor and the certifier) skipped the run the script started at import
    assert result.stderr.count("deepcsrl-train: not run inside a worker process") == 2
    assert "certification process died" not in result.stdout


def test_a_certification_worker_that_dies_starting_leaves_the_run_to_certify_itself(tmp_path):
    dies = ("import os, deepcsrl.processes\n"
            "if deepcsrl.processes.starting_worker():\n"
            "    os._exit(3)  # e.g. killed for memory before it read its arguments\n"
            "from deepcsrl.commands.train import main\nmain()\n")
    result, summary = launch(tmp_path, dies, [
        *TINY, "agent=tabular", "agent.num_envs=256", "agent.total_steps=60000",
        "agent.eval_every=20000"])
    assert len(summary["history"]) == 3  # at ~20,000, ~40,000 and the end
    assert all(entry.get("error") is None and entry["certified_probability"] is not None
               for entry in summary["history"])
    assert "the certification process died; certifying in the training process" in result.stdout


def test_a_parcel_sends_only_its_path_and_is_opened_once(tmp_path):
    value = {"big": list(range(100_000))}
    parcel = Parcel(value)
    assert len(pickle.dumps(parcel)) < 1024  # what goes through spawn's pipe
    assert pickle.loads(pickle.dumps(parcel)).open() == value
    assert not os.path.exists(parcel.path)  # opening removed the file
    parcel.remove()  # the parent's clean-up after it is harmless
    assert not starting_worker()  # this process is not a worker being started
