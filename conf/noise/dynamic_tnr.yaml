# the paper's dynamic ε for ViLD: ε_TNR from the confidence bin, σ and ε_TPR static
mode: dynamic_tnr
# reported: a null look's confidence (e.g. the image's max raw score) is binned like any
# other; low_bin: the paper's rule, every null falls in the low bin (docs/results.md).
null_policy: reported
