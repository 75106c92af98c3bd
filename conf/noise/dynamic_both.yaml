mode: dynamic_both
null_policy: low_bin
