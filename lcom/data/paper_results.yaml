# The seed paper's own results (Nguyen, Hrosinkov, Rosen, Tellex, IROS 2023, Table 1: AI2-THOR, 30 targets,
# 3 repeats), per detector and g_L variant as lcom names them: completion and SPL. The paper's "dynamic" row
# for Hu set σ and ε_TPR from the confidence, for ViLD ε_TNR (lcom's dynamic_tpr and dynamic_tnr rows).
# `python -m lcom.report DIR --paper` shows them beside the matching runs.
hu:
  static: {completion: 0.46, spl: 0.30}
  dynamic_tpr: {completion: 0.66, spl: 0.45}
vild:
  static: {completion: 0.30, spl: 0.21}
  dynamic_tnr: {completion: 0.578, spl: 0.34}
