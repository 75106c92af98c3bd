# @package _global_
# The paper's g_L ablation on the grid world with the simulated sensor:
#   python -m lcom -m +experiment=noise_ablation
defaults:
  - override /env: grid
  - override /detector: simulated
  - override /planner: greedy

tasks: 20
repeats: 3

hydra:
  sweeper:
    params:
      noise: static,dynamic_sigma,dynamic_eps,dynamic_both
