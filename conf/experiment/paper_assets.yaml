# @package _global_
# The paper's evaluation (conf/experiment/paper.yaml) where it is not at a ceiling: the `paper` suite's rooms
# dressed with the asset packs' textures, every target a catalogued mesh object nobody here trained on (held-out
# assets of seen categories; docs/household.md; needs ".[assets]"). Each detector family runs as its best preset
# on these objects (hu_mixed, vild_mixed: trained on mixed scenes), every g_L variant of the paper plus the
# calibrated curve and evidence, with the paper's PO-UCT, the simulated upper bound of each, and evidence under
# the default planner (*_evidence_viewpoint). Each variant names its planner (see paper.yaml).
#   python -m lcom -m +experiment=paper_assets hydra.sweep.dir=runs/paper_assets
#   python -m lcom.report runs/paper_assets --markdown runs/paper_assets/table.md
# (+experiment=paper_assets_large: the same on the held-out-asset tasks of the `large` suite.)
defaults:
  - override /env: household
  - override /hydra/launcher: joblib

env:
  suite: paper
  objects: assets
  split: heldout_asset
  world: assets
tasks: null     # the whole suite
repeats: 3
quiet: true

hydra:
  sweeper:
    params:
      +paper_assets_variant: >-
        hu_mixed_static,hu_mixed_dynamic_sigma,hu_mixed_dynamic_tpr,hu_mixed_dynamic_both,hu_mixed_calibrated,
        hu_mixed_evidence,vild_mixed_static,vild_mixed_dynamic_sigma,vild_mixed_dynamic_tnr,vild_mixed_dynamic_both,
        vild_mixed_calibrated,vild_mixed_evidence,simulated_hu_mixed,simulated_vild_mixed,
        hu_mixed_evidence_viewpoint,vild_mixed_evidence_viewpoint
