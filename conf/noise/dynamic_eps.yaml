mode: dynamic_eps
null_policy: low_bin
