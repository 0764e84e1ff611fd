"""The train command's work: build a run from its config, let the learner run, and beside it
certify its strategy every ``train.eval_every`` steps (in this process, or with
``train.background_certification`` in another one while the learner goes on), log, checkpoint,
show progress and stop when asked. The parts live in :mod:`deepcsrl.run`; :func:`train` is the
loop that joins them.

Files in the run directory:

* ``tensorboard/``: ``losses/td_loss``, ``charts/epsilon``, ``charts/alpha`` (tabular) or
  ``charts/learning_rate`` and ``charts/gradient_steps`` (deep), ``charts/SPS``,
  ``charts/q_start``, ``eval/certified_probability`` (at the start state),
  ``eval/best_certified_probability``, ``eval/certified_grid_mean``, ``eval/wrong_states`` and
  ``eval/worst_gap`` (the greedy strategy against the exact discounted game, where plays from the
  start go), ``eval/grid_wrong_states`` (where plays from any grid cell go), ``eval/value_ratio``
  (median learned / exact discounted value of the greedy action at the live controller states:
  whether the values have caught up), ``eval/seconds``
  (the certification's wall time), ``eval/mixed_certified_probability/tolerance_τ``, the
  strategy figure at every evaluation, and the hyper-parameters.
* ``checkpoint.pt`` (latest, atomic: learner state, env state, generators, history, and the
  snapshots of certifications still in flight, which a resumed run certifies first) and
  ``best_checkpoint.pt`` (best certified at the start).
* ``curve.png`` (certified probability at every evaluation so far) and ``strategy.png`` (the
  latest evaluated strategy), ``train_result.json`` at the end.

Both learners implement :class:`deepcsrl.learn.Learner`: ``learn`` calls back every
``train.log_every`` iterations and checks a stop flag after every iteration. A run's identity
(:func:`~deepcsrl.run.checkpoints.run_identity`) travels in its checkpoints.

Core packages never import this module.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from deepcsrl.experiment import configured_discounts_check
from deepcsrl.io import finite_or_none, save_array, write_atomic, write_json
from deepcsrl.learn.rollout import state_value
from deepcsrl.processes import starting_worker
from deepcsrl.run.checkpoints import (
    CHECKPOINT_VERSION,
    checkpoint_state,
    hydra_files,
    run_dir_lock,
    run_identity,
    write_checkpoint,
)
from deepcsrl.run.config import build_run, configured_final_check
from deepcsrl.run.evaluation import BackgroundCertifier, Evaluator, Record
from deepcsrl.run.figures import RunFigures
from deepcsrl.run.progress import Progress
from deepcsrl.run.scalars import ScalarLogger
from deepcsrl.run.stopping import StopRule

log = logging.getLogger(__name__)

__all__ = ["CHECKPOINT_VERSION", "train"]


BACKGROUND_FROM_STATES = 20_000
"""``train.background_certification=auto`` certifies in another process from this many product
states on (adversary N = 10: 37,268 states, ~1 s per certification; N = 5: 2,840, ~0.1 s, less
than starting the process costs)."""


def certify_in_background(cfg: DictConfig, product) -> bool:
    choice = cfg.train.get("background_certification", "auto")
    return product.num_states >= BACKGROUND_FROM_STATES if choice == "auto" else bool(choice)


def train(cfg: DictConfig, out_dir: str | Path) -> dict:
    """Run the configured experiment's learner; returns what ``train_result.json`` holds. The run
    dir is locked meanwhile: another train command started there is refused
    (:func:`~deepcsrl.run.checkpoints.run_dir_lock`)."""
    if starting_worker():  # a worker of a run, importing an unguarded launching script
        raise RuntimeError("train() called while a worker process of a run imports the "
                           "launching script: call it under `if __name__ == \"__main__\":`")
    with run_dir_lock(Path(out_dir)):
        return _train(cfg, Path(out_dir))


def _train(cfg: DictConfig, out_dir: Path) -> dict:
    started = time.perf_counter()
    run = build_run(cfg, out_dir)
    learner, env, product, bounds = run.learner, run.env, run.product, run.bounds
    evaluator = Evaluator(run.setup, product, bounds, float(cfg.train.tolerance),
                          cfg.train.report_tolerances)
    figures = RunFigures(out_dir, run.setup, product, evaluator, cfg.agent.name)
    record, next_eval = Record(), int(cfg.train.eval_every)
    learning_seconds, run_files = 0.0, hydra_files(out_dir)  # over every process of the run
    if run.saved is not None:  # build_run restored the learner and the environment
        saved = run.saved
        record, next_eval = Record(saved["history"], saved["best"]), saved["next_eval"]
        learning_seconds, run_files = saved["learning_seconds"], saved["hydra_files"]
    scalars = ScalarLogger(out_dir, learner.env_steps)
    stop_rule = StopRule(cfg.train.stop_after_steps)
    last_checkpoint = time.perf_counter()

    def q_start(current) -> float:
        return state_value(current.q_values, env, product.start)

    def checkpoint(path: Path, state: dict, pending: list | None = None) -> None:
        """Write ``state`` (:func:`checkpoint_state`) with the train loop's own part;
        ``pending``: the ``(snapshot, keep)`` of certifications still in flight, which a resumed
        run certifies first (so a checkpoint never waits for them, and no evaluation is lost)."""
        write_checkpoint(path, state, {
            "agent": cfg.agent.name, "identity": run_identity(cfg), "best": record.best,
            "next_eval": next_eval, "history": record.history, "hydra_files": run_files,
            "pending": pending or [],
            "learning_seconds": learning_seconds + time.perf_counter() - learning_started})

    def enter(result, state_then) -> None:
        """Enter an evaluation into the record (the best also into best_checkpoint.pt, with
        ``state_then()``: the learner as it was when its strategy was read), TensorBoard, the
        figures and the log."""
        if record.add(result, may_be_best=stop_rule.diverged is None):
            checkpoint(out_dir / "best_checkpoint.pt", state_then())
        if result.error is not None:  # kept, so that the solver failure can be reproduced
            kept = out_dir / f"uncertified_strategy_{result.env_steps}.npy"
            write_atomic(kept, lambda temporary: save_array(temporary, result.strategy))
            log.error("the strategy the exact module could not certify is in %s", kept)
        scalars.evaluation(result, record.best["certified_probability"])
        figures.strategy(result)
        figures.curve(record.history, f"{cfg.agent.name}, seed {cfg.seed}")
        if cfg.train.figure_every_eval:
            scalars.image("eval/strategy", figures.strategy_path, result.env_steps)
        log.info("evaluation at %s env steps: certified %.4f at the start (optimum %s), grid "
                 "mean %.4f, %s wrong states (%s from the grid's cells), values %s of the "
                 "exact (%.1f s)",
                 f"{result.env_steps:,}", result.start,
                 "unknown" if bounds is None else f"{evaluator.optimum:.4f}", result.grid_mean,
                 "?" if result.wrong_states is None else result.wrong_states,
                 "?" if result.grid_wrong_states is None else result.grid_wrong_states,
                 f"{result.value_ratio:.2f}" if math.isfinite(result.value_ratio) else "?",
                 result.seconds)

    def certify(snapshot, state_then) -> None:
        """Certify ``snapshot`` here and now, or hand it to the background process (entered
        when it comes back, a later callback); ``state_then()``: the learner as it was read."""
        if background is None:
            enter(evaluator.certify(snapshot), state_then)
            return
        for result, state in background.submit(snapshot, keep=state_then()):
            enter(result, lambda state=state: state)

    def evaluate(current) -> None:
        """Certify the learner's strategy now (a copy of its state travels with a snapshot
        certified in the background, since learning goes on meanwhile)."""
        certify(evaluator.snapshot(current, env),
                lambda: checkpoint_state(current, env, frozen=background is not None))

    def collect(wait: bool = False) -> None:
        """Enter what the background process has certified (with ``wait``: everything)."""
        if background is not None:
            for result, state in background.finished(wait):
                enter(result, lambda state=state: state)

    def on_iteration(current, stats: dict) -> bool:
        """Every ``train.log_every`` iterations: log, maybe evaluate and checkpoint; False
        stops the learner."""
        nonlocal next_eval, last_checkpoint
        step, q_value = current.env_steps, q_start(current)
        sps = scalars.iteration(step, stats, q_value)
        learning = stats.get("gradient_steps", 1) > 0  # deep's loss is nan until it learns
        if stop_rule.diverges(step, stats["td_loss"], q_value, learning):
            return False
        collect()
        if step >= next_eval:
            evaluate(current)
            while next_eval <= step:  # one evaluation per callback, never falling behind
                next_eval += int(cfg.train.eval_every)
        progress.update(step, SPS=sps, epsilon=stats["epsilon"], q_start=q_value,
                        certified=record.history[-1]["certified_probability"] if record.history
                        else float("nan"), best=max(record.best["certified_probability"], 0))
        if time.perf_counter() - last_checkpoint >= float(cfg.train.checkpoint_every_s):
            # no waiting for a certification in flight (at N = 20 one takes minutes): it
            # travels in the checkpoint and a resumed run certifies it first
            checkpoint(out_dir / "checkpoint.pt", checkpoint_state(current, env),
                       pending=None if background is None else background.in_flight())
            last_checkpoint = time.perf_counter()
        return stop_rule.within_budget(step)

    progress = Progress(run.config.total_steps, learner.env_steps,
                        every_s=float(cfg.train.progress_every_s))
    startup_seconds = time.perf_counter() - started
    learning_started = time.perf_counter()
    background = (BackgroundCertifier(evaluator) if certify_in_background(cfg, product)
                  else None)
    for snapshot, state in [] if run.saved is None else run.saved.get("pending", []):
        certify(snapshot, lambda state=state: state)  # what the checkpoint had in flight, first
    try:
        with stop_rule.installed():
            try:
                learner.learn(env, on_iteration, log_every=int(cfg.train.log_every),
                              stop=stop_rule.signalled)
            finally:
                progress.close()
        collect(wait=True)
    finally:
        if background is not None:
            background.close()
    interrupted = stop_rule.signal is not None
    if interrupted:
        log.warning("interrupted at %d env steps: saving the checkpoint, certifying the "
                    "strategy and writing the results", learner.env_steps)
    if stop_rule.diverged is None:  # a diverged learner must not overwrite the last good one
        checkpoint(out_dir / "checkpoint.pt", checkpoint_state(learner, env))
    else:
        stop_rule.diverged += f"; {out_dir / 'checkpoint.pt'} keeps the last good state"
        log.error(stop_rule.diverged)
    seconds = learning_seconds + time.perf_counter() - learning_started
    final_check = None
    if cfg.train.final_check and evaluator.tolerance == 0:  # model-free: the simulator's plays
        final_check = configured_final_check(cfg, learner, env, product,
                                             run.config.episode_length)
        log.info("final check: %s", final_check.summary())
        evaluator.tolerance = final_check.tolerance
    final = evaluator(learner, env)  # the final strategy counts: certified here, now
    if (not record.history or record.history[-1]["env_steps"] != learner.env_steps
            or evaluator.tolerance != float(cfg.train.tolerance)):  # a mixed one: entered too
        enter(final, lambda: checkpoint_state(learner, env))
    result = {
        "agent": cfg.agent.name,
        "configured_discounts_optimal": None if bounds is None else configured_discounts_check(
            run.setup.grid, bounds, float(cfg.solve.tolerance)),
        "env_steps": learner.env_steps,
        "seconds": seconds,
        "sps": learner.env_steps / max(seconds, 1e-9),
        "startup_seconds": startup_seconds,
        "finished": learner.env_steps >= run.config.total_steps,
        "interrupted": interrupted,
        "signal": stop_rule.signal,
        "diverged": stop_rule.diverged,
        "discounts": dict(zip(("gamma_c", "gamma_b", "gamma"), run.setup.discounts.as_tuple())),
        "start": {"certified_probability": final.start, "optimum_lower": evaluator.optimum,
                  "optimum_upper": (float("nan") if bounds is None
                                    else float(bounds.upper[bounds.product.start])),
                  "q_value": q_start(learner)},
        "best": record.best,
        "strategy": {"tolerance": evaluator.tolerance,
                     "final_check": None if final_check is None else final_check.as_dict(),
                     "wrong_states": final.wrong_states,
                     "grid_wrong_states": final.grid_wrong_states,
                     "worst_gap": final.worst_gap, "value_ratio": final.value_ratio,
                     "mixed_certified_probability": final.mixed},
        "grid": {"certified_probability": final.grid, "optimum_lower": evaluator.optimum_grid,
                 "certified_mean": final.grid_mean, "optimum_mean": evaluator.optimum_grid_mean},
        "history": record.history,
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    write_json(out_dir / "train_result.json", finite_or_none(result))
    hparams = {f"agent.{k}": ("null" if v is None else v) for k, v in asdict(run.config).items()}
    hparams.update({"seed": int(cfg.seed), **{f"discounts.{k}": v
                                               for k, v in result["discounts"].items()}})
    scalars.hparams(hparams, {"final/certified_probability": final.start,
                              "final/best_certified_probability":
                                  record.best["certified_probability"]})
    scalars.close()
    return result
