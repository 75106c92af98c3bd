# python -m lcom: a small default batch of searches.
defaults:
  - lcom_schema
  - env: grid
  - detector: simulated
  - planner: greedy
  - noise: dynamic_both
  - _self_

seed: 0
tasks: 6
repeats: 1
