"""Paraphrased expressions: a detector read with phrasings its training never saw.

A paraphrase file (YAML; the project's hand-written set ships as
``lcom/data/paraphrases.yaml``, named ``shipped`` on the command line)
holds ``templates`` with ``{colour}`` and ``{noun}`` slots, the words for each colour
(``colours``) and the nouns people use for each category (``nouns``). A look whose
named object is a (category, colour) pair is rewritten as
``templates[k % T].format(colour=colours[c][k % C], noun=nouns[cat][k % N])``, with
``k`` the look's index, so the same look always gets the same phrasing.

Only looks that the pair alone still identifies are rewritten (:func:`paraphrase_eligible`):
a canonical expression may need its size or a relation ("the small red mug on the
desk") when another visible object shares the pair, and then a paraphrase without
them would name two objects. ``python -m lcom.stats paraphrases=FILE`` scores the
eligible looks with both phrasings (docs/household.md).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

#: the project's hand-written paraphrase set, what ``paraphrases=shipped`` reads
SHIPPED = Path(__file__).resolve().parents[1] / "data" / "paraphrases.yaml"


class ParaphraseError(ValueError):
    """A paraphrase file that is missing or malformed; the message names the field."""


@dataclass(frozen=True)
class Paraphrases:
    """A paraphrase table: templates with ``{colour}`` and ``{noun}`` slots and the words for each slot."""

    templates: tuple[str, ...]
    colours: dict[str, tuple[str, ...]]
    nouns: dict[str, tuple[str, ...]]

    def phrase(self, category: str, colour: str, k: int) -> str | None:
        """Paraphrase ``k`` of the object (``category``, ``colour``); None if the file has no words for it."""
        nouns, colours = self.nouns.get(category), self.colours.get(colour)
        if not nouns or not colours:
            return None
        t = self.templates[k % len(self.templates)]
        return t.format(colour=colours[(k // len(self.templates)) % len(colours)], noun=nouns[k % len(nouns)])


def load_paraphrases(path: str) -> Paraphrases:
    """Read and check a paraphrase file (``"shipped"``: :data:`SHIPPED`)."""
    from omegaconf import OmegaConf  # omegaconf is Hydra's: a plugin's import of lcom.api stays light

    path = SHIPPED if str(path) == "shipped" else path
    if not os.path.isfile(str(path)):
        raise ParaphraseError(f"paraphrase file {str(path)!r} not found (the project's own: paraphrases=shipped)")
    d = OmegaConf.to_container(OmegaConf.load(str(path)))
    if not isinstance(d, dict):
        raise ParaphraseError(f"{path}: expected a mapping with templates, colours and nouns")
    templates = d.get("templates")
    if not isinstance(templates, list) or not templates or not all(isinstance(t, str) for t in templates):
        raise ParaphraseError(f"{path}: 'templates' must be a non-empty list of strings")
    for t in templates:
        if "{colour}" not in t or "{noun}" not in t:
            raise ParaphraseError(f"{path}: template {t!r} must hold both {{colour}} and {{noun}}")
    words = {}
    for key in ("colours", "nouns"):
        m = d.get(key)
        if not isinstance(m, dict) or not m:
            raise ParaphraseError(f"{path}: '{key}' must map each word to a list of phrasings")
        for k, v in m.items():
            if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
                raise ParaphraseError(f"{path}: '{key}.{k}' must be a non-empty list of strings")
        words[key] = {str(k): tuple(v) for k, v in m.items()}
    return Paraphrases(tuple(templates), words["colours"], words["nouns"])


def paraphrase_eligible(category: str, colour: str, target_id: int, objects_json: str) -> bool:
    """Whether (``category``, ``colour``) alone names the look's object: no *other* visible object shares it.

    ``objects_json``: the look's visible objects (the dataset's ``objects`` array,
    ``lcom_plugins.environments.household.dataset``). For a negative (target_id −1)
    no visible object may share the pair, else the paraphrase would name one.
    """
    for o in json.loads(objects_json):
        if int(o["id"]) != int(target_id) and o["category"] == category and o["colour"] == colour:
            return False
    return True
