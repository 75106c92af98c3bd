# @package _global_
# planner=pouct with the paper's settings (docs/design.md §8): depth 3, exploration constant 10000,
# γ 0.9, rollouts instead of the belief-based leaf, no action prior, tree reuse.
# python -m lcom +experiment=paper_pouct   (add planner.num_sims=N for the budget)
# Measured: it finds nothing on env=grid, at 2,000 or 10,000 simulations or 1 s per action; the rollouts are
# the cause, and the smallest change that makes it search is planner.leaf=value (0.8 completion; with the
# action prior, planner.prior_visits=10, 1.0): docs/planners/pouct.md, "Budgets per action, and the paper's settings".
defaults:
  - override /planner: pouct

planner:
  exploration_const: 10000.0
  leaf: rollout
  prior_visits: 0
  tree_reuse: true
