# @package _global_
# conf/experiment/paper.yaml: detector=hu noise=static
defaults:
  - override /planner: pouct  # the paper's planner (the variant, not the experiment, sets it: see paper.yaml)
  - override /detector: hu
  - override /noise: static
detector:
  num_threads: 1  # one torch thread per job: the sweep runs two jobs on two cores (and the results are those of 1 thread)
