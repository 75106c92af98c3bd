# the paper's dynamic ε for ViLD: ε_TNR from the confidence bin, σ and ε_TPR static
mode: dynamic_tnr
