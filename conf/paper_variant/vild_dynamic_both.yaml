# @package _global_
# conf/experiment/paper.yaml: detector=vild noise=dynamic_both
defaults:
  - override /detector: vild
  - override /noise: dynamic_both
