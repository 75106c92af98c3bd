# the paper's dynamic ε for the Hu segmenter: ε_TPR from the confidence bin, σ and ε_TNR static
mode: dynamic_tpr
