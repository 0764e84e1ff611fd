"""One set of defaults: the config dataclasses, registered as Hydra structured configs
(``agent/<name>_schema``); the agent YAML files the commands read only extend them, so a learner
built in Python and one built by ``deepcsrl-train`` agree; the per-game agent settings only name
fields that exist; Hydra refuses an option no agent has."""

import dataclasses
import inspect

import pytest
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from deepcsrl.configs import CONFIG_DIR, compose
from deepcsrl.configs.schema import RUN_OPTIONS
from deepcsrl.learn.deep import DeepConfig
from deepcsrl.learn.networks import QNetwork
from deepcsrl.learn.tabular import TabularConfig
from deepcsrl.run.config import AGENTS, agent_config


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_the_composed_agent_is_the_dataclass_defaults(name):
    composed = OmegaConf.to_container(compose([f"agent={name}"]).agent)
    assert composed.pop("name") == name
    for key, value in RUN_OPTIONS[name].items():
        assert composed.pop(key) == value
    defaults = {f.name: f.default for f in dataclasses.fields(AGENTS[name])}
    assert composed == defaults
    assert agent_config(compose([f"agent={name}"]).agent) == AGENTS[name]()


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_agent_yaml_files_hold_no_defaults_of_their_own(name):
    yaml = OmegaConf.to_container(OmegaConf.load(CONFIG_DIR / "agent" / f"{name}.yaml"))
    assert yaml == {"defaults": [f"{name}_schema", "_self_"]}


def test_an_option_no_agent_has_is_refused():
    with pytest.raises(ConfigCompositionException, match="agent.nonsense"):
        compose(["agent.nonsense=1"])
    with pytest.raises(ConfigCompositionException, match="agent.alpha_start"):
        compose(["agent=deep", "agent.alpha_start=0.1"])  # tabular's, not deep's


def test_integers_written_as_floats_are_accepted():
    config = agent_config(compose(["agent.total_steps=2e8", "agent.hidden=128.0"]).agent)
    assert config.total_steps == 200_000_000 and type(config.total_steps) is int
    assert config.hidden == 128


def test_qnetwork_defaults_are_deep_configs():
    parameters = inspect.signature(QNetwork).parameters
    assert (parameters["hidden"].default, parameters["layers"].default) == \
        (DeepConfig.hidden, DeepConfig.layers)


def test_per_game_agent_settings_name_real_fields():
    for path in sorted((CONFIG_DIR / "agent_game").glob("*.yaml")):
        agent = path.stem.split("_")[0]
        fields = {f.name for f in dataclasses.fields(AGENTS[agent])} | {"name",
                                                                        *RUN_OPTIONS[agent]}
        settings = OmegaConf.load(path)
        if path.read_text().startswith("# @package _global_"):  # agent options and root ones
            root = set(OmegaConf.load(CONFIG_DIR / "config.yaml"))
            assert set(settings) - {"agent", "defaults"} <= root, path.name
            settings = settings.get("agent", {})
        unknown = set(settings) - fields - {"defaults"}  # Hydra's, e.g. a base to extend
        assert not unknown, f"{path.name} sets {sorted(unknown)}, not fields of {agent}"


def test_per_game_agent_settings_apply_to_their_agent_and_game_only():
    assert compose(["+exp=adversary10"]).agent.encoding == "grid_relative"
    assert compose(["+exp=adversary10", "agent.encoding=one_hot"]).agent.encoding == "one_hot"
    assert compose(["+exp=adversary"]).agent.encoding == "one_hot"
    assert "encoding" not in compose(["+exp=adversary10", "agent=tabular"]).agent
    # N = 20: evaluations spaced out for both learners (a certification takes minutes there)
    assert compose(["+exp=adversary20", "agent=tabular"]).train.eval_every == 2e8
    assert compose(["+exp=adversary20"]).train.eval_every == 2e7
    assert compose(["+exp=adversary10", "agent=tabular"]).train.eval_every == 5e7
    # adversary's own deep recipe; robust keeps the agent's defaults
    adversary, robust = compose(["+exp=adversary"]).agent, compose(["+exp=robust"]).agent
    assert adversary.n_step == 128 and adversary.exploration_repeat_mu == 2.0
    assert robust.n_step == DeepConfig().n_step and robust.exploration_repeat_mu == 0.0
    assert adversary.learning_rate_decay == 0.25 and robust.learning_rate_decay == 1.0
    assert compose(["+exp=adversary", "agent.n_step=32"]).agent.n_step == 32
    assert compose(["+exp=adversary10", "agent=tabular"]).agent.restart_dead is True
    # N = 10: adversary's deep recipe, with the grid encoding and the adversary's offsets, a
    # shorter schedule whose exploration falls over 8e7 steps, a longer weight average, and
    # adversary's faster discounts
    adversary10 = compose(["+exp=adversary10"])
    assert adversary10.agent.encoding == "grid_relative"
    assert adversary10.agent.total_steps == 100_000_000
    assert adversary10.agent.average_horizon == 30_000_000
    assert {**adversary10.agent, "encoding": "one_hot", "total_steps": adversary.total_steps,
            "exploration_fraction": adversary.exploration_fraction,
            "average_horizon": adversary.average_horizon} == {**adversary}
    assert adversary10.discounts == compose(["+exp=adversary"]).discounts
    # N = 20: the N = 10 recipe but for the weight average, measured with adversary's 2e7
    adversary20 = compose(["+exp=adversary20"])
    assert adversary20.agent.average_horizon == 20_000_000
    assert {**adversary20.agent, "average_horizon": 30_000_000} == {**adversary10.agent}
    assert adversary20.discounts == adversary10.discounts
    # ... for deep only: tabular keeps the paper's discounts there, and the command line wins
    assert compose(["+exp=adversary10", "agent=tabular"]).discounts.gamma_b == 0.9999
    assert compose(["+exp=adversary10", "discounts.gamma_b=0.995"]).discounts.gamma_b == 0.995


def test_tabular_defaults_freeze_at_the_end():
    assert TabularConfig().alpha_end == 0.0 and DeepConfig().learning_rate_end == 0.0
