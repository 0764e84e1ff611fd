"""How many threads the BLAS and OpenMP pools under numpy and scipy use in this process.

numpy and scipy each load their own OpenBLAS, which starts one thread per core for every vector
operation, however short. The exact module's iterative solves are such operations by the
thousand (BiCGSTAB's dot products and norms on 10^5-state vectors), and where another busy
process shares the cores — the learner beside a certification worker, a second run, a test
suite — those threads wait for each other: the N = 20 optimum's best response took 129 s with
the default pools beside two training runs and 53 s with one thread (21 s alone; session 29,
README, "Certification beside learning"). :mod:`threadpoolctl`, the library scikit-learn uses
for the same job, sets the pools' sizes at run time.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


def limit_blas_threads(threads: int | None) -> None:
    """Let the BLAS and OpenMP pools of this process use at most ``threads`` threads from now
    on (None: leave the libraries' own defaults, one per core)."""
    if threads is None:
        return
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=int(threads))


@contextmanager
def blas_threads(threads: int) -> Iterator[None]:
    """Within the block, the BLAS and OpenMP pools of this process use at most ``threads``
    threads (e.g. while a forked child computes beside it); the previous sizes after it."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=int(threads)):
        yield
