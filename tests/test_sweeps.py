"""A Hydra multirun on the joblib launcher gives one run dir per job; summarize collects them
into a table (Markdown and CSV) and a figure; the shipped SLURM launcher config composes. The
sweep itself is slow-marked; CI runs it: ``python -m pytest -m slow tests/test_sweeps.py``."""

import csv
import subprocess
import sys

import pytest
from hydra import compose, initialize_config_dir
from test_train_command import ROOT

from deepcsrl.commands.summarize import main as summarize
from deepcsrl.configs import CONFIG_DIR

pytest.importorskip("hydra_plugins.hydra_joblib_launcher")


@pytest.mark.slow  # ~20 s: two processes each import torch; CI runs it (.ci/run)
def test_joblib_sweep_then_summarize(tmp_path):
    sweep = tmp_path / "sweep"
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "train.py"), "-m", "hydra/launcher=joblib",
         "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}", "seed=0,1", "+exp=robust",
         "agent=tabular", "agent.total_steps=2000000", "agent.eval_every=1000000",
         "agent.num_envs=1024"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    runs = sorted(p.parent.name for p in sweep.glob("*/train_result.json"))
    assert runs == ["0", "1"]  # one run dir per job, each with its own results ...
    assert all((sweep / run / "tensorboard").is_dir() for run in runs)  # ... and TensorBoard

    assert summarize([str(sweep)]) == 0
    with (sweep / "summary.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert sorted(r["seed"] for r in rows) == ["0", "1"]
    assert all(r["overrides"] == "+exp=robust agent=tabular agent.total_steps=2000000 "
               "agent.eval_every=1000000 agent.num_envs=1024" for r in rows)
    assert all(float(r["optimum"]) == 1.0 and int(r["env_steps"]) >= 2_000_000 for r in rows)
    table = (sweep / "summary.md").read_text().splitlines()
    assert len(table) == 2 + 2 and table[0].startswith("| run | overrides | seed | final")
    assert (sweep / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (sweep / "curves.png").stat().st_size > 10_000


def test_summarize_refuses_a_directory_without_runs(tmp_path, capsys):
    assert summarize([str(tmp_path)]) == 2
    assert "no train_result.json below" in capsys.readouterr().err
    assert summarize([str(tmp_path / "missing")]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_the_shipped_slurm_launcher_config_composes():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        cfg = compose("config", overrides=["hydra/launcher=slurm", "+exp=adversary"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert (launcher.cpus_per_task, launcher.max_num_timeout) == (2, 0)


def fake_run(run_dir, seed, overrides, finals, tolerance=0.0):
    """A run dir as the train command leaves it: .hydra/overrides.yaml and train_result.json."""
    import json

    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "overrides.yaml").write_text(
        "".join(f"- {o}\n" for o in [*overrides, f"seed={seed}"]))
    history = [{"env_steps": 1000 * (i + 1), "certified_probability": p,
                "certified_grid_mean": p / 2} for i, p in enumerate(finals)]
    result = {"config": {"seed": seed}, "start": {"certified_probability": finals[-1],
                                                  "optimum_lower": 0.2},
              "best": {"certified_probability": max(finals)},
              "grid": {"certified_mean": finals[-1] / 2, "optimum_mean": 0.1},
              "env_steps": 1000 * len(finals), "seconds": 10.0, "startup_seconds": 2.0,
              "sps": 100.0, "finished": True, "history": history,
              "strategy": {"tolerance": tolerance}}
    (run_dir / "train_result.json").write_text(json.dumps(result))


def test_first_and_held_from_tell_a_flipping_run_from_a_settled_one():
    from deepcsrl.commands.summarize import optimal_since

    history = [{"env_steps": 10 * (i + 1), "certified_probability": p}
               for i, p in enumerate([0.0, 0.2, 0.18, 0.199, 0.2])]
    assert optimal_since(history, 0.2) == (20, 40)  # 0.199 >= 0.99 x 0.2; 0.18 is not
    assert optimal_since(history[:3], 0.2) == (20, None)  # reached, then lost at the end
    assert optimal_since(history, None) == (None, None)  # optimum unknown (train.optimum=skip)


def test_summarize_groups_runs_by_their_overrides_without_the_seed(tmp_path):
    fake_run(tmp_path / "0", 0, ["+exp=adversary", "agent=tabular"], [0.0, 0.2])
    fake_run(tmp_path / "1", 1, ["+exp=adversary", "agent=tabular"], [0.1, 0.2], tolerance=0.01)
    fake_run(tmp_path / "2", 0, ["+exp=adversary"], [0.0, 0.0])
    out = tmp_path / "report"
    assert summarize([str(tmp_path), "--out", str(out)]) == 0
    with (out / "summary.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert [(r["run"], r["overrides"], r["seed"], r["final"], r["best"]) for r in rows] == [
        ("0", "+exp=adversary agent=tabular", "0", "0.2", "0.2"),
        ("1", "+exp=adversary agent=tabular", "1", "0.2", "0.2"),
        ("2", "+exp=adversary", "0", "0.0", "0.0")]
    assert [float(r["grid_ratio"]) for r in rows] == [1.0, 1.0, 0.0]
    assert [float(r["final_tolerance"]) for r in rows] == [0.0, 0.01, 0.0]  # 0.01: mixed
    assert [float(r["wall_s"]) for r in rows] == [12.0, 12.0, 12.0]
    # first evaluation at >= 0.99x the optimum 0.2, and the one from which all later ones are
    assert [(r["first"], r["held_from"]) for r in rows] == [("2000", "2000"), ("2000", "2000"),
                                                           ("", "")]
    table = (out / "summary.md").read_text()
    assert ("| 1 | +exp=adversary agent=tabular | 1 | 0.2 | 0.01 | 0.2 | 0.2 | 2,000 | 2,000 | 1 |"
            in table)
    assert (out / "curves.png").stat().st_size > 10_000
    # runs named on the command line themselves are named by their own dirs
    assert summarize([str(tmp_path / "1"), str(tmp_path / "0"), "--out", str(out)]) == 0
    with (out / "summary.csv").open() as file:
        assert [r["run"] for r in csv.DictReader(file)] == ["0", "1"]
