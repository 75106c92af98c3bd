# The default: noise=evidence when the detector's calibration carries fitted evidence densities
# (calibration.evidence; hu, vild, a simulated sensor with detector.profile), else dynamic_both
# (the paper's two-bin g_L: the simulated sensor's own generative model). Runs record the mode chosen.
mode: auto
