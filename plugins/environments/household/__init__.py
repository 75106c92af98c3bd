"""``env=household``: the embedded household simulator (MuJoCo, RGB-D + instance masks).

Procedural kitchens, living rooms, bedrooms and bathrooms (:mod:`.scene`),
an object library of household categories (:mod:`.objects`), unique referring
expressions (:mod:`.language`), rendering (:mod:`.render`), task suites
(:mod:`.suites`), a detector-training dataset builder (:mod:`.dataset`) and a
gymnasium wrapper (:mod:`.gym_env`). See docs/household.md.

MuJoCo is imported only when a scene is first rendered, so listing plugins
stays fast.
"""

from __future__ import annotations

from lcom.api import hookimpl

from .env import HouseholdEnv
from .settings import HouseholdConfig

__all__ = ["HouseholdEnv"]


@hookimpl
def lcom_register_environments(register):
    register(
        "household",
        HouseholdEnv,
        description="procedural household rooms rendered RGB-D with MuJoCo; referring expressions; paper/large/big suites",
        config=HouseholdConfig,  # a structured config: types checked at compose time, values by HouseholdConfig
    )
