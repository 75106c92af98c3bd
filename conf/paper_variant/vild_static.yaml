# @package _global_
# conf/experiment/paper.yaml: detector=vild noise=static
defaults:
  - override /detector: vild
  - override /noise: static
