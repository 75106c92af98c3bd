"""Hook specifications: the contract between lcom and its plugins.

A plugin is a module (or object) with functions marked ``@lcom.hookimpl``,
found through the ``lcom`` entry-point group::

    [project.entry-points.lcom]
    my_detectors = "my_package.lcom_plugin"

Each hook receives a ``register`` callback; call it once per component::

    @lcom.hookimpl
    def lcom_register_detectors(register):
        register("mydet", MyDetector)

``register(name, factory, description="", config=None)``: ``name`` is what a
user writes on the command line (``detector=mydet``); ``factory`` is a class
(or callable) that takes the keys of the component's config section as
keyword arguments; ``config`` is the default section (a dict) for a plugin
that ships no YAML file — lcom adds it to Hydra's config group, so
``detector=mydet`` works once the plugin is installed. A detector's config
should carry ``calibration`` (its g_L values, see :mod:`lcom.model.noise`).
Registering a name twice is an error that names both sources.
"""

from __future__ import annotations

import pluggy

hookspec = pluggy.HookspecMarker("lcom")


@hookspec
def lcom_register_detectors(register) -> None:
    """Register detectors (h_L): subclasses of :class:`lcom.run.interfaces.Detector`."""


@hookspec
def lcom_register_planners(register) -> None:
    """Register planners: subclasses of :class:`lcom.run.interfaces.Planner`."""


@hookspec
def lcom_register_environments(register) -> None:
    """Register environments: subclasses of :class:`lcom.run.interfaces.Environment`."""
