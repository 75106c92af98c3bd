# python -m lcom: a small default batch of searches on the embedded default:
# MuJoCo household rooms, the shipped Hu-style segmenter, PO-UCT.
defaults:
  - lcom_schema
  - env: household
  - detector: hu
  - planner: pouct
  - noise: dynamic_both
  - _self_

seed: 0
tasks: 4
repeats: 1
