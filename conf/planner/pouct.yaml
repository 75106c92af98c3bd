# PO-UCT through pomdp_py (plugins/planners/pouct; docs/pouct.md).
# The paper's settings: depth 3, exploration constant 10000, γ from the problem (0.9).
name: pouct
max_depth: 3              # tree depth bound (pomdp_py stops at depth > max_depth: 4 tree actions)
exploration_const: 10000.0
num_sims: 2000            # simulations per step: reproducible (null: use planning_time only)
planning_time: null       # seconds per step (whichever budget ends first; not reproducible)
discount: null            # null: the problem's γ
find_top_k: 3             # Find candidates: the k most probable cells + detections in the simulated history
rollout: heuristic        # heuristic | random
rollout_epsilon: 0.2      # heuristic rollout: probability of a random Move/Look
view_fraction: 0.8        # heuristic rollout heads for views holding >= this share of the best view's mass
num_visits_init: 0
value_init: 0.0
tree_reuse: true
