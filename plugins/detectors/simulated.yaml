# detector=simulated's calibration (its options, with their types and defaults, are SimulatedConfig in
# simulated.py). The sensor samples (z, c) from the LCOM itself; its true noise is this calibration
# read with dynamic_both semantics, so noise=dynamic_both is the upper bound. With detector.profile=<name>
# the named detector's fitted calibration replaces this one.
calibration:   # the Hu-style bins of the paper (docs/design.md §5)
  static: {sigma: 0.827, tpr: 0.6, tnr: 0.918}
  threshold: 1.0
  high: {sigma: 0.6, tpr: 0.7}
  low: {sigma: 1.0, tpr: 0.5}
  # noise=calibrated: the same two bins as a continuous curve (a step at c = 1)
  curve:
    confidence: [0.0, 0.999, 1.0, 2.0]
    sigma: [1.0, 1.0, 0.6, 0.6]
    tpr: [0.5, 0.5, 0.7, 0.7]
    tnr: [0.918, 0.918, 0.918, 0.918]
