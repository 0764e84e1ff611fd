import sys
from pathlib import Path

# test helpers (e.g. ltl_lasso) live next to the tests
sys.path.insert(0, str(Path(__file__).parent))

import torch  # noqa: E402

# the batched ops of these tests are small: one thread is fastest, as in the train command's
# default (threads: 1), and two threads fight each other on a 2-core CI machine
torch.set_num_threads(1)

import pytest  # noqa: E402


@pytest.fixture(autouse=True)
def _own_optimum_cache(tmp_path_factory, monkeypatch):
    """Every test gets an empty optimum cache (solve.cache_dir's default reads
    DEEPCSRL_CACHE_DIR), so no test reads what another solved, nor the user's ~/.cache."""
    monkeypatch.setenv("DEEPCSRL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture(scope="session")
def _finished_tiny_run(tmp_path_factory):
    """One finished ``TINY`` train run (tabular robust, ~8 s), made once per session."""
    from test_train_command import TINY, train

    run_dir = tmp_path_factory.mktemp("tiny_run")
    result = train(run_dir, *TINY)
    assert result.returncode == 0, result.stderr
    return run_dir


@pytest.fixture
def tiny_run(_finished_tiny_run, tmp_path):
    """``tmp_path`` holding a copy of a finished ``TINY`` run (checkpoints, results, Hydra's
    .hydra/), for tests of what a later command does with a run dir."""
    import shutil

    shutil.copytree(_finished_tiny_run, tmp_path, dirs_exist_ok=True)
    return tmp_path
