# @package _global_
# conf/experiment/paper_assets.yaml: detector=hu_mixed noise=evidence, with the default planner (planner=viewpoint)
defaults:
  - override /planner: viewpoint
  - override /detector: hu_mixed
  - override /noise: evidence
detector:
  num_threads: 1  # one torch thread per job: the sweep runs two jobs on two cores
