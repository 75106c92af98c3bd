# @package _global_
# conf/experiment/paper.yaml: the paper's dynamic ε for ViLD (ε_TNR from the bin)
defaults:
  - override /planner: pouct  # the paper's planner (the variant, not the experiment, sets it: see paper.yaml)
  - override /detector: vild
  - override /noise: dynamic_tnr
