# @package _global_
# conf/experiment/paper.yaml: the paper's dynamic ε for Hu (ε_TPR from the bin)
defaults:
  - override /detector: hu
  - override /noise: dynamic_tpr
detector:
  num_threads: 1  # one torch thread per job: the sweep runs two jobs on two cores (and the results are those of 1 thread)
