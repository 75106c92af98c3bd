# @package _global_
# conf/experiment/paper.yaml on the 300-task `large` suite, one repeat per task.
#   python -m lcom -m +experiment=paper_large hydra.sweep.dir=runs/paper_large
defaults:
  - paper

env:
  suite: large
repeats: 1
