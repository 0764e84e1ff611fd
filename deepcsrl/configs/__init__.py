"""deepcsrl's Hydra configs, shipped inside the package (``game/``, ``spec/``, ``agent/``,
``exp/``, ``hydra/launcher/``), so that the installed commands find them from any directory.

Add your own config directory in front of these with ``--config-dir DIR`` (or
``hydra.searchpath=[file://DIR]``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from omegaconf import DictConfig

from deepcsrl.configs.schema import register_schemas

register_schemas()  # agent/deep_schema, agent/tabular_schema: what the agent YAML files extend

CONFIG_DIR = Path(__file__).resolve().parent
CONFIG_MODULE = "pkg://deepcsrl.configs"  # what ``hydra.main(config_path=...)`` names


def compose(overrides: Sequence[str] = ()) -> DictConfig:
    """The root config with command-line style ``overrides`` (as ``train``/``solve`` see it,
    without the ``hydra`` node), for scripts, notebooks and tests."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
        return hydra_compose("config", overrides=list(overrides))
