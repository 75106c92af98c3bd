"""The beliefs the PO-UCT benchmarks plan from (bench_pouct.py, bench_pouct_loops.py, bench_pouct_regression.py)."""

from __future__ import annotations

import numpy as np

from lcom.model.belief import Belief


def peaked_belief(problem, pose) -> Belief:
    """A belief peaked in and around the robot's view: Finds on offer, detections, multi-look posteriors at new
    nodes (the uniform belief is the cheap case for node expansion). 0.8 of the mass on every fifth cell of V(pose),
    0.5 more on one of them, 0.2 spread over the map."""
    grid, fan = problem.grid, problem.fan
    p = grid.flat(pose.x, pose.y) * 4 + pose.theta
    view = fan.indices[fan.indptr[p]: fan.indptr[p + 1]]
    prior = np.full(grid.n_cells, 0.2 / grid.candidate_mask.sum()) * grid.candidate_mask
    prior[view[::5]] += 0.8 / view[::5].size
    prior[view[3]] += 0.5
    return Belief(grid, prior / prior.sum())
