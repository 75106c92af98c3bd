# @package _global_
# planner=pouct with the paper's settings (docs/design.md §8): depth 3, exploration constant 10000,
# γ 0.9, rollouts instead of the belief-based leaf, no action prior, tree reuse.
# python -m lcom +experiment=paper_pouct   (add planner.num_sims=N for the budget)
# Measured much weaker than the defaults of plugins/planners/pouct/settings.py on env=grid (docs/pouct.md).
defaults:
  - override /planner: pouct

planner:
  exploration_const: 10000.0
  leaf: rollout
  prior_visits: 0
  tree_reuse: true
