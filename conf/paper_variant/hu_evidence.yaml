# @package _global_
# conf/experiment/paper.yaml: detector=hu noise=evidence
defaults:
  - override /detector: hu
  - override /noise: evidence
