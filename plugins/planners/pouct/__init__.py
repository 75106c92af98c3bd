"""``planner=pouct``: PO-UCT through pomdp_py with lean search models.

Modules: :mod:`.state` (s = (o_d, r)), :mod:`.actions`, :mod:`.transition`,
:mod:`.observation` (the fixed fan sensor), :mod:`.reward`, :mod:`.policy`
(action set with pruned Finds, rollout policy), :mod:`.belief` (root-state
sampler over the core belief), :mod:`.tables` (precomputed tables),
:mod:`.search` (POUCT with a lean rollout), :mod:`.planner` (the plugin).
Listing plugins imports only this module and :mod:`.planner`; pomdp_py is
imported when an episode starts.
"""

from lcom.api import hookimpl

from .planner import PouctPlanner
from .settings import PouctConfig

__all__ = ["PouctPlanner"]


@hookimpl
def lcom_register_planners(register):
    register(
        "pouct",
        PouctPlanner,
        description="PO-UCT (pomdp_py) with lean models, pruned Find(X,Y), belief-based leaf value, heuristic action prior",
        config=PouctConfig,  # a structured config: types checked at compose time, values by PouctConfig
    )
