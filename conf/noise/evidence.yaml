# Confidence as evidence (docs/design.md §4b): the look is the pair (z, c), and the belief is
# updated with p(z, c | o) = Σ_e P(e | o) p(z | e, o) p(c | e), the event rates and densities
# fitted by `python -m lcom.stats detector=<name> split=val` (calibration.evidence).
mode: evidence
