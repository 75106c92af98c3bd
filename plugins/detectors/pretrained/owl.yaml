# detector=owl's g_L calibration (its options, with their types and defaults, are in settings.py).
# A placeholder prior, NOT fitted to any real model's looks: nothing here could download the pretrained
# weights. With the pretrained model on your machine, fit g_L and the evidence densities on looks of your
# scenes and pass them as a preset (MODEL_CARD.md):
#   python -m lcom.stats detector=owl detector.model=<folder or hub id> data=<looks> split=val
# Until then noise=auto runs the paper's two-bin dynamic g_L with these values.
calibration:
  static: {sigma: 0.1, tpr: 0.6, tnr: 0.8}
  threshold: 0.5
  high: {sigma: 0.05, tpr: 0.7, tnr: 0.8}
  low: {sigma: 0.2, tpr: 0.4, tnr: 0.8}
