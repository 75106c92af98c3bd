"""Helpers shared by the PO-UCT tree-identity tests (imported by name, like tests/detectors/vild_scenes.py)."""

import numpy as np

from lcom.model.belief import Belief


def tree_signature(node, depth: int = 0, max_depth: int = 6):
    """The whole tree below ``node`` as nested tuples (edges in insertion order, visits, values)."""
    if node is None or depth > max_depth:
        return None
    out = []
    for a, q in node.children.items():
        obs = tuple((str(o), v.num_visits, tree_signature(v, depth + 1, max_depth)) for o, v in q.children.items())
        out.append((str(a), q.num_visits, q.value, obs))
    return node.num_visits, tuple(out)


def peaked_belief(grid) -> Belief:
    """Mass on a few cells in view of the start pose, so that looks detect and Finds are on offer."""
    prior = np.full(grid.n_cells, 0.2 / grid.candidate_mask.sum())
    for c, w in (((5, 2), 0.5), ((6, 3), 0.2), ((9, 8), 0.1)):
        prior[grid.flat(*c)] += w
    return Belief(grid, prior)
