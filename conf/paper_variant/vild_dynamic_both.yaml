# @package _global_
# conf/experiment/paper.yaml: detector=vild noise=dynamic_both
defaults:
  - override /planner: pouct  # the paper's planner (the variant, not the experiment, sets it: see paper.yaml)
  - override /detector: vild
  - override /noise: dynamic_both
