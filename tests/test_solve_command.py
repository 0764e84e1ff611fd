"""scripts/solve.py end to end: files written into the Hydra run dir, with exact values."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def solve(tmp_path, *overrides):
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "solve.py"), *overrides,
         f"hydra.run.dir={tmp_path}"],
        capture_output=True, text=True, timeout=300, cwd=ROOT)


@pytest.mark.parametrize("experiment, optimum", [("robust", 1.0), ("adversary", 0.2)])
def test_solve_writes_solution_and_strategy(tmp_path, experiment, optimum):
    result = solve(tmp_path, f"+exp={experiment}")
    assert result.returncode == 0, result.stderr
    assert "exact at every state" in result.stdout
    solution = json.loads((tmp_path / "solution.json").read_text())
    assert solution["automaton"]["states"] >= 1 and solution["automaton"]["pairs"] >= 1
    assert solution["product"]["states"] > 0 and solution["seconds"] > 0
    start = solution["start"]
    assert start["certified_lower"] == pytest.approx(optimum, abs=1e-9)
    assert start["certified_upper"] == pytest.approx(optimum, abs=1e-9)
    assert 0 < start["discounted_value"] <= 1
    table = solution["grid"]["certified_lower"]
    assert len(table) == 5 and all(len(row) == 5 for row in table)
    assert table[0][2] is None  # the obstacle
    assert (tmp_path / "strategy.png").stat().st_size > 10_000
    # the configured discounts' strategy is optimal where runs are judged (within 1.3e-5)
    check = solution["configured_discounts_optimal"]
    assert check["at_start"] and check["grid_mean_ratio"] == pytest.approx(1.0, abs=1e-4)
    assert "grid mean 1.0000x the optimum's" in result.stdout
    if experiment == "adversary":
        assert table[0][3] == pytest.approx(0.2, abs=1e-9)  # the robot's start cell
        assert table[1][0] == 0.0  # a trap


def test_bad_config_gives_one_clear_line(tmp_path):
    result = solve(tmp_path, "+exp=robust", "spec.formula=GF q")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "['q'] that the game does not have" in result.stderr


@pytest.mark.parametrize("override, message", [
    ("game.start=[0,2]", "obstacle"), ("discounts.gamma_c=0.99999", "gamma_c < gamma_b")])
def test_a_bad_game_or_discounts_is_named_before_solving(override, message):
    # what the command builds first (in process: each command above imports torch for ~5 s)
    from deepcsrl.configs import compose
    from deepcsrl.errors import DeepCSRLError
    from deepcsrl.experiment import build_setup

    with pytest.raises(DeepCSRLError, match=message):  # the command prints it as one line
        build_setup(compose(["+exp=robust", override]))


def test_a_users_config_dir_adds_experiments_beside_the_shipped_ones(tmp_path):
    configs = tmp_path / "my_configs" / "exp"
    configs.mkdir(parents=True)
    (configs / "mine.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /game: robust\n"
        "spec:\n  formula: GF b & FG d\n")
    run_dir = tmp_path / "run"
    result = solve(run_dir, "--config-dir", str(tmp_path / "my_configs"), "+exp=mine")
    assert result.returncode == 0, result.stderr
    solution = json.loads((run_dir / "solution.json").read_text())
    assert solution["experiment"]["formula"] == "GF b & FG d"
