"""The agent configs' one source of defaults: each learner's config dataclass, registered with
Hydra's ConfigStore as the structured config ``agent/<name>_schema``.

``agent/deep.yaml`` and ``agent/tabular.yaml`` only name their schema (``defaults: [deep_schema,
_self_]``); every option and its default is a field of :class:`~deepcsrl.learn.config.DeepConfig` or
:class:`~deepcsrl.learn.config.TabularConfig`, documented there (``deepcsrl-train --cfg job``
prints the composed values). Hydra itself then refuses an option the agent does not have
(``agent.nonsense=1``); ``+agent.nonsense=1`` appends past the schema (Hydra opens the struct to
append), so :func:`deepcsrl.run.config.agent_config` refuses that form.

The schema's fields are typed ``Any``: values are coerced and checked in one place,
:func:`deepcsrl.options.build_config` (types from the dataclass's annotations, ranges from its
``RANGES``), which accepts ``5e8`` for an ``int`` (OmegaConf's integer fields refuse it) and
names every mistake in one line.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from hydra.core.config_store import ConfigStore

from deepcsrl.learn.config import DeepConfig, TabularConfig

AGENTS = {"tabular": TabularConfig, "deep": DeepConfig}
"""Agent name -> its config dataclass (each learner is a :class:`deepcsrl.learn.Learner`)."""

RUN_OPTIONS = {
    "tabular": {"eval_every": 50_000_000},
    "deep": {"eval_every": 4_000_000, "encoding": "one_hot"},
}
"""Agent options the run layer reads, not the learner: ``eval_every`` (env steps between
certifications, ``train.eval_every``'s default: each agent its own) and, for deep, ``encoding``
(the network's input: ``one_hot`` embedding of the game state, ``grid`` (one per coordinate of
each agent), or ``product`` (one per product state: nothing shared across DRA states))."""


def agent_schema(name: str) -> type:
    """The structured config of ``agent=name``: ``name``, the run options and every field of
    the agent's dataclass, with their defaults."""
    fields = [("name", str, dataclasses.field(default=name))]
    fields += [(key, Any, dataclasses.field(default=value))
               for key, value in RUN_OPTIONS[name].items()]
    fields += [(f.name, Any, dataclasses.field(default=f.default))
               for f in dataclasses.fields(AGENTS[name])]
    return dataclasses.make_dataclass(f"{AGENTS[name].__name__}Schema", fields)


def register_schemas() -> None:
    """Store ``agent/<name>_schema`` for every agent (idempotent; done when
    :mod:`deepcsrl.configs` is imported)."""
    store = ConfigStore.instance()
    for name in AGENTS:
        store.store(group="agent", name=f"{name}_schema", node=agent_schema(name))
