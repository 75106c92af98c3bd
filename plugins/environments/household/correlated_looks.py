"""Looks for a correlated object as a search takes them: the data its own evidence densities are fitted on.

With ``correlated=`` a search for a target T asks the detector, on every Look, for the expression of a
correlated object C beside T's (docs/design.md §10, "A correlated object's detections"). Those looks are not
a target's looks: C is often absent from T's room (the detector then answers a query for something that is
not there at all), and C's expression is its bare noun ("the box"). Fitting C's event rates and confidence
densities on the target's looks reads a detector that always answers as evidence of a C in view; these
looks are C's own (``python -m lcom_plugins.environments.household.dataset --looks correlated``):

- T is any object the sampler may name; C = the co-occurrence table's choice for T's category
  (``correlated=auto``), and C's cell that of its object nearest T in T's room (as the search's);
- the expression is C's (``language.phrase({"category": C})``);
- a positive is a look from a pose whose fan region holds C's cell; a negative one whose region does not,
  or any pose in a room with no C (``negative_kind`` ``hidden`` or ``absent``).

``python -m lcom.stats detector=<name> data=<these looks> split=val`` then fits C's rates and densities, which
a detector's config holds as ``calibration.correlated.evidence``.
"""

from __future__ import annotations

import numpy as np

from . import language
from .cooccurrence import nearest_in_room


def correlated_look(sampler, fan, table, in_view: bool, tries: int = 30) -> dict | None:
    """One look for C (module docstring) from ``sampler``'s scene, with C's cell in the fan or not; None if the
    scene has no such look (no T with a C, or C never in view)."""
    scene, rng = sampler.scene, sampler.rng
    for _ in range(tries):
        i = sampler._pick()
        if i is None:
            return None
        category = table.choose_correlated(scene.objects[i].category)
        if category is None or category == scene.objects[i].category:
            continue
        j = nearest_in_room(scene, i, category)
        if j is None and in_view:
            continue
        cand = sampler.poses if j is None else [p for p in sampler.poses
                                                if fan.contains(p, tuple(scene.objects[j].cell)) == in_view]
        if not cand:
            continue
        pose = rng.choice(cand)
        T, rgb, depth, seg = sampler._render(pose)
        kind = "" if in_view else ("hidden" if j is not None else "absent")
        expr = language.phrase({"category": category})
        colour = scene.objects[j].colour if j is not None else ""
        rec = sampler._record(pose, T, rgb, depth, seg, expr, category, colour, -1 if j is None else j, kind)
        rec["mask"] = (seg == j) if in_view else np.zeros(seg.shape, dtype=bool)  # C's pixels (maybe none in V)
        rec["target_pixels"] = int(rec["mask"].sum())
        return rec
    return None
