"""The BLAS pools under numpy and scipy: limited where a process shares the cores by design (the
certification worker beside the learner), left to the libraries elsewhere."""

import subprocess
import sys

import threadpoolctl

from deepcsrl.configs import compose
from deepcsrl.experiment import build_setup
from deepcsrl.product import build_product
from deepcsrl.run.evaluation import BackgroundCertifier, Evaluator


def pool_sizes() -> list[int]:
    """Threads of every BLAS/OpenMP pool loaded in this process (numpy's and scipy's)."""
    import numpy  # noqa: F401  (their libraries load with them)
    import scipy.sparse.linalg  # noqa: F401

    return [pool["num_threads"] for pool in threadpoolctl.threadpool_info()]


def test_limit_blas_threads_sets_every_pool_and_none_leaves_them():
    code = ("from deepcsrl.threads import limit_blas_threads; import test_blas_threads as t; "
            "before = t.pool_sizes(); limit_blas_threads(None); assert t.pool_sizes() == before; "
            "limit_blas_threads(1); print(len(before), t.pool_sizes())")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=__file__.rsplit("/", 1)[0], timeout=60, check=True)
    count, sizes = result.stdout.split(" ", 1)
    assert int(count) >= 1 and sizes.strip() == str([1] * int(count))


def test_the_certification_worker_uses_one_blas_thread():
    setup = build_setup(compose(["+exp=robust"]))
    product = build_product(setup.game, setup.automaton, setup.discounts)
    certifier = BackgroundCertifier(Evaluator(setup, product, None))
    try:
        sizes = certifier.pool.submit(pool_sizes).result(timeout=120)
    finally:
        certifier.close()
    assert sizes and all(size == 1 for size in sizes)
