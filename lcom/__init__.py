"""lcom: visual object search with Language-Conditioned Observation Models.

Plugins import only the marker: ``from lcom import hookimpl``.
"""

import pluggy

__version__ = "0.2.0"

hookimpl = pluggy.HookimplMarker("lcom")

__all__ = ["hookimpl", "__version__"]
