# @package _global_
# conf/experiment/paper.yaml: detector=hu noise=dynamic_both
defaults:
  - override /detector: hu
  - override /noise: dynamic_both
