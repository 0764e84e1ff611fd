"""One set of defaults: the agent YAML files the commands read hold exactly the config
dataclasses' defaults (every field, same value), so a learner built in Python and one built by
``deepcsrl-train`` agree; the per-game agent settings only name fields that exist."""

import dataclasses
import inspect

import pytest
from omegaconf import OmegaConf

from deepcsrl.configs import CONFIG_DIR
from deepcsrl.learn.deep import DeepConfig
from deepcsrl.learn.networks import QNetwork
from deepcsrl.learn.tabular import TabularConfig
from deepcsrl.run.config import AGENTS

RUN_KEYS = {"name", "eval_every", "encoding"}  # read by the run layer, not the learner


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_agent_yaml_equals_the_dataclass_defaults(name):
    yaml = OmegaConf.to_container(OmegaConf.load(CONFIG_DIR / "agent" / f"{name}.yaml"))
    assert yaml.pop("name") == name
    defaults = {f.name: f.default for f in dataclasses.fields(AGENTS[name])}
    learner_keys = {k: v for k, v in yaml.items() if k not in RUN_KEYS}
    assert set(learner_keys) == set(defaults), "a field is missing on one side"
    for key, value in learner_keys.items():
        assert value == defaults[key], f"agent/{name}.yaml {key}={value!r}, dataclass " \
                                       f"{defaults[key]!r}"


def test_qnetwork_defaults_are_deep_configs():
    parameters = inspect.signature(QNetwork).parameters
    assert (parameters["hidden"].default, parameters["layers"].default) == \
        (DeepConfig.hidden, DeepConfig.layers)


def test_per_game_agent_settings_name_real_fields():
    for path in sorted((CONFIG_DIR / "agent_game").glob("*.yaml")):
        agent = path.stem.split("_")[0]
        fields = {f.name for f in dataclasses.fields(AGENTS[agent])} | RUN_KEYS
        unknown = set(OmegaConf.load(path)) - fields
        assert not unknown, f"{path.name} sets {sorted(unknown)}, not fields of {agent}"


def test_per_game_agent_settings_apply_to_their_agent_and_game_only():
    from deepcsrl.configs import compose

    assert compose(["+exp=adversary10"]).agent.encoding == "grid"
    assert compose(["+exp=adversary10", "agent.encoding=one_hot"]).agent.encoding == "one_hot"
    assert compose(["+exp=adversary"]).agent.encoding == "one_hot"
    assert "encoding" not in compose(["+exp=adversary10", "agent=tabular"]).agent


def test_tabular_defaults_freeze_at_the_end():
    assert TabularConfig().alpha_end == 0.0 and DeepConfig().learning_rate_end == 0.0
