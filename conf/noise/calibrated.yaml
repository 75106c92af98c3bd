mode: calibrated
null_policy: reported
