# detector=hu: the Hu-style referring-expression segmenter (plugins/detectors/hu).
name: hu
checkpoint: null          # null → shipped hu_negatives.pt; also hu_no_negatives, or a path
threshold: null           # raw-score (logit) mask threshold; null → the checkpoint's tuned one (meta.threshold)
min_pixels: 2             # smaller masks are NULL
component: total          # blob to project: total (highest total score) | peak | all
num_threads: null
device: cpu
# g_L values (DESIGN.md §5), measured by `python -m lcom.stats detector=hu` on the
# household test split (see plugins/detectors/hu/MODEL_CARD.md).
calibration:
  static: {sigma: 1.0, tpr: 0.6, tnr: 0.9}
  threshold: 1.0
  high: {sigma: 0.6, tpr: 0.7}
  low: {sigma: 1.0, tpr: 0.5}
