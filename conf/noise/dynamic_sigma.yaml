mode: dynamic_sigma
