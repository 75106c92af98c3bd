# @package _global_
# conf/experiment/paper.yaml: detector=vild noise=evidence
defaults:
  - override /detector: vild
  - override /noise: evidence
