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
