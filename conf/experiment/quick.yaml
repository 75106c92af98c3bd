# @package _global_
# A seconds-long smoke run without a renderer: python -m lcom +experiment=quick
defaults:
  - override /env: grid
  - override /detector: simulated
  - override /planner: greedy

tasks: 3
spl_reference: true
