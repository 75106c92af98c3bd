name: perfect
calibration:
  static: {sigma: 0.05, tpr: 1.0, tnr: 1.0}
  threshold: 0.0
