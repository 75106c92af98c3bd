# @package _global_
# conf/experiment/paper.yaml: detector=hu noise=dynamic_sigma
defaults:
  - override /detector: hu
  - override /noise: dynamic_sigma
