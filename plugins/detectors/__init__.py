"""Built-in detectors (h_L)."""
