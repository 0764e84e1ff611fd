"""Building a run from a Hydra config: the checks of every train option, the agent's config
dataclass, and a fresh learner."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from deepcsrl.configs.schema import AGENTS, RUN_OPTIONS
from deepcsrl.envs import BatchedProductEnv
from deepcsrl.exact import OptimumBounds
from deepcsrl.experiment import ConfigError, Setup, build_setup, evaluated_states, optimum
from deepcsrl.learn import Learner
from deepcsrl.learn.deep import DeepConfig, DeepLearner
from deepcsrl.learn.final_check import FinalCheck, check_final_strategy
from deepcsrl.learn.networks import (
    grid_game_features,
    one_hot_game_features,
    product_features,
    product_state_features,
    relative_grid_features,
)
from deepcsrl.learn.tabular import TabularConfig, TabularLearner
from deepcsrl.options import build_config, check_range, check_ranges, coerce
from deepcsrl.product import ProductError, ProductGame, build_product
from deepcsrl.run.checkpoints import check_run_dir

log = logging.getLogger("deepcsrl.training")

GRID_ENCODINGS = {"grid": grid_game_features, "grid_relative": relative_grid_features}
"""Encodings whose game features are read from the agents' cells."""
ENCODINGS = ("one_hot", *GRID_ENCODINGS, "product")
OPTIMUM_CHOICES = ("solve", "skip")


def agent_config(agent: DictConfig):
    """The agent's config dataclass from ``cfg.agent``, every option checked (type, range,
    unknown names: Hydra refuses ``agent.nonsense=1`` itself, this ``+agent.nonsense=1``)."""
    if agent.name not in AGENTS:
        raise ConfigError(f"unknown agent={agent.name!r}; available: {sorted(AGENTS)}")
    config_type = AGENTS[agent.name]
    fields = config_type.__dataclass_fields__
    extra = {"name", *RUN_OPTIONS[agent.name]}  # read by the run layer, not the learner
    unknown = sorted(set(agent) - set(fields) - extra)
    if unknown:
        raise ConfigError(f"unknown agent.{unknown[0]} for agent={agent.name}; known: "
                          f"{sorted(fields)}")
    if "encoding" in agent and agent.encoding not in ENCODINGS:  # before any solving
        raise ConfigError(f"agent.encoding={agent.encoding!r} is not one of {ENCODINGS}")
    try:
        return build_config(config_type, {k: v for k, v in agent.items() if k in fields},
                            "agent")
    except ValueError as error:
        raise ConfigError(f"agent={agent.name}: {error}") from None


TRAIN_RANGES = {"train.eval_every": (1, None, "[]"), "train.log_every": (1, None, "[]"),
                "train.checkpoint_every_s": (0, None, "()"), "train.tolerance": (0, 1, "[)"),
                "train.progress_every_s": (0, None, "()"),
                "train.stop_after_steps": (1, None, "[]"), "threads": (1, None, "[]"),
                "train.final_check_plays": (2, None, "[]")}
"""Allowed values of the train command's own options (None allowed where it is a default)."""
TRAIN_TYPES = {"seed": int, "train.eval_every": int, "train.log_every": int,
               "train.checkpoint_every_s": float, "train.tolerance": float,
               "train.progress_every_s": float,
               "train.stop_after_steps": int | None, "threads": int | None,
               "train.resume": bool, "train.overwrite": bool, "train.figure_every_eval": bool,
               "train.final_check": bool, "train.final_check_plays": int,
               "device": str}


def check_train_options(cfg: DictConfig) -> None:
    """Every option of the train command outside ``agent``: types, ranges, device, tolerances."""
    try:
        values = {key: coerce(key, OmegaConf.select(cfg, key), annotation)
                  for key, annotation in TRAIN_TYPES.items()}
        check_ranges(values, TRAIN_RANGES)
        for key in ("train.report_tolerances", "train.final_check_tolerances"):
            listed = OmegaConf.select(cfg, key)
            if not OmegaConf.is_list(listed):
                raise ValueError(f"{key} must be a list of tolerances, e.g. [0.01], "
                                 f"got {listed!r}")
            for tau in listed:
                check_range(key, coerce(key, tau, float), 0, 1, "()")
    except ValueError as error:
        raise ConfigError(str(error)) from None
    background = cfg.train.get("background_certification", "auto")
    if background not in ("auto", True, False):
        raise ConfigError(f"train.background_certification={background!r} is not one of "
                          "auto, true, false")
    if cfg.train.get("optimum", "solve") not in OPTIMUM_CHOICES:
        raise ConfigError(f"train.optimum={cfg.train.optimum!r} is not one of {OPTIMUM_CHOICES}")
    try:
        torch.device(cfg.device)
    except RuntimeError:
        raise ConfigError(f"device={cfg.device!r} is not a torch device (use cpu or cuda)"
                          ) from None


def network_features(cfg: DictConfig, env: BatchedProductEnv, setup: Setup) -> torch.Tensor:
    """``int64 [P, F]``: the categorical features of every product state that ``agent.encoding``
    names (see :class:`~deepcsrl.learn.networks.QNetwork`)."""
    encoding = cfg.agent.get("encoding", "one_hot")  # checked by agent_config
    if encoding == "product":
        return product_state_features(env)
    factored = GRID_ENCODINGS.get(encoding)
    if factored is not None:
        return product_features(env, factored(setup.grid.robot_cell, setup.grid.adversary_cell))
    return product_features(env, one_hot_game_features(setup.game.num_states))


def new_learner(cfg: DictConfig, config, env: BatchedProductEnv, setup: Setup):
    if cfg.agent.name == "tabular":
        return TabularLearner.fresh(env, config)
    return DeepLearner(env, config, network_features(cfg, env, setup), seed=int(cfg.seed))


@dataclass
class Run:
    """What a train run is built from its config: the agent's config dataclass, the model side
    (setup, the product learned on, at the configured discounts, and the optimum's bounds, None
    with ``train.optimum=skip``), the environment and the learner (both restored when resuming),
    and the checkpoint resumed from (``saved``, or None)."""

    config: TabularConfig | DeepConfig
    setup: Setup
    product: ProductGame
    bounds: OptimumBounds | None
    env: BatchedProductEnv
    learner: Learner
    saved: dict | None


def build_run(cfg: DictConfig, out_dir: Path) -> Run:
    """Check every option, refuse a wrong run dir (before any solving), build the experiment,
    solve for the optimum, and make the environment and the learner (restored from the run dir's
    checkpoint with ``train.resume=true``). Bad input raises
    :class:`~deepcsrl.experiment.ConfigError` naming it."""
    check_train_options(cfg)
    torch.manual_seed(int(cfg.seed))
    if cfg.get("threads") is not None:
        torch.set_num_threads(int(cfg.threads))
    device = torch.device(cfg.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError("device=cuda but no CUDA device is available; use device=cpu")
    config = agent_config(cfg.agent)
    saved = check_run_dir(cfg, out_dir)
    setup = build_setup(cfg)
    try:
        setup.discounts.shortened(config.horizon_shortening)
    except ProductError as error:
        raise ConfigError(f"agent.horizon_shortening={config.horizon_shortening:g}: {error}"
                          ) from None
    if cfg.train.get("optimum", "solve") == "solve":
        bounds = optimum(cfg, setup)  # the exact optimum, to judge the learned strategy against
        product = bounds.product  # at the configured discounts: the game the learner plays
    else:
        bounds = None
        product = build_product(setup.game, setup.automaton, setup.discounts,
                                max_states=setup.max_product_states)
        log.info("train.optimum=skip: training without the exact optimum (strategies are "
                 "certified, the optimum is unknown)")
    env = BatchedProductEnv(product, config.num_envs, config.episode_length, random_start=True,
                            device=device, seed=int(cfg.seed), restart_dead=config.restart_dead,
                            focus_starts=evaluated_states(setup.grid, product),
                            focus_share=config.evaluated_starts, tie_break=config.tie_break)
    learner = new_learner(cfg, config, env, setup)
    env.reset()
    if saved is not None:  # continue bit for bit: learner, plays and their generator
        try:
            learner.load_state_dict(saved["learner"])
        except ValueError as error:  # e.g. replay columns or a table the saved run did not keep
            raise ConfigError(f"{out_dir / 'checkpoint.pt'}: {error}") from None
        env.state = saved["env_state"].to(device)
        env.elapsed = saved["env_elapsed"].to(device)
        env.generator.set_state(saved["generator"])
        log.info("resumed from %s at %d env steps", out_dir / "checkpoint.pt", learner.env_steps)
    return Run(config, setup, product, bounds, env, learner, saved)


def configured_final_check(cfg: DictConfig, learner, env: BatchedProductEnv, product,
                           episode_length: int) -> FinalCheck:
    """:func:`~deepcsrl.learn.final_check.check_final_strategy` with the train command's options
    (``train.final_check_tolerances``, ``train.final_check_plays``, the seed) and plays of
    ``episode_length`` steps of burn-in, then as many of window: what a run's end computes."""
    return check_final_strategy(learner, env, product, cfg.train.final_check_tolerances,
                                plays=int(cfg.train.final_check_plays), burn_in=episode_length,
                                window=episode_length, seed=int(cfg.seed))
