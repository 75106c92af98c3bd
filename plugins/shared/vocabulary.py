"""The household scenes' words: every word their expressions can contain, and their object library.

Source: the household environment, which generates the referring
expressions (plugins/environments/household/language.py: templates, the
furniture and viewpoint phrases; household/objects.py: the categories with
the colours each comes in). Reader: the vild detector, which trains its
captions on the library's (category) and (category, colour) specs
(vild/train.py) and checks that its evaluation's synonyms lie outside the
generator's words (vild/evaluate.py).

Why a shared module that re-exports, and not a core module that holds the
words: the vocabulary is not free-standing data about object words. It is
what one environment's generator can say, computed from that generator's
templates and object library, and a catalogued mesh object adds words to it.
Moved into the core (``lcom/model/``, the paper's math) it would be a copy that
drifts from the generator, and the core would then know one environment's
scenes. So the words stay where they are made, and a plugin that needs them
imports this module at its top, in plain sight, instead of reaching into
another plugin's package inside a function; this module is the one place
that names the household modules as a dependency of another plugin.
"""

from __future__ import annotations

from lcom_plugins.environments.household.language import SIDE_PHRASES, VOCABULARY, all_words, parse, tokenize
from lcom_plugins.environments.household.objects import CATEGORIES, COLOURS, SIZES, Category

__all__ = ["CATEGORIES", "COLOURS", "SIDE_PHRASES", "SIZES", "VOCABULARY", "Category", "all_words", "parse",
           "tokenize"]
