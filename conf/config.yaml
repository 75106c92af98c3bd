# python -m lcom: a small default batch of searches on the embedded default:
# MuJoCo household rooms, the shipped ViLD-style detector with its confidence as evidence, PO-UCT.
# The default detector is the one that searches best by measurement (docs/results.md: vild finds
# 0.92 of the large suite's targets with noise=evidence, the shipped Hu-style segmenter 0.13).
defaults:
  - lcom_schema
  - env: household
  - detector: vild
  - planner: pouct
  - noise: auto
  - _self_

seed: 0
tasks: 4
repeats: 1
