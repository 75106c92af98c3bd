# @package _global_
# conf/experiment/paper.yaml: detector=vild noise=evidence with the default planner (planner=viewpoint, PO-UCT over
# "go there and look" macro-actions; docs/planners/viewpoint.md) in place of the paper's PO-UCT over single moves
defaults:
  - override /detector: vild
  - override /noise: evidence
  - override /planner: viewpoint
