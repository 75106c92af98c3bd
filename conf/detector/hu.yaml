# detector=hu: the Hu-style referring-expression segmenter (plugins/detectors/hu).
name: hu
checkpoint: null          # null → shipped hu_negatives.pt; also hu_no_negatives, or a path
threshold: null           # raw-score (logit) mask threshold; null → the checkpoint's tuned one (meta.threshold)
min_pixels: null          # smaller masks are NULL; null → the checkpoint's tuned value (meta.min_pixels, else 2)
min_confidence: null      # masks with a lower mean raw score are NULL; null → the checkpoint's (meta.min_confidence, else none)
component: total          # blob to project: total (highest total score) | peak | all
num_threads: null
device: cpu
# g_L values (DESIGN.md §5), measured by `python -m lcom.stats detector=hu` on the
# held-out household test split (200 positives, 196 negatives; MODEL_CARD.md).
# Bins and curve were fitted with null_policy=reported (a null's confidence is the
# image's max raw score, which is informative here): use noise.null_policy=reported.
calibration:
  static: {sigma: 0.52, tpr: 0.25, tnr: 0.867}
  threshold: -0.259
  high: {sigma: 0.52, tpr: 0.299, tnr: 0.634}
  low: {sigma: 0.52, tpr: 0.0, tnr: 1.0}
  curve:   # noise=calibrated
    confidence: [-3.1105, -0.618, -0.0285, 0.2521, 0.5131]
    sigma: [0.52, 0.52, 0.52, 0.5363, 0.5138]
    tpr: [0.0769, 0.0357, 0.02, 0.2407, 0.52]
    tnr: [0.9928, 0.991, 0.986, 0.4522, 0.2669]
