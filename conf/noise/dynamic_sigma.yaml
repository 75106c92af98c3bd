mode: dynamic_sigma
null_policy: low_bin
