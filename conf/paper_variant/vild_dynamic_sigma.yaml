# @package _global_
# conf/experiment/paper.yaml: detector=vild noise=dynamic_sigma
defaults:
  - override /detector: vild
  - override /noise: dynamic_sigma
