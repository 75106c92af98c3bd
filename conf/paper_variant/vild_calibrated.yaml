# @package _global_
# conf/experiment/paper.yaml: detector=vild noise=calibrated
defaults:
  - override /detector: vild
  - override /noise: calibrated
