name: greedy
find_threshold: 0.5
max_look_repeats: 3
