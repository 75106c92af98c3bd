"""Hook specifications: the contract between lcom and its plugins (docs/plugin_guide.md).

A plugin is a module (or object) with functions marked ``@hookimpl`` (from :mod:`lcom.api`), found
through the ``lcom`` entry-point group::

    [project.entry-points.lcom]
    my_detectors = "my_package.lcom_plugin"

Each hook receives a ``register`` callback (:class:`Register`); call it once per component::

    @hookimpl
    def lcom_register_detectors(register):
        register("mydet", MyDetector, "what it is", config=MyDetectorConfig)

Registering a name twice is an error that names both sources.
"""

from __future__ import annotations

from typing import Any, Callable, Protocol

import pluggy

PROJECT = "lcom"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


class Register(Protocol):
    """The callback each hook receives: ``register(name, factory, description="", config=None, train_config=None)``.

    - ``name``: what a user writes on the command line (``detector=mydet``);
    - ``factory``: a class (or callable) taking the keys of the component's config section as keyword
      arguments;
    - ``description``: one line for ``python -m lcom plugins``;
    - ``config``: the default config section, a dataclass (typed options, checked by Hydra) or a dict
      (for example :func:`lcom.api.load_config` of a YAML file); lcom adds it to Hydra's config group, so
      ``detector=mydet`` works once the plugin is installed. A detector's config should carry
      ``calibration`` (its g_L values, docs/design.md §4);
    - ``train_config``: a trainable detector's ``train.*`` section (a dataclass or a dict), read by
      ``python -m lcom.train detector=mydet``, which calls the factory's ``train_from_config``.
    """

    def __call__(
        self,
        name: str,
        factory: Callable[..., Any],
        description: str = "",
        config: dict | type | None = None,
        train_config: dict | type | None = None,
    ) -> None: ...


@hookspec
def lcom_register_detectors(register: Register) -> None:
    """Register detectors (h_L): subclasses of :class:`lcom.api.Detector`."""


@hookspec
def lcom_register_planners(register: Register) -> None:
    """Register planners: subclasses of :class:`lcom.api.Planner`."""


@hookspec
def lcom_register_environments(register: Register) -> None:
    """Register environments: subclasses of :class:`lcom.api.Environment`."""
