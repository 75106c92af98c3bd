"""Each planner's page lists every option of its structured config with the default the code has.

The options are read from the dataclasses the plugins register (``PouctConfig``, ``ViewpointConfig``,
``GreedyConfig``), so an option added, removed or given another default fails here until its page says so.
"""

from __future__ import annotations

import dataclasses
import re

import pytest
import yaml
from _docs import DOCS


def _configs():
    from lcom_plugins.planners.greedy import GreedyConfig
    from lcom_plugins.planners.pouct.settings import PouctConfig
    from lcom_plugins.planners.viewpoint.settings import ViewpointConfig

    return {"pouct": PouctConfig, "viewpoint": ViewpointConfig, "greedy": GreedyConfig}


def settings_table(page) -> dict[str, str]:
    """key -> default cell, from the page's table whose header starts `| key | default |`."""
    out, in_table = {}, False
    for line in page.read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            in_table = False
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[:2] == ["key", "default"]:
            in_table = True
            continue
        if in_table and not set(line) <= set("|-: "):
            keys = re.findall(r"`([a-z_]+)`", cells[0])
            defaults = [d.strip() for d in cells[1].split(",")] if len(keys) > 1 else [cells[1]]
            assert len(defaults) == len(keys), f"{page.name}: row {cells[0]!r} has {len(defaults)} defaults"
            out.update(zip(keys, defaults))
    return out


@pytest.mark.parametrize("planner", ["pouct", "viewpoint", "greedy"])
def test_the_page_lists_every_option_with_its_default(planner):
    page = DOCS / "planners" / f"{planner}.md"
    table = settings_table(page)
    fields = {f.name: f.default for f in dataclasses.fields(_configs()[planner]) if f.name != "name"}
    missing = sorted(set(fields) - set(table))
    extra = sorted(set(table) - set(fields))
    assert not missing, f"docs/planners/{planner}.md's settings table lacks {missing}"
    assert not extra, f"docs/planners/{planner}.md lists {extra}, which planner={planner} does not have"
    for key, default in fields.items():
        shown = yaml.safe_load(table[key].replace("−", "-"))
        assert shown == default, f"docs/planners/{planner}.md: {key} defaults to {default!r}, the page says {table[key]!r}"
