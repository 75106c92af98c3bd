# @package _global_
# conf/experiment/paper_assets.yaml on the held-out-asset tasks of the `large` suite, one repeat per task.
#   python -m lcom -m +experiment=paper_assets_large hydra.sweep.dir=runs/paper_assets_large
defaults:
  - paper_assets

env:
  suite: large
repeats: 1
