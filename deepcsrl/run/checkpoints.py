"""Checkpoints and run dirs: what a checkpoint holds, what identifies a run, and which run dir a
start may use.

A checkpoint (``checkpoint.pt``, ``best_checkpoint.pt``) is written atomically (a crash leaves the
previous one) and holds the learner's state, the environment's state and generator, the run's
identity (:func:`run_identity`) and whatever the train loop adds (history, best, next evaluation,
learning seconds, the run dir's ``.hydra`` files). :func:`load_checkpoint` refuses another run's.
"""

from __future__ import annotations

import contextlib
import copy
import os
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from deepcsrl.envs import BatchedProductEnv
from deepcsrl.experiment import ConfigError
from deepcsrl.io import write_atomic

CHECKPOINT_VERSION = 3


def checkpoint_state(learner, env: BatchedProductEnv, frozen: bool = False) -> dict:
    """What a checkpoint holds of the learner and the environment; ``frozen``: copied, so that
    it stays as it is now while learning goes on (e.g. until its evaluation comes back)."""
    state = {
        "version": CHECKPOINT_VERSION,
        "learner": learner.state_dict(),
        "env_state": env.state.cpu(),
        "env_elapsed": env.elapsed.cpu(),
        "generator": env.generator.get_state(),
    }
    return copy.deepcopy(state) if frozen else state


def save_checkpoint(path: Path, learner, env: BatchedProductEnv, extra: dict) -> None:
    write_checkpoint(path, checkpoint_state(learner, env), extra)


def write_checkpoint(path: Path, state: dict, extra: dict) -> None:
    """Write :func:`checkpoint_state`'s ``state`` and the train loop's ``extra``, atomically."""
    state = {**state, **extra}
    write_atomic(path, lambda temporary: torch.save(state, temporary))


RUN_IDENTITY_AGENT_KEYS = ("name", "num_envs", "hidden", "layers", "layer_norm", "encoding",
                           "buffer_size", "average_horizon", "average_from")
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


def hydra_files(out_dir: Path) -> dict[str, str]:
    """The run dir's ``.hydra/*.yaml`` (what Hydra wrote at the run's start), by name."""
    folder = out_dir / ".hydra"
    return {f.name: f.read_text() for f in sorted(folder.glob("*.yaml"))} if folder.is_dir() else {}


def _restore_hydra_files(out_dir: Path) -> None:
    """Put back the ``.hydra`` files of the run a refused start would have mislabeled, from the
    dir's checkpoint (nothing when there is none or it cannot be read)."""
    with contextlib.suppress(Exception):
        saved = torch.load(out_dir / "checkpoint.pt", weights_only=False, map_location="cpu")
        for name, text in (saved or {}).get("hydra_files", {}).items():
            write_atomic(out_dir / ".hydra" / name, lambda temporary, t=text: Path(temporary)
                         .write_text(t))


LOCK_NAME = ".train.lock"


@contextlib.contextmanager
def run_dir_lock(out_dir: Path):
    """Hold ``out_dir/.train.lock`` while a train command uses the dir, so that a second command
    started in the same dir (the same ``hydra.run.dir`` twice, before the first has written a
    checkpoint) is refused at once instead of both writing one run's files (the refused start
    puts back the ``.hydra`` files Hydra rewrote for it, from the checkpoint, once there is
    one). An advisory ``flock``, released when this process ends however it ends; the file is
    removed on the way out (so a failed start still leaves no run dir). Where ``fcntl`` is
    missing (Windows): no lock."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / LOCK_NAME
    handle = path.open("a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        _restore_hydra_files(out_dir)  # Hydra rewrote .hydra/ for this start: undo it
        raise ConfigError(f"{out_dir} is in use by a train command running now ({holder}); "
                          "wait for it, or choose another hydra.run.dir") from None
    try:
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}\n")
        handle.flush()
        yield
    finally:
        path.unlink(missing_ok=True)  # removed before it is released
        handle.close()


def check_run_dir(cfg: DictConfig, out_dir: Path) -> dict | None:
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
            _restore_hydra_files(out_dir)
            raise
    held = [name for name in ("train_result.json", "checkpoint.pt")
            if (out_dir / name).exists()]
    if held and not cfg.train.overwrite:
        _restore_hydra_files(out_dir)
        raise ConfigError(f"{out_dir} already holds a run ({held[0]}): continue it with "
                          f"train.resume=true, replace it with train.overwrite=true, or choose "
                          f"another hydra.run.dir")
    return None
