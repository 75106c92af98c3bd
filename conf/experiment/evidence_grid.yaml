# @package _global_
# Confidence as evidence on grid rooms (docs/results.md): a simulated sensor that imitates each
# shipped detector's fitted statistics, static noise vs noise=evidence, greedy and PO-UCT,
# 30 tasks x 3 repeats = 90 paired episodes per cell:
#   python -m lcom -m +experiment=evidence_grid hydra.sweep.dir=runs/evidence_grid
#   python -m lcom.report runs/evidence_grid
defaults:
  - override /env: grid
  - override /detector: simulated
  - override /planner: greedy

tasks: 30
repeats: 3
quiet: true

hydra:
  sweeper:
    params:
      detector.profile: hu,vild
      noise: static,evidence
      planner: greedy,pouct
