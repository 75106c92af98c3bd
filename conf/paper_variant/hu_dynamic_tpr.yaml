# @package _global_
# conf/experiment/paper.yaml: the paper's dynamic ε for Hu (ε_TPR from the bin)
defaults:
  - override /detector: hu
  - override /noise: dynamic_tpr
