"""The deepcsrl-ltl2dra console command."""

import subprocess
import sys

from deepcsrl.logic import read_hoa

COMMAND = [sys.executable, "-m", "deepcsrl.logic.cli"]


def run(*args):
    return subprocess.run([*COMMAND, *args], capture_output=True, text=True, timeout=60)


def test_prints_hoa_that_reads_back(tmp_path):
    result = run("GF b | FG d")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("HOA: v1") and "acc-name: Rabin 2" in result.stdout
    path = tmp_path / "a.hoa"
    path.write_text(result.stdout)
    assert read_hoa(path).num_pairs == 2


def test_stats_report_both_candidates():
    result = run("--stats", "GF b & GF c & (FG d | FG e)")
    assert result.returncode == 0
    lines = result.stdout.splitlines()
    assert "states: 4" in lines and "pairs: 1" in lines
    assert sum(line.startswith("candidate ") for line in lines) == 2


def test_hoa_in_loads_instead_of_translating(tmp_path):
    path = tmp_path / "a.hoa"
    path.write_text(run("(GF a & FG b) | (GF c & FG d)").stdout)
    result = run("--hoa-in", str(path), "--stats")
    assert result.returncode == 0
    assert "pairs: 2" in result.stdout.splitlines()


def test_bad_input_exits_2_with_one_line():
    for args in (["GF b & (a U"], ["--hoa-in", "/nonexistent.hoa"], []):
        result = run(*args)
        assert result.returncode == 2
        assert result.stdout == ""
        assert len([line for line in result.stderr.splitlines() if line.strip()]) <= 2
    result = run("GF b & (a U")
    assert result.stderr.count("\n") == 1 and "position 12" in result.stderr
