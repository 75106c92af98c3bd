"""Paraphrased expressions: a detector read with phrasings its training never saw.

A paraphrase file (YAML) holds ``templates`` with ``{colour}`` and ``{noun}`` slots, the words for each colour
(``colours``) and the nouns people use for each category (``nouns``). A look whose
named object is a (category, colour) pair is rewritten as
``templates[k % T].format(colour=colours[c][k % C], noun=nouns[cat][k % N])``, with
``k`` the look's index, so the same look always gets the same phrasing. The project ships two
hand-written files, each named on the command line (:data:`NAMED`):

* ``shipped`` (``lcom/data/paraphrases.yaml``): other sentences around the canonical colour and noun
  words ("where did I leave my red mug");
* ``other_words`` (``lcom/data/other_words.yaml``): other words for the colour and the thing: synonyms
  and shades, other names, hypernyms, attributes the thing implies, brand-like names ("have you seen the
  crimson stein", "the navy thing you sip from").

Only looks that the pair alone still identifies are rewritten (:func:`paraphrase_eligible`):
a canonical expression may need its size or a relation ("the small red mug on the
desk") when another visible object shares the pair, and then a paraphrase without
them would name two objects. A word listed under several categories or colours ("container") names
each of them, and the look is rewritten only when no other visible object is of one of them
(:meth:`Paraphrases.rewrite`). ``python -m lcom.stats paraphrases=FILE`` scores the
eligible looks with both phrasings (docs/household.md).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

#: the project's hand-written paraphrase set, what ``paraphrases=shipped`` reads
SHIPPED = Path(__file__).resolve().parents[1] / "data" / "paraphrases.yaml"
#: the project's hand-written phrasings in other words, what ``paraphrases=other_words`` reads
OTHER_WORDS = Path(__file__).resolve().parents[1] / "data" / "other_words.yaml"
#: the shipped files by the names the commands take
NAMED: dict[str, Path] = {"shipped": SHIPPED, "other_words": OTHER_WORDS}


class ParaphraseError(ValueError):
    """A paraphrase file that is missing or malformed; the message names the field."""


@dataclass(frozen=True)
class Paraphrases:
    """A paraphrase table: templates with ``{colour}`` and ``{noun}`` slots and the words for each slot."""

    templates: tuple[str, ...]
    colours: dict[str, tuple[str, ...]]
    nouns: dict[str, tuple[str, ...]]

    def words(self, category: str, colour: str, k: int) -> tuple[str, str, str] | None:
        """The template, colour word and noun of paraphrase ``k`` of (``category``, ``colour``); None if the
        file has no words for it."""
        nouns, colours = self.nouns.get(category), self.colours.get(colour)
        if not nouns or not colours:
            return None
        t = self.templates[k % len(self.templates)]
        return t, colours[(k // len(self.templates)) % len(colours)], nouns[k % len(nouns)]

    def phrase(self, category: str, colour: str, k: int) -> str | None:
        """Paraphrase ``k`` of the object (``category``, ``colour``); None if the file has no words for it."""
        w = self.words(category, colour, k)
        return w[0].format(colour=w[1], noun=w[2]) if w else None

    def rewrite(self, category: str, colour: str, k: int, target_id: int, objects_json: str) -> str | None:
        """Paraphrase ``k`` of a look's object if it names that object alone among the visible ones, else None.

        Its noun names every category that lists it, its colour word every colour that lists it: no other
        visible object may be of one of those categories and colours (:func:`paraphrase_eligible`)."""
        w = self.words(category, colour, k)
        if w is None:
            return None
        cats = [c for c, ns in self.nouns.items() if w[2] in ns]
        cols = [c for c, ws in self.colours.items() if w[1] in ws]
        if not paraphrase_eligible(category, colour, target_id, objects_json, cats, cols):
            return None
        return w[0].format(colour=w[1], noun=w[2])


def resolve(path: str | os.PathLike) -> str:
    """A paraphrase file's path: one of :data:`NAMED`'s files by its name, else ``path`` as given."""
    return str(NAMED.get(str(path), path))


def load_paraphrases(path: str | os.PathLike) -> Paraphrases:
    """Read and check a paraphrase file (or a shipped one by its name: :data:`NAMED`)."""
    from omegaconf import OmegaConf  # omegaconf is Hydra's: a plugin's import of lcom.api stays light

    path = resolve(path)
    if not os.path.isfile(path):
        raise ParaphraseError(f"paraphrase file {path!r} not found (the project's own: "
                              + ", ".join(f"paraphrases={n}" for n in NAMED) + ")")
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


def paraphrase_eligible(category: str, colour: str, target_id: int, objects_json: str,
                        categories: Iterable[str] = (), colours: Iterable[str] = ()) -> bool:
    """Whether (``category``, ``colour``) alone names the look's object: no *other* visible object shares it.

    ``objects_json``: the look's visible objects (the dataset's ``objects`` array,
    ``lcom_plugins.environments.household.dataset``). For a negative (target_id −1)
    no visible object may share the pair, else the paraphrase would name one. ``categories`` and
    ``colours``: what the paraphrase's words also name ("container": mugs, boxes, …); no other visible
    object may be of one of ``{category, *categories}`` and one of ``{colour, *colours}``.
    """
    cats, cols = {category, *categories}, {colour, *colours}
    for o in json.loads(objects_json):
        if int(o["id"]) != int(target_id) and o["category"] in cats and o["colour"] in cols:
            return False
    return True
