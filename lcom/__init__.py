"""lcom: visual object search with Language-Conditioned Observation Models.

A plugin imports what it needs from :mod:`lcom.api`, the public API (docs/plugin_guide.md).
"""

__version__ = "0.2.0"

__all__ = ["__version__"]
