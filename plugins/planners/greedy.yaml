name: greedy
find_threshold: 0.5
max_look_repeats: 3
utility: rate     # rate: b(V(p)) / (d + 1); gain: b(V(p)) ε_TPR R_find + R_move d
