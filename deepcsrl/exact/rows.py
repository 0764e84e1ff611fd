"""Reductions over the small last axis of ``[n, A]`` (or ``[n, A, K]``) arrays (one row of
action values per state, one set of successors per action), done column by column.

numpy reduces ``axis=1`` of a C-ordered ``[n, 4]`` array several times slower than the same
work as ``A`` vectorized passes over its columns (500k × 4: 22–29 ms for ``max(axis=1)``
against 6–8 ms), and these reductions were a fifth of the discounted solve at N = 20. (``argmax``
gains nothing so: numpy's is kept.) Results equal numpy's, NaN included.
"""

from __future__ import annotations

import numpy as np


def row_max(values: np.ndarray) -> np.ndarray:
    """``values.max(axis=1)`` of a ``[n, A]`` array (``A >= 1``)."""
    out = values[:, 0].copy()
    for column in range(1, values.shape[1]):
        np.maximum(out, values[:, column], out=out)
    return out


def row_min(values: np.ndarray) -> np.ndarray:
    """``values.min(axis=1)`` of a ``[n, A]`` array (``A >= 1``)."""
    out = values[:, 0].copy()
    for column in range(1, values.shape[1]):
        np.minimum(out, values[:, column], out=out)
    return out


def all_last(values: np.ndarray) -> np.ndarray:
    """``values.all(axis=-1)`` of a boolean array whose last axis is small (``>= 1``)."""
    out = values[..., 0].copy()
    for column in range(1, values.shape[-1]):
        out &= values[..., column]
    return out

