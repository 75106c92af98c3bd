mode: static
