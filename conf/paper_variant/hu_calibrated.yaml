# @package _global_
# conf/experiment/paper.yaml: detector=hu noise=calibrated
defaults:
  - override /detector: hu
  - override /noise: calibrated
