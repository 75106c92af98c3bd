# @package _global_
# Confidence as evidence on household rooms with the trained detectors (docs/results.md):
# static noise vs noise=evidence, PO-UCT (planning_model auto: the evidence model when noise=evidence).
#   python -m lcom -m +experiment=evidence_household env.suite=large hydra.sweep.dir=runs/evidence_large
#   python -m lcom.report runs/evidence_large
defaults:
  - override /env: household
  - override /planner: pouct

tasks: null   # the whole suite: paper (30 tasks) or large (300)
quiet: true

hydra:
  sweeper:
    params:
      detector: vild,hu
      noise: static,evidence
