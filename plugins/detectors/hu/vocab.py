"""Vocabulary and tokenizer of the Hu-style segmenter's expression encoder.

Words are lower-cased alphanumeric runs ("the red mug, on the left" →
``the red mug on the left``). Index 0 is padding, index 1 is ``<unk>``: a word
the vocabulary has never seen maps to ``<unk>`` instead of failing, so a user's
phrasing degrades gracefully (the remaining words still condition the mask).
"""

from __future__ import annotations

import re
from collections import Counter
from typing import Iterable, Sequence

PAD, UNK = "<pad>", "<unk>"
_WORD = re.compile(r"[a-z0-9]+")


def words(expression: str) -> list[str]:
    """The expression's words: lower-cased alphanumeric runs."""
    return _WORD.findall(str(expression).lower())


class Vocabulary:
    """Word ↔ index table; ``<pad>`` = 0, ``<unk>`` = 1."""

    def __init__(self, tokens: Sequence[str]):
        tokens = list(tokens)
        if tokens[:2] != [PAD, UNK]:
            raise ValueError(f"a vocabulary starts with {PAD!r}, {UNK!r}; got {tokens[:2]!r}")
        if len(set(tokens)) != len(tokens):
            raise ValueError("vocabulary tokens must be unique")
        self.tokens = tokens
        self.index = {t: i for i, t in enumerate(tokens)}

    @classmethod
    def build(cls, expressions: Iterable[str], extra_words: Iterable[str] = (), min_count: int = 1) -> Vocabulary:
        """Vocabulary of the words in ``expressions`` (seen ≥ ``min_count`` times) plus ``extra_words``."""
        counts = Counter(w for e in expressions for w in words(e))
        vocab = {w for w, n in counts.items() if n >= min_count}
        vocab |= {w for e in extra_words for w in words(e)}
        return cls([PAD, UNK, *sorted(vocab)])

    def __len__(self) -> int:
        return len(self.tokens)

    def encode(self, expression: str) -> list[int]:
        """Token ids of ``expression``; unknown words → ``<unk>``. Raises ValueError if it has no word."""
        ids = [self.index.get(w, 1) for w in words(expression)]
        if not ids:
            raise ValueError(
                f"the expression {expression!r} has no words; say what to find, e.g. 'the red mug'"
            )
        return ids

    def unknown_words(self, expression: str) -> list[str]:
        """Words of ``expression`` that are not in the vocabulary (they encode as ``<unk>``)."""
        return [w for w in words(expression) if w not in self.index]
