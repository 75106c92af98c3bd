# @package _global_
# conf/experiment/paper_assets.yaml: detector=hu_mixed noise=dynamic_sigma
defaults:
  - override /planner: pouct  # the paper's planner (the variant, not the experiment, sets it: see paper.yaml)
  - override /detector: hu_mixed
  - override /noise: dynamic_sigma
detector:
  num_threads: 1  # one torch thread per job: the sweep runs two jobs on two cores
