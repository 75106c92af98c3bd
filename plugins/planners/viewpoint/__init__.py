"""``planner=viewpoint``: PO-UCT over macro-actions LookFrom(viewpoint) and Find, on exact beliefs.

Modules: :mod:`.settings` (the config), :mod:`.viewpoints` (pose graph, shortest paths, viewpoints sampled
from the belief), :mod:`.sensor` (the simulated look: evidence model or static LCOM), :mod:`.search` (the
tree, the leaf value), :mod:`.planner` (the plugin). The model and its measurements: docs/planners/viewpoint.md,
"planner=viewpoint".
"""

from lcom.api import hookimpl

from .planner import ViewpointPlanner
from .settings import ViewpointConfig

__all__ = ["ViewpointPlanner", "ViewpointConfig"]


@hookimpl
def lcom_register_planners(register):
    register(
        "viewpoint",
        ViewpointPlanner,
        description="PO-UCT over LookFrom(viewpoint) and Find macro-actions: viewpoints sampled from the belief, "
                    "exact beliefs, evidence observation model, γ^steps",
        config=ViewpointConfig,
    )
