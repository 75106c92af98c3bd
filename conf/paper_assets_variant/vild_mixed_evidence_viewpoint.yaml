# @package _global_
# conf/experiment/paper_assets.yaml: detector=vild_mixed noise=evidence, with the default planner (planner=viewpoint)
defaults:
  - override /planner: viewpoint
  - override /detector: vild_mixed
  - override /noise: evidence
