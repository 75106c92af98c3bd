# @package _global_
# conf/experiment/paper_assets.yaml: detector=vild_mixed noise=static
defaults:
  - override /planner: pouct  # the paper's planner (the variant, not the experiment, sets it: see paper.yaml)
  - override /detector: vild_mixed
  - override /noise: static
