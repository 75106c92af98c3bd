"""``planner=pouct``'s options: one dataclass holds each option's type, default, meaning and check.

It is the planner's structured config: the plugin registers it (Hydra then
rejects a wrong type at compose time, naming the key), and
:class:`~.planner.PouctPlanner` builds one from its keyword arguments (the
value checks of ``__post_init__`` run for every way of building a planner).
Defaults chosen by measurement (docs/planners/pouct.md "Why these defaults"): the
paper's depth 3 and γ 0.9, with a belief-based leaf value, a heuristic
ActionPrior and exploration constant 100. The paper's own settings
(exploration 10000, rollouts): ``python -m lcom +experiment=paper_pouct``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .tables import ROLLOUTS

#: the search loops (.search.LeanPOUCT): compiled (numba, arrays), pomdp_py's own (the same tree)
LOOPS = ("compiled", "pomdp_py")
#: planner.search's values; auto: compiled where it applies (leaf=value, no tree reuse), else pomdp_py
SEARCHES = ("auto", *LOOPS)
LEAVES = ("value", "rollout")
#: the model the simulated looks follow: static (the paper's fixed σ, ε_TPR, ε_TNR), evidence (the fitted
#: (z, c) model of noise=evidence, the confidence in bins; docs/planners/pouct.md), auto: evidence when the problem has it
PLANNING_MODELS = ("auto", "static", "evidence")
#: how planning_model=evidence cuts the confidence into bins (pouct/evidence.py)
BINNINGS = ("info", "quantile")
#: the most targets the compiled loop plans for at once (compiled_multi.py: a Look's key packs n codes in an int64)
MAX_TARGETS = 4


# every message names the key as the command line spells it (planner.<key>), like the other plugins' configs
def _int(name: str, v, lo: int, hint: str = "") -> None:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ValueError(f"planner.{name} must be an integer >= {lo}{hint}, got {v!r}")


def _in(name: str, v, lo: float, hi: float, what: str, lo_open: bool = False) -> None:
    ok = (lo < float(v) if lo_open else lo <= float(v)) and float(v) <= hi
    if not ok:
        raise ValueError(f"planner.{name} must be {what}, got {v!r}")


def _finite_nonneg(name: str, v) -> None:
    if not (float(v) >= 0 and math.isfinite(float(v))):
        raise ValueError(f"planner.{name} must be a finite number >= 0, got {v!r}")


def _choice(name: str, v, options) -> None:
    if v not in options:
        raise ValueError(f"unknown planner.{name} {v!r}; choose one of {', '.join(options)}")


@dataclass
class PouctConfig:
    """Every option of ``planner=pouct`` (``planner.<key>=value``)."""

    name: str = "pouct"
    max_depth: int = 3  # tree depth bound (pomdp_py stops at depth > max_depth: 4 tree actions)
    exploration_const: float = 100.0  # UCB1 constant; the paper's 10000 makes UCB uniform against these value gaps
    num_sims: int | None = 2000  # simulations per step: reproducible (null: use planning_time only)
    planning_time: float | None = None  # seconds per step (whichever budget ends first; not reproducible)
    discount: float | None = None  # null: the problem's γ
    find_top_k: int = 3  # Find candidates: the k most probable cells + detections in the simulated history
    find_min_prob: float = 0.3  # ... that hold at least this much of the belief
    leaf: str = "value"  # value: belief-based leaf value (no sampling) | rollout: simulate the rollout policy
    leaf_scale: float = 0.5  # leaf value of a true detection, as a share of γR_look + γ²R_find
    prior_visits: int = 10  # ActionPrior: each action starts at its heuristic Q with this many pseudo-visits (0: off)
    prior_bonus: float = 0.0  # extra value for the rate heuristic's action at the root (0: none)
    max_look_repeats: int = 3  # prior_bonus only: looks in a row from one pose before the heuristic moves on
    prune_spent_looks: bool = True  # deterministic detector: no Look at a spent view in the tree
    rollout: str = "heuristic"  # leaf=rollout only: heuristic | random
    rollout_epsilon: float = 0.2  # heuristic rollout: probability of a random Move/Look
    rollout_depth: int = 10  # leaf=rollout only: rollout steps past max_depth
    view_fraction: float = 0.8  # heuristic rollout heads for views holding >= this share of the best view's mass
    num_visits_init: int = 0  # actions without a prior (Find at a simulated detection: the prior covers them too)
    value_init: float = 0.0
    # auto: evidence when noise=evidence (problem.evidence), else static | static: the paper's fixed sensor
    # (σ, ε_TPR, ε_TNR) | evidence: simulate looks as (z, confidence bin) from the fitted evidence model
    planning_model: str = "auto"
    confidence_bins: int = 3  # planning_model evidence: confidence bins of a simulated look (docs/planners/pouct.md)
    # planning_model evidence: no Look where m'(q)·tpr·γ(γR_look + γ²R_find) < |R_look| (docs/planners/pouct.md)
    prune_futile_looks: bool = True
    confidence_binning: str = "info"  # info: cuts maximising I(event; bin | detected) | quantile: equal-mass cuts
    # auto: compiled where it applies (leaf=value, no tree reuse; either planning model), else pomdp_py |
    # compiled: numba, 8-18x pomdp_py's loop (docs/planners/pouct.md) | pomdp_py: its own loop (the same tree)
    search: str = "auto"
    tree_reuse: bool = False  # the real belief is updated with the dynamic-noise LCOM: a fresh tree per step

    def __post_init__(self) -> None:
        _int("max_depth", self.max_depth, 1, " (the paper uses 3)")
        if self.num_sims is None and self.planning_time is None:
            raise ValueError("the planner needs a budget: set planner.num_sims (reproducible) or planner.planning_time "
                             "(seconds)")
        if self.num_sims is not None and (isinstance(self.num_sims, bool) or not isinstance(self.num_sims, int)
                                          or self.num_sims < 1):
            raise ValueError(f"planner.num_sims must be a positive integer or null, got {self.num_sims!r}")
        if self.planning_time is not None and not (float(self.planning_time) > 0
                                                   and math.isfinite(float(self.planning_time))):
            raise ValueError(f"planner.planning_time must be a positive number of seconds or null, "
                             f"got {self.planning_time!r}")
        _finite_nonneg("exploration_const", self.exploration_const)
        if self.discount is not None and not 0.0 < float(self.discount) <= 1.0:
            raise ValueError(f"planner.discount must be in (0, 1] or null (take the problem's), got {self.discount!r}")
        _int("find_top_k", self.find_top_k, 1)
        _in("find_min_prob", self.find_min_prob, 0.0, 1.0, "a probability in [0, 1]")
        _choice("rollout", self.rollout, ROLLOUTS)
        _in("rollout_epsilon", self.rollout_epsilon, 0.0, 1.0, "a probability in [0, 1]")
        _int("rollout_depth", self.rollout_depth, 0, " (steps past max_depth)")
        _in("view_fraction", self.view_fraction, 0.0, 1.0, "in (0, 1]", lo_open=True)
        _int("num_visits_init", self.num_visits_init, 0)
        _choice("leaf", self.leaf, LEAVES)
        _int("prior_visits", self.prior_visits, 0, " (0: no action prior)")
        _in("leaf_scale", self.leaf_scale, 0.0, 1.0, "in (0, 1]", lo_open=True)
        _finite_nonneg("prior_bonus", self.prior_bonus)
        _int("max_look_repeats", self.max_look_repeats, 1)
        _choice("search", self.search, SEARCHES)
        _choice("planning_model", self.planning_model, PLANNING_MODELS)
        _int("confidence_bins", self.confidence_bins, 1)
        _choice("confidence_binning", self.confidence_binning, BINNINGS)
        if self.search == "compiled" and (self.leaf != "value" or self.tree_reuse):
            raise ValueError(
                "search='compiled' supports leaf='value' without tree_reuse; "
                f"got leaf={self.leaf!r}, tree_reuse={self.tree_reuse!r}: set search='pomdp_py' (or 'auto')"
            )
