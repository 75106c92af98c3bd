mode: dynamic_both
