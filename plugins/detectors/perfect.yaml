# detector=perfect's calibration (it has no options; PerfectConfig in simulated.py registers it).
calibration:
  static: {sigma: 0.05, tpr: 1.0, tnr: 1.0}
  threshold: 0.0
