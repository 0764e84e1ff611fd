"""Checks of option values, in one place: types from a config dataclass's annotations, ranges
declared next to the fields (``RANGES``), and the train command's own options. Every failure is a
``ValueError`` whose message starts with the option's name, so the entry points can print one line.
"""

from __future__ import annotations

import math
import typing

# A range is ``(low, high, kind)``; ``kind`` is ``"[]"``, ``"[)"``, ``"(]"`` or ``"()"``; a None
# bound is unbounded. A config dataclass declares ``RANGES: {field: range}``.


def _describe(low, high, kind: str) -> str:
    if high is None:
        return f"{'>' if kind[0] == '(' else '>='} {low}"
    if low is None:
        return f"{'<' if kind[1] == ')' else '<='} {high}"
    return f"in {kind[0]}{low}, {high}{kind[1]}"


def check_range(name: str, value, low=None, high=None, kind: str = "[]") -> None:
    """Raise ``ValueError("NAME must be ..., got VALUE")`` unless ``value`` lies in the range."""
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    if ok and low is not None:
        ok = value > low if kind[0] == "(" else value >= low
    if ok and high is not None:
        ok = value < high if kind[1] == ")" else value <= high
    if not ok:
        raise ValueError(f"{name} must be {_describe(low, high, kind)}, got {value!r}")


def check_ranges(values, ranges: dict, prefix: str = "") -> None:
    """:func:`check_range` for every field of ``ranges`` present in ``values`` (a dict or a
    dataclass instance) and not None; messages name ``PREFIX.FIELD`` (or ``FIELD``)."""
    get = values.get if isinstance(values, dict) else (lambda key: getattr(values, key, None))
    for key, bounds in ranges.items():
        value = get(key)
        if value is not None:
            check_range(f"{prefix}.{key}" if prefix else key, value, *bounds)


def coerce(name: str, value, annotation):
    """``value`` as the annotated type (``int``, ``float``, ``bool``, ``str``, ``X | None``)."""
    args = typing.get_args(annotation)
    if type(None) in args:
        if value is None:
            return None
        annotation = next(a for a in args if a is not type(None))
    if annotation is bool:
        if isinstance(value, bool):
            return value
    elif annotation is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)  # 5e8 from YAML
    elif annotation is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif annotation is str:
        if isinstance(value, str):
            return value
    else:
        return value
    raise ValueError(f"{name} must be {annotation.__name__}, got {value!r}")


def build_config(config_type, values: dict, prefix: str):
    """An instance of the dataclass ``config_type`` from ``values`` (a subset of its fields),
    each coerced to its annotated type and checked against ``config_type.RANGES``; messages name
    the option as ``PREFIX.FIELD``."""
    hints = typing.get_type_hints(config_type)
    kwargs = {key: coerce(f"{prefix}.{key}", value, hints[key]) for key, value in values.items()}
    check_ranges(kwargs, getattr(config_type, "RANGES", {}), prefix)  # named PREFIX.FIELD
    return config_type(**kwargs)  # its own checks of options together
