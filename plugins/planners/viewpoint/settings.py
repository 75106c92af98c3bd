"""``planner=viewpoint``'s options: one dataclass holds each option's type, default, meaning and check.

It is the planner's structured config (registered with the plugin, so Hydra
rejects a wrong type at compose time, naming the key);
:class:`~.planner.ViewpointPlanner` builds one from its keyword arguments, so
the value checks of ``__post_init__`` run however the planner is built.
The model and the measurements behind the defaults: docs/planners/viewpoint.md,
"planner=viewpoint".
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def _int(name: str, v, lo: int) -> None:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ValueError(f"planner.{name} must be an integer >= {lo}, got {v!r}")


def _prob(name: str, v) -> None:
    if not 0.0 <= float(v) <= 1.0:
        raise ValueError(f"planner.{name} must be a probability in [0, 1], got {v!r}")


@dataclass
class ViewpointConfig:
    """Every option of ``planner=viewpoint`` (``planner.<key>=value``)."""

    name: str = "viewpoint"
    num_sims: int | None = 1  # simulations per step: reproducible (null: planning_time only)
    planning_time: float | None = None  # seconds per step (whichever budget ends first; not reproducible)
    max_depth: int = 3  # macro-actions per simulation in the tree (each LookFrom is several primitive steps)
    exploration_const: float = 100.0  # UCB1 constant, against returns of ±1000 (R_find)
    discount: float | None = None  # null: the problem's γ, applied per primitive step (γ^steps)
    num_viewpoints: int = 10  # LookFrom candidates by belief mass covered per path cost (deduplicated by coverage)
    num_far: int = 3  # ... plus this many far poses by uncovered mass alone (exploration)
    greedy_viewpoint: bool = True  # ... plus planner=greedy's pose: the most belief mass in view per path cost
    find_top_k: int = 2  # Find candidates at a node: its k most probable cells ...
    find_min_prob: float = 0.2  # ... that hold at least this much of the node's belief
    prior_visits: int = 50  # root actions start at their exact one-look expectation with this many pseudo-visits
    # deterministic detector: a pose with this share of its fan already looked through is spent (null: only the
    # poses looked from; the stale-view weights value the rest)
    spent_overlap: float | None = None
    tour_scale: float = 0.6  # leaf value: a look deferred past the tree is worth this share of seen ⇒ found
    # leaf value: the tour pays its own Moves and Looks (false: only its discounted R_find, the costs left out)
    tour_costs: bool = True
    # deterministic detector: a cell already seen from n poses counts stale_weight^n of its belief towards what a
    # new look there can tell (1: every look is fresh evidence, the independent-looks model)
    stale_weight: float = 0.25
    # the planning reward of a failed Find (null: the problem's R_fail, −1000). The episode ends only at a Find on
    # the target, and a failed one costs one action and zeroes its cell: a smaller penalty Finds earlier
    find_failure: float | None = -50.0
    confidence_bins: int = 3  # observation branches per detected cell: bins of the log likelihood ratio of c
    tree_reuse: bool = True  # keep the committed macro's subtree while its Moves are executed

    def __post_init__(self) -> None:
        if self.num_sims is None and self.planning_time is None:
            raise ValueError("the planner needs a budget: set planner.num_sims (reproducible) or "
                             "planner.planning_time (seconds)")
        if self.num_sims is not None:
            _int("num_sims", self.num_sims, 1)
        if self.planning_time is not None and not (float(self.planning_time) > 0
                                                   and math.isfinite(float(self.planning_time))):
            raise ValueError(f"planner.planning_time must be a positive number of seconds or null, "
                             f"got {self.planning_time!r}")
        _int("max_depth", self.max_depth, 1)
        if not (float(self.exploration_const) >= 0 and math.isfinite(float(self.exploration_const))):
            raise ValueError(f"planner.exploration_const must be a finite number >= 0, got {self.exploration_const!r}")
        if self.discount is not None and not 0.0 < float(self.discount) <= 1.0:
            raise ValueError(f"planner.discount must be in (0, 1] or null (take the problem's), got {self.discount!r}")
        _int("num_viewpoints", self.num_viewpoints, 1)
        _int("num_far", self.num_far, 0)
        _int("find_top_k", self.find_top_k, 1)
        _prob("find_min_prob", self.find_min_prob)
        _int("confidence_bins", self.confidence_bins, 1)
        if self.find_failure is not None and not (math.isfinite(float(self.find_failure))
                                                  and float(self.find_failure) <= 0):
            raise ValueError(f"planner.find_failure must be a finite number <= 0 or null, got {self.find_failure!r}")
        _int("prior_visits", self.prior_visits, 1)
        if self.spent_overlap is not None and not 0.0 < float(self.spent_overlap) <= 1.0:
            raise ValueError(f"planner.spent_overlap must be in (0, 1], got {self.spent_overlap!r}")
        _prob("stale_weight", self.stale_weight)
        if not 0.0 < float(self.tour_scale) <= 1.0:
            raise ValueError(f"planner.tour_scale must be in (0, 1], got {self.tour_scale!r}")
