# @package _global_
# conf/experiment/paper_assets.yaml: the upper bound for vild_mixed: a simulated sensor that behaves exactly as the
# evidence model fitted to vild_mixed says (docs/design.md §4b), searched with that model
defaults:
  - override /planner: pouct  # the paper's planner (the variant, not the experiment, sets it: see paper.yaml)
  - override /detector: simulated
  - override /noise: evidence
detector:
  profile: vild_mixed
