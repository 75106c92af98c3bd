# @package _global_
# conf/experiment/paper.yaml: the paper's dynamic ε for ViLD (ε_TNR from the bin)
defaults:
  - override /detector: vild
  - override /noise: dynamic_tnr
