"""The train command's work: build from a config, learn, certify the greedy strategy every
``train.eval_every`` steps with the exact module, log to TensorBoard, checkpoint, write results.

Files in the run directory:

* ``tensorboard/``: ``losses/td_loss``, ``charts/epsilon``, ``charts/alpha`` (tabular) or
  ``charts/learning_rate`` and ``charts/gradient_steps`` (deep), ``charts/SPS``,
  ``charts/q_start``, ``eval/certified_probability`` (at the start state),
  ``eval/best_certified_probability``, ``eval/certified_grid_mean``, ``eval/wrong_states`` and
  ``eval/worst_gap`` (the greedy strategy against the exact discounted game), ``eval/seconds``
  (the certification's wall time),
  ``eval/mixed_certified_probability/tolerance_τ``, the strategy figure at every evaluation, and
  the hyper-parameters.
* ``checkpoint.pt`` (latest, atomic: learner state, env state, generators, history) and
  ``best_checkpoint.pt`` (best certified at the start).

* ``curve.png`` (certified probability at every evaluation so far) and ``strategy.png`` (the
  latest evaluated strategy), ``train_result.json`` at the end.

The agents (``AGENTS``) share this loop: each has a config dataclass and a training function
that calls back every ``train.log_every`` iterations and checks a stop flag after every
iteration; learners expose ``env_steps``, ``q_values(states)``, ``strategy(env, tolerance)`` and
``state_dict()`` / ``load_state_dict()``. A run's identity (:func:`run_identity`) travels in its
checkpoints; :func:`load_checkpoint` refuses another run's.

Core packages never import this module.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import certified_probability, optimum_bounds
from deepcsrl.exact import q_values as exact_q_values
from deepcsrl.exact.diagnose import diagnose_strategy
from deepcsrl.experiment import (
    ConfigError,
    build_setup,
    configured_discounts_check,
    discount_schedule,
    grid_table,
)
from deepcsrl.io import write_atomic, write_json
from deepcsrl.learn.deep import DeepConfig, DeepLearner, train_deep
from deepcsrl.learn.networks import grid_game_features, one_hot_game_features
from deepcsrl.learn.tabular import TabularConfig, TabularLearner, train_tabular
from deepcsrl.options import build_config, check_range, check_ranges, coerce
from deepcsrl.product import build_product
from deepcsrl.run.progress import Progress

log = logging.getLogger(__name__)

CHECKPOINT_VERSION = 3

# agent name -> (its config dataclass, its training function)
AGENTS = {"tabular": (TabularConfig, train_tabular), "deep": (DeepConfig, train_deep)}
ENCODINGS = ("one_hot", "grid")


def _agent_config(agent: DictConfig):
    if agent.name not in AGENTS:
        raise ConfigError(f"unknown agent={agent.name!r}; available: {sorted(AGENTS)}")
    config_type = AGENTS[agent.name][0]
    fields = config_type.__dataclass_fields__
    # read elsewhere: name, eval_every (train.eval_every's default), encoding (_new_learner)
    extra = {"name", "eval_every"} | ({"encoding"} if agent.name == "deep" else set())
    unknown = sorted(set(agent) - set(fields) - extra)
    if unknown:
        raise ConfigError(f"unknown agent.{unknown[0]} for agent={agent.name}; known: "
                          f"{sorted(fields)}")
    try:
        return build_config(config_type, {k: v for k, v in agent.items() if k in fields},
                            "agent")
    except ValueError as error:
        raise ConfigError(f"agent={agent.name}: {error}") from None


TRAIN_RANGES = {"train.eval_every": (1, None, "[]"), "train.log_every": (1, None, "[]"),
                "train.checkpoint_every_s": (0, None, "()"), "train.tolerance": (0, 1, "[)"),
                "train.progress_every_s": (0, None, "()"),
                "train.stop_after_steps": (1, None, "[]"), "threads": (1, None, "[]")}
"""Allowed values of the train command's own options (None allowed where it is a default)."""
TRAIN_TYPES = {"seed": int, "train.eval_every": int, "train.log_every": int,
               "train.checkpoint_every_s": float, "train.tolerance": float,
               "train.progress_every_s": float,
               "train.stop_after_steps": int | None, "threads": int | None,
               "train.resume": bool, "train.overwrite": bool, "train.figure_every_eval": bool,
               "device": str}


def check_train_options(cfg: DictConfig) -> None:
    """Every option of the train command outside ``agent``: types, ranges, device, tolerances."""
    try:
        values = {key: coerce(key, OmegaConf.select(cfg, key), annotation)
                  for key, annotation in TRAIN_TYPES.items()}
        check_ranges(values, TRAIN_RANGES)
        for tau in cfg.train.report_tolerances:
            check_range("train.report_tolerances", coerce("train.report_tolerances", tau, float),
                        0, 1, "()")
    except ValueError as error:
        raise ConfigError(str(error)) from None
    try:
        torch.device(cfg.device)
    except RuntimeError:
        raise ConfigError(f"device={cfg.device!r} is not a torch device (use cpu or cuda)"
                          ) from None


def _new_learner(cfg: DictConfig, config, env: BatchedProductEnv, setup):
    if cfg.agent.name == "tabular":
        return TabularLearner.fresh(env, config)
    encoding = cfg.agent.get("encoding", "one_hot")
    if encoding not in ENCODINGS:
        raise ConfigError(f"agent.encoding={encoding!r} is not one of {ENCODINGS}")
    features = (grid_game_features(setup.grid.robot_cell, setup.grid.adversary_cell)
                if encoding == "grid" else one_hot_game_features(setup.game.num_states))
    return DeepLearner(env, config, features, seed=int(cfg.seed))


def _grid_mean(table) -> float:
    values = [v for row in table for v in row if v is not None]
    return float(np.mean(values)) if values else float("nan")


def _save_checkpoint(path: Path, learner, env: BatchedProductEnv, extra: dict) -> None:
    state = {
        "version": CHECKPOINT_VERSION,
        "learner": learner.state_dict(),
        "env_state": env.state.cpu(),
        "env_elapsed": env.elapsed.cpu(),
        "generator": env.generator.get_state(),
        **extra,
    }
    write_atomic(path, lambda temporary: torch.save(state, temporary))


class StopRequest:
    """Ctrl-C (SIGINT) and SIGTERM set a flag instead of raising in the middle of an update; the
    learner stops at the end of its current iteration, so the checkpoint then written continues
    bit for bit. ``signal`` is the number of the first signal received (None if none)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __bool__(self) -> bool:
        return self.signal is not None

    @contextlib.contextmanager
    def installed(self):
        """Catch the signals while the block runs (main thread only; elsewhere nothing)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return

        def request(signum, frame):
            if self.signal is not None:  # a second Ctrl-C: stop now
                raise KeyboardInterrupt
            self.signal = signum
            log.warning("signal %d: stopping at the end of this iteration (again to abort)",
                        signum)

        previous = {sig: signal.signal(sig, request) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


def _finite_or_none(value):
    """JSON has no nan/inf: non-finite numbers (a diverged run's values) become null."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


RUN_IDENTITY_AGENT_KEYS = ("name", "num_envs", "hidden", "layers", "encoding", "buffer_size")
"""Agent options that define a run's learner: a checkpoint cannot continue under others."""


def run_identity(cfg: DictConfig) -> dict:
    """What defines a run (game, formula, discounts, automaton/product limits, agent and its
    shape-defining options), flattened to ``{"game.map": ..., "agent.hidden": ...}``."""
    identity = {}
    for section in ("game", "spec", "discounts"):
        for key, value in OmegaConf.to_container(cfg[section], resolve=True).items():
            identity[f"{section}.{key}"] = value
    for key in RUN_IDENTITY_AGENT_KEYS:
        if key in cfg.agent:
            identity[f"agent.{key}"] = cfg.agent[key]
    return identity


def load_checkpoint(path: Path, cfg: DictConfig) -> dict:
    """Read a checkpoint on the CPU (generator states must stay there), refusing one that is
    unreadable or that another run wrote, with one line naming the file or the first key that
    differs."""
    try:
        saved = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as error:  # truncated, empty, not a checkpoint at all
        raise ConfigError(f"{path} is not a readable checkpoint ({type(error).__name__}: "
                          f"{error}); {path.parent / 'best_checkpoint.pt'} may still be good"
                          ) from None
    if not isinstance(saved, dict) or saved.get("version") != CHECKPOINT_VERSION:
        version = saved.get("version") if isinstance(saved, dict) else None
        raise ConfigError(f"{path} has checkpoint version {version}; this deepcsrl writes "
                          f"version {CHECKPOINT_VERSION}")
    ours, theirs = run_identity(cfg), saved.get("identity", {})
    for key in sorted(set(ours) | set(theirs), key=lambda k: (k != "agent.name", k)):
        if ours.get(key) != theirs.get(key):
            raise ConfigError(f"{path} belongs to another run: {key}={theirs.get(key)!r} there, "
                              f"{ours.get(key)!r} here (resume with the run's own settings)")
    return saved


def _hydra_files(out_dir: Path) -> dict[str, str]:
    """The run dir's ``.hydra/*.yaml`` (what Hydra wrote at the run's start), by name."""
    folder = out_dir / ".hydra"
    return {f.name: f.read_text() for f in sorted(folder.glob("*.yaml"))} if folder.is_dir() else {}


def _restore_hydra_files(out_dir: Path, saved: dict | None) -> None:
    """Put back the ``.hydra`` files of the run a refused start would have mislabeled."""
    for name, text in (saved or {}).get("hydra_files", {}).items():
        write_atomic(out_dir / ".hydra" / name, lambda temporary, t=text: Path(temporary)
                     .write_text(t))


def _check_run_dir(cfg: DictConfig, out_dir: Path) -> dict | None:
    """The checkpoint to resume from (``train.resume=true``), or None for a fresh run; refuses a
    fresh run in a dir that holds another run's results (unless ``train.overwrite=true``) and a
    resume that would continue another run, restoring the dir's own ``.hydra`` files."""
    checkpoint = out_dir / "checkpoint.pt"
    if cfg.train.resume:
        if not checkpoint.exists():
            raise ConfigError(f"train.resume=true but there is no {checkpoint}")
        try:
            return load_checkpoint(checkpoint, cfg)
        except ConfigError:
            with contextlib.suppress(Exception):
                _restore_hydra_files(out_dir, torch.load(checkpoint, weights_only=False,
                                                         map_location="cpu"))
            raise
    held = [name for name in ("train_result.json", "checkpoint.pt")
            if (out_dir / name).exists()]
    if held and not cfg.train.overwrite:
        with contextlib.suppress(Exception):
            _restore_hydra_files(out_dir, torch.load(checkpoint, weights_only=False,
                                                     map_location="cpu"))
        raise ConfigError(f"{out_dir} already holds a run ({held[0]}): continue it with "
                          f"train.resume=true, replace it with train.overwrite=true, or choose "
                          f"another hydra.run.dir")
    return None


def train(cfg: DictConfig, out_dir: str | Path) -> dict:
    """Run the configured experiment's learner; returns what ``train_result.json`` holds."""
    from torch.utils.tensorboard import SummaryWriter

    from deepcsrl.viz import plot_grid_strategy, plot_run_curve

    out_dir = Path(out_dir)
    started = time.perf_counter()
    check_train_options(cfg)
    torch.manual_seed(int(cfg.seed))
    if cfg.get("threads") is not None:
        torch.set_num_threads(int(cfg.threads))
    device = torch.device(cfg.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available; use device=cpu")
    config = _agent_config(cfg.agent)
    train_agent = AGENTS[cfg.agent.name][1]
    checkpoint_path, best_path = out_dir / "checkpoint.pt", out_dir / "best_checkpoint.pt"
    saved = _check_run_dir(cfg, out_dir)  # before any solving: refuse the wrong run dir at once
    setup = build_setup(cfg)
    product = build_product(setup.game, setup.automaton, setup.discounts,
                            max_states=setup.max_product_states)
    # the exact optimum, to judge the learned strategy against
    bounds = optimum_bounds(setup.game, setup.automaton, discount_schedule(cfg),
                            max_states=setup.max_product_states,
                            tolerance=float(cfg.solve.tolerance))
    optimum_grid = grid_table(setup.grid, bounds.product, bounds.lower)
    env = BatchedProductEnv(product, config.num_envs, config.episode_length, random_start=True,
                            device=device, seed=int(cfg.seed))

    learner = _new_learner(cfg, config, env, setup)
    env.reset()
    best = {"certified_probability": -1.0, "env_steps": 0}
    next_eval = int(cfg.train.eval_every)
    history: list[dict] = []
    learning_seconds = 0.0  # over every process of the run
    hydra_files = _hydra_files(out_dir)
    if saved is not None:
        learner.load_state_dict(saved["learner"])
        env.state, env.elapsed = saved["env_state"].to(device), saved["env_elapsed"].to(device)
        env.generator.set_state(saved["generator"])
        best, next_eval, history = saved["best"], saved["next_eval"], saved["history"]
        learning_seconds, hydra_files = saved["learning_seconds"], saved["hydra_files"]
        log.info("resumed from %s at %d env steps", checkpoint_path, learner.env_steps)

    writer = SummaryWriter(str(out_dir / "tensorboard"))
    last = {"time": time.perf_counter(), "steps": learner.env_steps,
            "checkpoint": time.perf_counter()}
    latest = {"certified": float("nan")}
    stop_after = cfg.train.stop_after_steps

    def q_start(current) -> float:
        q = current.q_values(torch.tensor([product.start], device=device))[0]
        return float(q[env.action_mask[product.start]].max())

    tolerance = float(cfg.train.tolerance)
    exact_q = exact_q_values(bounds.product, bounds.attempts[0].solution.values)

    def evaluate(current) -> dict:
        """Certify the run's strategy (greedy, or tolerance-mixed with train.tolerance > 0),
        diagnose the greedy one against the exact discounted game, and certify the mixed
        strategy at each of train.report_tolerances."""
        greedy = current.strategy(env)
        strategy = current.strategy(env, tolerance) if tolerance > 0 else greedy
        certified = certified_probability(product, strategy)
        table = grid_table(setup.grid, product, certified)
        diagnosis = diagnose_strategy(product, greedy, exact_q)
        mixed = {str(tau): float(certified_probability(product, current.strategy(env, tau))[
            product.start]) for tau in cfg.train.report_tolerances}
        return {"env_steps": current.env_steps, "strategy": strategy, "certified": certified,
                "start": float(certified[product.start]), "grid": table,
                "grid_mean": _grid_mean(table), "wrong_states": diagnosis.wrong_states,
                "worst_gap": diagnosis.worst_gap, "mixed": mixed}

    def draw_strategy(result: dict, to_tensorboard: bool) -> None:
        """``strategy.png`` of an evaluation (a mixed strategy drawn by its most likely action),
        and the same picture in TensorBoard."""
        figure = out_dir / "strategy.png"
        shown = result["strategy"]
        shown = shown.argmax(axis=1) if shown.ndim == 2 else shown
        optimum = float(bounds.lower[bounds.product.start])
        plot_grid_strategy(setup.grid, product, shown, result["certified"], figure,
                           title=f"{cfg.agent.name} after {result['env_steps']:,} steps: "
                                 f"certified {result['start']:.4f} (optimum {optimum:.4f})")
        if to_tensorboard:
            import matplotlib.image

            writer.add_image("eval/strategy", matplotlib.image.imread(figure)[..., :3],
                             result["env_steps"], dataformats="HWC")

    def draw_curve() -> None:
        """``curve.png``: the certified probabilities of every evaluation so far."""
        plot_run_curve(history, float(bounds.lower[bounds.product.start]),
                       _grid_mean(optimum_grid), out_dir / "curve.png",
                       title=f"{cfg.agent.name}, seed {cfg.seed}")

    def record(result: dict, current, save_best: bool = True) -> None:
        """An evaluation enters ``history``; the best one so far also ``best`` and
        ``best_checkpoint.pt``."""
        nonlocal best
        history.append({"env_steps": result["env_steps"],
                        "certified_probability": result["start"],
                        "certified_grid_mean": result["grid_mean"],
                        "wrong_states": result["wrong_states"], "worst_gap": result["worst_gap"],
                        "mixed_certified_probability": result["mixed"]})
        if save_best and result["start"] > best["certified_probability"]:
            best = {"certified_probability": result["start"], "env_steps": result["env_steps"],
                    "certified_grid_mean": result["grid_mean"]}
            _save_checkpoint(best_path, current, env, checkpoint_extra())

    def checkpoint_extra() -> dict:
        return {"agent": cfg.agent.name, "identity": run_identity(cfg), "best": best,
                "next_eval": next_eval, "history": history, "hydra_files": hydra_files,
                "learning_seconds": learning_seconds + time.perf_counter() - learning_started}

    def on_iteration(current, stats: dict) -> bool:
        nonlocal next_eval, diverged
        now = time.perf_counter()
        sps = (current.env_steps - last["steps"]) / max(now - last["time"], 1e-9)
        last.update(time=now, steps=current.env_steps)
        step = current.env_steps
        writer.add_scalar("losses/td_loss", stats["td_loss"], step)
        writer.add_scalar("charts/epsilon", stats["epsilon"], step)
        for name in ("alpha", "learning_rate", "gradient_steps"):
            if name in stats:
                writer.add_scalar(f"charts/{name}", stats[name], step)
        writer.add_scalar("charts/SPS", sps, step)
        writer.add_scalar("charts/q_start", q_value := q_start(current), step)
        learning = stats.get("gradient_steps", 1) > 0  # deep's loss is nan until it learns
        if (learning and not np.isfinite(stats["td_loss"])) or not np.isfinite(q_value):
            diverged = (f"the values diverged by {step:,} env steps (td_loss={stats['td_loss']}, "
                        f"Q at the start={q_value}): the step size (alpha or learning_rate) is "
                        f"likely too large; {checkpoint_path} keeps the last good state")
            return False
        if step >= next_eval:
            evaluation_started = time.perf_counter()
            result = evaluate(current)
            evaluation_seconds = time.perf_counter() - evaluation_started
            writer.add_scalar("eval/seconds", evaluation_seconds, step)
            log.info("evaluation at %s env steps: certified %.4f at the start (optimum %.4f), "
                     "grid mean %.4f, %d wrong states (%.1f s)", f"{step:,}", result["start"],
                     float(bounds.lower[bounds.product.start]), result["grid_mean"],
                     result["wrong_states"], evaluation_seconds)
            latest["certified"] = result["start"]
            record(result, current)
            writer.add_scalar("eval/certified_probability", result["start"], step)
            writer.add_scalar("eval/certified_grid_mean", result["grid_mean"], step)
            writer.add_scalar("eval/wrong_states", result["wrong_states"], step)
            writer.add_scalar("eval/worst_gap", result["worst_gap"], step)
            for tau, value in result["mixed"].items():
                writer.add_scalar(f"eval/mixed_certified_probability/tolerance_{tau}", value,
                                  step)
            writer.add_scalar("eval/best_certified_probability", best["certified_probability"],
                              step)
            if cfg.train.figure_every_eval:
                draw_strategy(result, to_tensorboard=True)
            draw_curve()
            while next_eval <= step:  # one evaluation per callback, never falling behind
                next_eval += int(cfg.train.eval_every)
        progress.update(step, SPS=sps, epsilon=stats["epsilon"], q_start=q_value,
                        certified=latest["certified"], best=max(best["certified_probability"], 0))
        if now - last["checkpoint"] >= float(cfg.train.checkpoint_every_s):
            _save_checkpoint(checkpoint_path, current, env, checkpoint_extra())
            last["checkpoint"] = now
        return stop_after is None or step < int(stop_after)

    diverged: str | None = None
    stop = StopRequest()
    startup_seconds = time.perf_counter() - started
    learning_started = time.perf_counter()
    progress = Progress(config.total_steps, learner.env_steps,
                        every_s=float(cfg.train.progress_every_s))
    with stop.installed():
        try:
            train_agent(env, config, learner, on_iteration, log_every=int(cfg.train.log_every),
                        stop=lambda: bool(stop))
        finally:
            progress.close()
    interrupted = bool(stop)
    if interrupted:
        log.warning("interrupted at %d env steps: saving the checkpoint, certifying the "
                    "strategy and writing the results", learner.env_steps)
    if diverged is None:  # a diverged learner must not overwrite the last good checkpoint
        _save_checkpoint(checkpoint_path, learner, env, checkpoint_extra())
    else:
        log.error(diverged)
    seconds = learning_seconds + time.perf_counter() - learning_started
    final = evaluate(learner)
    if not history or history[-1]["env_steps"] != learner.env_steps:  # the final strategy counts
        record(final, learner, save_best=diverged is None)
    result = {
        "agent": cfg.agent.name,
        "configured_discounts_optimal": configured_discounts_check(
            setup.grid, bounds, float(cfg.solve.tolerance)),
        "env_steps": learner.env_steps,
        "seconds": seconds,
        "sps": learner.env_steps / max(seconds, 1e-9),
        "startup_seconds": startup_seconds,
        "finished": learner.env_steps >= config.total_steps,
        "interrupted": interrupted,
        "signal": stop.signal,
        "diverged": diverged,
        "discounts": dict(zip(("gamma_c", "gamma_b", "gamma"), setup.discounts.as_tuple())),
        "start": {
            "certified_probability": final["start"],
            "optimum_lower": float(bounds.lower[bounds.product.start]),
            "optimum_upper": float(bounds.upper[bounds.product.start]),
            "q_value": q_start(learner),
        },
        "best": best,
        "strategy": {"tolerance": tolerance, "wrong_states": final["wrong_states"],
                     "worst_gap": final["worst_gap"],
                     "mixed_certified_probability": final["mixed"]},
        "grid": {"certified_probability": final["grid"], "optimum_lower": optimum_grid,
                 "certified_mean": final["grid_mean"], "optimum_mean": _grid_mean(optimum_grid)},
        "history": history,
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    write_json(out_dir / "train_result.json", _finite_or_none(result))
    draw_strategy(final, to_tensorboard=bool(cfg.train.figure_every_eval))
    draw_curve()
    hparams = {f"agent.{k}": ("null" if v is None else v) for k, v in asdict(config).items()}
    hparams.update({"seed": int(cfg.seed), **{f"discounts.{k}": v
                                               for k, v in result["discounts"].items()}})
    writer.add_hparams(hparams, {"final/certified_probability": final["start"],
                                 "final/best_certified_probability": best["certified_probability"]},
                       run_name=".")
    writer.close()
    return result
