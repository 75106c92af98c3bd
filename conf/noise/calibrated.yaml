mode: calibrated
