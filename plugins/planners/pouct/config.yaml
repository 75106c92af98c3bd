# PO-UCT through pomdp_py (plugins/planners/pouct; docs/pouct.md).
# Defaults chosen by measurement (docs/pouct.md "Why these defaults"): the paper's depth 3 and
# γ 0.9, with a belief-based leaf value, a heuristic ActionPrior and exploration constant 100.
# The paper's own settings (exploration 10000, rollouts): python -m lcom +experiment=paper_pouct
name: pouct
max_depth: 3              # tree depth bound (pomdp_py stops at depth > max_depth: 4 tree actions)
exploration_const: 100.0  # UCB1 constant; the paper's 10000 makes UCB uniform against these value gaps
num_sims: 2000            # simulations per step: reproducible (null: use planning_time only)
planning_time: null       # seconds per step (whichever budget ends first; not reproducible)
discount: null            # null: the problem's γ
find_top_k: 3             # Find candidates: the k most probable cells + detections in the simulated history
find_min_prob: 0.3        # ... that hold at least this much of the belief
leaf: value               # value: belief-based leaf value (no sampling) | rollout: simulate the rollout policy
leaf_scale: 0.5           # leaf value of a true detection, as a share of γR_look + γ²R_find
prior_visits: 10          # ActionPrior: each Move/Look/Find starts at its heuristic Q with this many pseudo-visits (0: off)
prior_bonus: 0.0          # extra value for the rate heuristic's action at the root (0: none)
max_look_repeats: 3       # prior_bonus only: looks in a row from one pose before the heuristic moves on
prune_spent_looks: true   # deterministic detector (repeat_looks_informative false): no Look at a spent view in the tree
rollout: heuristic        # leaf=rollout only: heuristic | random
rollout_epsilon: 0.2      # heuristic rollout: probability of a random Move/Look
rollout_depth: 10         # leaf=rollout only: rollout steps past max_depth
view_fraction: 0.8        # heuristic rollout heads for views holding >= this share of the best view's mass
num_visits_init: 0        # actions without a prior (Find at a simulated detection: the prior covers them too)
value_init: 0.0
planning_model: auto      # auto: evidence when noise=evidence (problem.evidence), else static | static: the paper's fixed sensor (σ, ε_TPR, ε_TNR) | evidence: simulate looks as (z, confidence bin) from the fitted evidence model (docs/pouct.md)
confidence_bins: 3        # planning_model evidence: confidence bins of a simulated look (5 and 8 measured: docs/pouct.md)
prune_futile_looks: true  # planning_model evidence: no Look where m'(q)·tpr·γ(γR_look + γ²R_find) < |R_look| (docs/pouct.md)
confidence_binning: info  # info: cuts maximising I(event; bin | detected) | quantile: equal-mass cuts of the pooled confidence
search: auto              # auto (fast with planning_model evidence): compiled where it applies (leaf=value, no tree reuse), else fast | compiled: numba, ~8x fast | fast: our Python loop over pomdp_py's tree | pomdp_py: its own loop (all grow the same tree)
tree_reuse: false         # the real belief is updated with the dynamic-noise LCOM: a fresh tree per step
