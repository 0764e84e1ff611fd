"""Graph reachability on edge lists, shared by the product construction and the exact module."""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order


def reachable(num_nodes: int, sources: np.ndarray, targets: np.ndarray,
              starts: np.ndarray) -> np.ndarray:
    """``bool [num_nodes]``: nodes reachable from any of ``starts`` along edges
    ``sources[e] -> targets[e]`` (one breadth-first search from a super-root)."""
    rows = np.concatenate([np.asarray(sources, dtype=np.int64),
                           np.full(len(starts), num_nodes, dtype=np.int64)])
    cols = np.concatenate([np.asarray(targets, dtype=np.int64), np.asarray(starts, np.int64)])
    graph = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)),
                       shape=(num_nodes + 1, num_nodes + 1))
    order = breadth_first_order(graph, num_nodes, directed=True, return_predecessors=False)
    result = np.zeros(num_nodes + 1, dtype=bool)
    result[order] = True
    return result[:num_nodes]
