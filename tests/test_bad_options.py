"""Bad options give one clear line naming the option (exit 2), never a traceback: a table of
the mistakes users make, run through the commands, and a property test over every option."""

import copy
import functools
import subprocess
import sys

import pytest
from hydra import compose, initialize_config_dir
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_train_command import ROOT

from deepcsrl.configs import CONFIG_DIR
from deepcsrl.experiment import ConfigError, build_grid_game
from deepcsrl.learn.deep import DeepConfig
from deepcsrl.learn.tabular import TabularConfig
from deepcsrl.run.config import TRAIN_RANGES, agent_config, check_train_options

TABLE = [
    (["agent=tabular", "agent.num_envs=0"], "agent.num_envs"),
    (["agent=tabular", "agent.num_envs=-4"], "agent.num_envs"),
    (["agent=tabular", "agent.num_envs=abc"], "agent.num_envs"),
    (["train.log_every=0"], "train.log_every"),
    (["agent.exploration_fraction=0"], "agent.exploration_fraction"),
    (["threads=0"], "threads"),
    (["seed=abc"], "seed"),
    (["game.start=3"], "game.start"),
    (["device=tpu"], "device='tpu'"),
    (["agent.learning_rate=-0.1"], "agent.learning_rate"),
    (["agent=tabular", "agent.alpha_start=1.5"], "agent.alpha_start"),
    (["agent=tabular", "agent.epsilon_end=-0.1"], "agent.epsilon_end"),
    (["agent=tabular", "agent.rollout_length=0"], "agent.rollout_length"),
    (["agent=tabular", "agent.lam=2"], "agent.lam"),
    (["train.tolerance=-1"], "train.tolerance"),
    (["train.final_check_tolerances=0.01"], "train.final_check_tolerances must be a list"),
    (["train.final_check_tolerances=[0.01,1.5]"], "train.final_check_tolerances"),
    (["train.final_check_plays=1"], "train.final_check_plays"),
    (["train.final_check=maybe"], "train.final_check"),
    (["+agent.nonsense=1"], "unknown agent.nonsense"),
    (["agent=deep", "agent.loss=l1"], "loss='l1'"),
    (["agent=deep", "agent.encoding=pixels"], "agent.encoding='pixels'"),
]


def compose_train(overrides):
    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        return compose("config", overrides=["+exp=robust", *overrides])


@functools.cache
def composed_agent(agent):
    """``+exp=robust agent=AGENT`` composed once (Hydra's compose takes ~0.25 s); callers copy."""
    return compose_train([f"agent={agent}"])


def validate(cfg):
    """What the train command checks before it builds anything."""
    check_train_options(cfg)
    agent_config(cfg.agent)
    build_grid_game(cfg.game)


@pytest.mark.parametrize(("overrides", "key"), TABLE)
def test_each_mistake_is_refused_naming_its_option(overrides, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.").replace("(", r"\(")):
        validate(compose_train(overrides))


@pytest.mark.parametrize(("overrides", "key"), [
    pytest.param(*TABLE[2], marks=pytest.mark.slow),  # ~5 s each (a command imports torch);
    TABLE[7],                                         # CI runs them (.ci/run)
    pytest.param(*TABLE[8], marks=pytest.mark.slow)])
def test_the_command_exits_2_with_one_line_and_leaves_no_empty_run_dir(tmp_path, overrides,
                                                                       key):
    run_dir = tmp_path / "run"
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "train.py"), "+exp=robust",
                             *overrides, f"hydra.run.dir={run_dir}"],
                            capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and key in lines[0]
    assert not run_dir.exists()


def bad_values(bounds):
    low, high, kind = bounds
    values = st.sampled_from(["abc", True, [1, 2], float("nan")])
    if low is not None:
        values |= st.floats(max_value=low, allow_nan=False, exclude_max=kind[0] == "[",
                            allow_infinity=False).filter(lambda v: v < low or kind[0] == "(")
    if high is not None:
        values |= st.floats(min_value=high, exclude_min=kind[1] == "]", allow_nan=False,
                            allow_infinity=False)
    return values


OPTIONS = ([("tabular", f"agent.{k}", b) for k, b in TabularConfig.RANGES.items()
            if b[:2] != (None, None)]
           + [("deep", f"agent.{k}", b) for k, b in DeepConfig.RANGES.items()]
           + [("deep", k, b) for k, b in TRAIN_RANGES.items()])


@settings(max_examples=150, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(OPTIONS).flatmap(
    lambda option: st.tuples(st.just(option), bad_values(option[2]))))
def test_random_bad_values_of_every_option_are_refused_naming_it(case):
    (agent, key, _), value = case
    from omegaconf import OmegaConf, open_dict

    cfg = copy.deepcopy(composed_agent(agent))

    with open_dict(cfg):
        OmegaConf.update(cfg, key, value, force_add=True)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        validate(cfg)
