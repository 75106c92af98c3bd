mode: dynamic_eps
