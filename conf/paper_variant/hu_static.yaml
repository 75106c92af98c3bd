# @package _global_
# conf/experiment/paper.yaml: detector=hu noise=static
defaults:
  - override /detector: hu
  - override /noise: static
