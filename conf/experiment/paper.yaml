# @package _global_
# The paper's evaluation (its Table 1 and Figs. 4-5) on the household `paper` suite: 30 targets,
# 3 repeats with different planner seeds, for each detector every g_L variant — static, dynamic σ,
# dynamic ε (ε_TPR for hu, ε_TNR for vild, as the paper), dynamic both — plus our calibrated curve
# and confidence as evidence, the simulated sensor of each detector as its upper bound, and each detector
# with evidence on held-out mesh objects in dressed rooms (*_evidence_assets: needs ".[assets]"), and each detector
# with evidence under the default planner (*_evidence_viewpoint; every other row plans with planner=pouct). Each
# variant names its planner, this file none: a sweep puts +paper_variant before +experiment, and of two planner
# overrides the later wins. SPL's
# shortest path l_i comes from the perfect sensor, run beside every job (spl_reference).
#   python -m lcom -m +experiment=paper hydra.sweep.dir=runs/paper
#   python -m lcom.report runs/paper --markdown runs/paper/table.md --plot runs/paper/bars.png
# (+experiment=paper_large: the same on the 300-task `large` suite.)
defaults:
  - override /env: household
  - override /hydra/launcher: joblib

env:
  suite: paper
tasks: null     # the whole suite
repeats: 3
quiet: true

hydra:  # joblib runs a job per core (its n_jobs -1); hydra/launcher=ray (or submitit_*) works the same
  sweeper:
    params:
      +paper_variant: >-
        hu_static,hu_dynamic_sigma,hu_dynamic_tpr,hu_dynamic_both,hu_calibrated,hu_evidence,
        vild_static,vild_dynamic_sigma,vild_dynamic_tnr,vild_dynamic_both,vild_calibrated,vild_evidence,
        simulated_hu,simulated_vild,hu_evidence_assets,vild_evidence_assets,
        hu_evidence_viewpoint,vild_evidence_viewpoint
