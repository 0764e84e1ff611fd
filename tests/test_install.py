"""A built wheel, installed without the source checkout, runs deepcsrl-train and deepcsrl-solve
from an empty directory with the configs shipped inside the package. Slow (builds a wheel and a
venv); CI runs it after the default suite: ``python -m pytest -m slow tests/test_install.py``.

The venv reuses this interpreter's site-packages for the heavy dependencies (torch, Spot, ...);
deepcsrl itself comes from the wheel, which the test checks.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_train_command import ROOT

pytestmark = pytest.mark.slow


def run(command, cwd, timeout=600, env=None):
    result = subprocess.run(command, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                            env=env)
    assert result.returncode == 0, f"{command} failed:\n{result.stdout[-2000:]}\n" \
                                   f"{result.stderr[-3000:]}"
    return result


def _setuptools_builds_wheels() -> bool:
    try:
        import setuptools
    except ImportError:
        return False
    version = tuple(int(part) for part in setuptools.__version__.split(".")[:2])
    return version >= (70, 1)


def test_wheel_installs_commands_that_run_from_anywhere(tmp_path):
    wheels = tmp_path / "wheels"
    # reuse this interpreter's setuptools when it can build (>= 70.1 has bdist_wheel built in);
    # otherwise pip fetches the build backend pyproject.toml asks for
    isolation = ["--no-build-isolation"] if _setuptools_builds_wheels() else []
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-w", str(wheels),
         str(ROOT)], cwd=tmp_path)
    wheel = next(wheels.glob("deepcsrl-*.whl"))
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], cwd=tmp_path)
    bin_dir = venv / ("Scripts" if os.name == "nt" else "bin")
    run([str(bin_dir / "python"), "-m", "pip", "install", "--no-deps", "--force-reinstall",
         str(wheel)], cwd=tmp_path)
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = run([str(bin_dir / "python"), "-c", "import deepcsrl.configs as c; print(c.__file__)"],
                cwd=work, env=env).stdout.strip()
    assert Path(where).is_relative_to(venv), f"deepcsrl imported from {where}, not the wheel"

    run([str(bin_dir / "deepcsrl-solve"), "+exp=adversary", "hydra.run.dir=solve"], cwd=work,
        env=env)
    solution = json.loads((work / "solve" / "solution.json").read_text())
    assert solution["start"]["certified_lower"] == pytest.approx(0.2)
    assert (work / "solve" / "strategy.png").is_file()

    run([str(bin_dir / "deepcsrl-train"), "+exp=robust", "agent=tabular",
         "agent.total_steps=20000000", "hydra.run.dir=train"], cwd=work, env=env)
    result = json.loads((work / "train" / "train_result.json").read_text())
    assert result["env_steps"] >= 20_000_000 and result["start"]["optimum_lower"] == 1.0
    for name in ("curve.png", "strategy.png", "checkpoint.pt"):
        assert (work / "train" / name).is_file(), name
