# detector=hu: the Hu-style referring-expression segmenter (plugins/detectors/hu).
name: hu
checkpoint: null          # null → shipped hu_negatives.pt; also hu_no_negatives, or a path
threshold: null           # raw-score (logit) mask threshold; null → the checkpoint's tuned one (meta.threshold)
min_pixels: null          # smaller masks are NULL; null → the checkpoint's tuned value (meta.min_pixels, else 2)
min_confidence: null      # masks with a lower mean raw score are NULL; null → the checkpoint's (meta.min_confidence, else none)
component: total          # blob to project: total (highest total score) | peak | all
num_threads: null
device: cpu
# g_L values (docs/design.md §5), measured by `python -m lcom.stats detector=hu` on the
# held-out household_large validation split (591 positives, 597 negatives; the
# test split only reports: MODEL_CARD.md). Bins and curve were fitted with
# null_policy=reported (a null's confidence is the image's max raw score, which
# is informative here): use noise.null_policy=reported.
calibration:
  static: {sigma: 0.289, tpr: 0.225, tnr: 0.936}
  threshold: -0.265
  high: {sigma: 0.289, tpr: 0.268, tnr: 0.797}
  low: {sigma: 0.289, tpr: 0.0, tnr: 1.0}
  curve:   # noise=calibrated
    confidence: [-3.8822, -0.8244, 0.0778, 0.3128, 0.527]
    sigma: [0.2895, 0.2895, 0.2895, 0.4083, 0.256]
    tpr: [0.03, 0.0138, 0.0073, 0.155, 0.5019]
    tnr: [0.9988, 0.9986, 0.9979, 0.6884, 0.4468]
