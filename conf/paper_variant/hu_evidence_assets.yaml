# @package _global_
# conf/experiment/paper.yaml: detector=hu noise=evidence, the targets catalogued mesh objects nobody here
# trained on (held-out assets of seen categories), in rooms dressed with the asset packs' textures
# (docs/household.md); needs the packs: pip install -e ".[assets]"
defaults:
  - override /planner: pouct  # the paper's planner (the variant, not the experiment, sets it: see paper.yaml)
  - override /detector: hu
  - override /noise: evidence
detector:
  num_threads: 1
env:
  objects: assets
  split: heldout_asset
  world: assets
