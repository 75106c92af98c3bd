mode: static
null_policy: low_bin
