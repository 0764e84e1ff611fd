"""Evaluation of a learner's strategy against the exact game, and the record of evaluations.

Every evaluation certifies the run's strategy (greedy, or tolerance-mixed with
``train.tolerance`` > 0) exactly at the start and the grid table's states, solving only the
sub-game the strategy can reach from them (``certified`` is nan elsewhere); diagnoses the greedy
one against the exact discounted Q-values; and certifies the mixed strategy at each of
``train.report_tolerances``. The exact module judges strategies here; it never picks one.
"""

from __future__ import annotations

import logging
import multiprocessing
import signal
import time
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import numpy as np
import torch

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.errors import SolverError
from deepcsrl.exact import OptimumBounds, certified_probability
from deepcsrl.exact import q_values as exact_q_values
from deepcsrl.exact.diagnose import diagnose_strategy, value_ratios
from deepcsrl.experiment import Setup, evaluated_states, grid_mean, grid_table
from deepcsrl.processes import Parcel
from deepcsrl.product import ProductGame
from deepcsrl.threads import limit_blas_threads

log = logging.getLogger("deepcsrl.training")


@dataclass
class Snapshot:
    """What one evaluation certifies, read from the learner at ``env_steps``: its greedy
    strategy ``int [P]``, the run's strategy (the greedy one, or tolerance-mixed ``float [P, A*]``)
    and the mixed strategies to report (tolerance → ``float [P, A*]``)."""

    env_steps: int
    greedy: np.ndarray
    strategy: np.ndarray
    mixed: dict
    tolerance: float = 0.0
    """The run's strategy's: 0.0 where it is the greedy one."""
    greedy_values: np.ndarray | None = None
    """The learner's unscaled Q of its greedy action at every state, ``float [P]`` (for
    ``value_ratio``; None: not read)."""


@dataclass
class Evaluation:
    """One certified strategy: ``strategy`` ``int [P]`` or ``float [P, A*]``, ``certified``
    ``float [P]`` (its certified probability at the states it reaches from the evaluated ones,
    nan elsewhere), ``start`` and the ``grid`` table at
    the start state's DRA state and copy, the diagnosis of the greedy strategy (None and nan
    without the optimum), ``mixed``
    (certified at the start per reported tolerance) and the wall ``seconds`` it took."""

    env_steps: int
    strategy: np.ndarray
    certified: np.ndarray
    start: float
    grid: list
    grid_mean: float
    wrong_states: int | None
    worst_gap: float
    mixed: dict
    seconds: float
    error: str | None = None
    """Why the exact module could not certify this strategy (then the numbers are nan)."""
    grid_wrong_states: int | None = None
    """Like ``wrong_states``, over the controller states reachable from every evaluated state
    (the start and the grid table's): a strategy right from the start can still be wrong where
    plays from other cells go, which is what lowers the grid mean."""
    tolerance: float = 0.0
    """The certified strategy's tolerance (:class:`Snapshot`): 0.0 for the greedy one."""
    value_ratio: float = float("nan")
    """Median of learned / exact discounted value of the greedy action at the live controller
    states (:func:`~deepcsrl.exact.diagnose.value_ratios`): how far the learner's values have
    caught up; nan without the optimum. Far below 1, moves whose exact values are close are
    ranked by which has caught up, not by their values."""


class Evaluator:
    """Certifies learners' strategies on ``product`` against the optimum in ``bounds`` (None:
    the optimum is unknown, nan, and the greedy strategy is not diagnosed)."""

    def __init__(self, setup: Setup, product: ProductGame, bounds: OptimumBounds | None,
                 tolerance: float = 0.0, report_tolerances=()) -> None:
        self.setup, self.product, self.bounds = setup, product, bounds
        self.tolerance, self.report_tolerances = float(tolerance), list(report_tolerances)
        if bounds is None:
            self.exact_q, self.optimum, self.optimum_grid = None, float("nan"), None
            self.optimum_grid_mean, self.exact_values = float("nan"), None
        else:  # the discounted game's at the configured discounts, which the learners learn
            self.exact_values = bounds.attempts[0].solution.values  # [P]
            self.exact_q = exact_q_values(bounds.product, self.exact_values)
            self.optimum = float(bounds.lower[bounds.product.start])
            self.optimum_grid = grid_table(setup.grid, bounds.product, bounds.lower)
            self.optimum_grid_mean = grid_mean(self.optimum_grid)
        # what an evaluation reports: the start and the grid table's states; certifying only
        # what the strategy can reach from them is exact there and cheaper on large products
        self.sources = evaluated_states(setup.grid, product)

    def __getstate__(self) -> dict:
        """What a :class:`BackgroundCertifier`'s worker gets: everything but the bounds, which
        :meth:`certify` does not read (at N = 20 they are tens of MB; ``exact_q`` travels)."""
        return {**self.__dict__, "bounds": None}

    def __call__(self, learner, env: BatchedProductEnv) -> Evaluation:
        """Certify ``learner``'s strategy now, in this process."""
        return self.certify(self.snapshot(learner, env))

    def snapshot(self, learner, env: BatchedProductEnv) -> Snapshot:
        """The strategies an evaluation certifies, read from the learner now (cheap)."""
        greedy = learner.strategy(env)
        values = None
        if self.exact_values is not None:
            q = learner.q_values(torch.arange(self.product.num_states, device=env.device))
            values = q.gather(1, torch.as_tensor(greedy, device=q.device)[:, None])[:, 0]
            values = values.cpu().numpy()  # [P]
        return Snapshot(learner.env_steps, greedy,
                        learner.strategy(env, self.tolerance) if self.tolerance > 0 else greedy,
                        {str(tau): learner.strategy(env, tau) for tau in self.report_tolerances},
                        self.tolerance, values)

    def certify(self, snapshot: Snapshot) -> Evaluation:
        """Certify a snapshot (in this process or a :class:`BackgroundCertifier`'s). A strategy
        the exact module cannot evaluate (:class:`~deepcsrl.errors.SolverError`) gives an
        evaluation with ``error`` set and nan numbers, logged: a run never ends because one
        certification failed."""
        started = time.perf_counter()
        product = self.product
        diagnosis, grid_diagnosis = (
            (None, None) if self.exact_q is None else
            (diagnose_strategy(product, snapshot.greedy, self.exact_q),
             diagnose_strategy(product, snapshot.greedy, self.exact_q, starts=self.sources)))
        try:
            certified, error = certified_probability(product, snapshot.strategy, self.sources,
                                                     self.setup.exact_backend), None
        except SolverError as failure:
            log.error("could not certify the strategy at %s env steps: %s",
                      f"{snapshot.env_steps:,}", failure)
            certified = np.full(product.num_states, np.nan)
            error = f"{type(failure).__name__}: {failure}"
        table = grid_table(self.setup.grid, product, certified)  # None cells where nan
        mixed = {} if error else {tau: self._mixed(tau, strategy)
                                  for tau, strategy in snapshot.mixed.items()}
        ratio = float("nan")
        if self.exact_values is not None and snapshot.greedy_values is not None:
            ratios = value_ratios(product, snapshot.greedy_values, self.exact_values)
            ratio = float(np.median(ratios)) if len(ratios) else float("nan")
        return Evaluation(snapshot.env_steps, snapshot.strategy, certified,
                          float(certified[product.start]), table, grid_mean(table),
                          None if diagnosis is None else diagnosis.wrong_states,
                          float("nan") if diagnosis is None else diagnosis.worst_gap,
                          mixed, time.perf_counter() - started, error,
                          None if grid_diagnosis is None else grid_diagnosis.wrong_states,
                          snapshot.tolerance, ratio)

    def _mixed(self, tau: str, strategy: np.ndarray) -> float:
        """Certified probability at the start of the mixed strategy at ``tau`` (nan on failure)."""
        try:
            return float(certified_probability(self.product, strategy, [self.product.start],
                                               self.setup.exact_backend)[self.product.start])
        except SolverError as error:
            log.error("could not certify the mixed strategy (tolerance %s): %s", tau, error)
            return float("nan")


_WORKER_EVALUATOR: Evaluator | None = None
"""The evaluator of a :class:`BackgroundCertifier`'s worker process."""


def _start_worker(parcel: Parcel) -> None:
    global _WORKER_EVALUATOR
    _WORKER_EVALUATOR = parcel.open()
    # one BLAS thread: the worker shares the cores with the learner by design, and BLAS pools
    # of one thread per core wait for each other there (deepcsrl.threads)
    limit_blas_threads(1)
    # Ctrl-C goes to the whole process group: the train loop stops and asks for what is
    # pending, so the worker must live on to answer
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] - "
                        "%(message)s")


def _certify_in_worker(snapshot: Snapshot) -> Evaluation:
    assert _WORKER_EVALUATOR is not None, "the worker was not started"
    return _WORKER_EVALUATOR.certify(snapshot)


class BackgroundCertifier:
    """Certifies snapshots in one other process, in order, while the learner goes on.

    :meth:`submit` hands over a snapshot (waiting first for the previous one, if it is still
    running: at most one certification is in flight, so memory stays bounded and a certification
    slower than ``train.eval_every`` shows up as a wait, logged once); :meth:`finished` returns
    what has come back, :meth:`in_flight` what has not. Each snapshot travels with ``keep``
    (e.g. the learner's state, for ``best_checkpoint.pt``), returned beside its evaluation. If
    the worker dies (e.g. killed for memory), the evaluation is done in this process instead,
    and all later ones too.
    """

    def __init__(self, evaluator: Evaluator) -> None:
        self.evaluator = evaluator
        # the product travels through a file, not spawn's pipe (see deepcsrl.processes)
        self.parcel = Parcel(evaluator)
        self.pool: ProcessPoolExecutor | None = ProcessPoolExecutor(
            1, mp_context=multiprocessing.get_context("spawn"), initializer=_start_worker,
            initargs=(self.parcel,))
        self.pending: deque = deque()  # (snapshot, future or None, keep)
        self.warned_wait = False

    def submit(self, snapshot: Snapshot, keep=None) -> list[tuple[Evaluation, object]]:
        """Hand ``snapshot`` over; returns the evaluations that finished meanwhile (in order)."""
        done = []
        if self.pending and self.pending[-1][1] is not None and not self.pending[-1][1].done():
            if not self.warned_wait:
                log.warning("the certification of %s env steps is still running at the next "
                            "evaluation: the learner waits (raise train.eval_every to avoid it)",
                            f"{self.pending[-1][0].env_steps:,}")
                self.warned_wait = True
            done = self.finished(wait=True)
        future = None
        if self.pool is not None:
            try:
                future = self.pool.submit(_certify_in_worker, snapshot)
            except BrokenProcessPool:
                self._broken()
        self.pending.append((snapshot, future, keep))
        return done + self.finished()

    def finished(self, wait: bool = False) -> list[tuple[Evaluation, object]]:
        """``(evaluation, keep)`` of every snapshot certified so far, in submission order;
        with ``wait``, of all of them."""
        done = []
        while self.pending and (wait or self.pending[0][1] is None or self.pending[0][1].done()):
            snapshot, future, keep = self.pending.popleft()
            try:
                evaluation = (future.result() if future is not None
                              else self.evaluator.certify(snapshot))
            except BrokenProcessPool:
                self._broken()
                evaluation = self.evaluator.certify(snapshot)
            done.append((evaluation, keep))
        return done

    def in_flight(self) -> list[tuple[Snapshot, object]]:
        """``(snapshot, keep)`` of every submitted snapshot that :meth:`finished` has not returned
        yet, in order: what a checkpoint carries, so that a resumed run certifies them again
        instead of the learner waiting for them before each checkpoint."""
        return [(snapshot, keep) for snapshot, _, keep in self.pending]

    def _broken(self) -> None:
        if self.pool is not None:
            log.error("the certification process died; certifying in the training process from "
                      "now on")
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = None
            self.parcel.remove()
            self.pending = deque((snapshot, None, keep) for snapshot, _, keep in self.pending)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None
        self.parcel.remove()


@dataclass
class Record:
    """``history`` (one entry per evaluation, as ``train_result.json`` holds it) and ``best``
    (the evaluation with the highest certified probability at the start so far)."""

    history: list = field(default_factory=list)
    best: dict = field(default_factory=lambda: {"certified_probability": -1.0, "env_steps": 0})

    def add(self, evaluation: Evaluation, may_be_best: bool = True) -> bool:
        """Enter an evaluation; True if it is the new best."""
        self.history.append({"env_steps": evaluation.env_steps,
                             "certified_probability": evaluation.start,
                             "certified_grid_mean": evaluation.grid_mean,
                             "wrong_states": evaluation.wrong_states,
                             "worst_gap": evaluation.worst_gap,
                             "grid_wrong_states": evaluation.grid_wrong_states,
                             "mixed_certified_probability": evaluation.mixed,
                             "tolerance": evaluation.tolerance,
                             "value_ratio": evaluation.value_ratio,
                             **({"error": evaluation.error} if evaluation.error else {})})
        if may_be_best and evaluation.start > self.best["certified_probability"]:
            self.best = {"certified_probability": evaluation.start,
                         "env_steps": evaluation.env_steps,
                         "certified_grid_mean": evaluation.grid_mean,
                         "tolerance": evaluation.tolerance}
            return True
        return False
