"""One sentence naming several targets, and back: "the red mug and the blue book" ↔ two expressions.

A multi-target task (docs/design.md §9) is asked for in one sentence. The
sentence lists the expressions with commas and a final "and" (an Oxford comma
is allowed)::

    join_expressions(["the red mug", "the blue book"])          == "the red mug and the blue book"
    join_expressions(["the mug", "the bowl", "the book"])       == "the mug, the bowl and the book"

:func:`split_expressions` reads such a sentence back. An "and" or a comma can
also sit inside one expression ("the black and white vase", "the mug left of
the salt and pepper"); the split is unambiguous when each expression begins
with a determiner ("the", "a", "an", "my", ...): a piece that does not begin
with one continues the expression before it. Without any determiner every
separator splits ("salt, pepper and vinegar" → three). Given the expected
number of targets, a sentence that does not split into exactly that many is
an error naming what it found.
"""

from __future__ import annotations

import re

#: words that begin a new noun phrase: a piece starting with one opens a new expression
DETERMINERS = frozenset({"the", "a", "an", "my", "our", "your", "his", "her", "their", "this", "that", "these",
                         "those", "some", "one", "any"})

# a separator: ", and", "," or " and " (case-insensitive, any spacing around it)
_SEP = re.compile(r"\s*,\s*and\s+|\s*,\s*|\s+and\s+", re.IGNORECASE)


class ExpressionError(ValueError):
    """A sentence that does not name the expected number of targets."""


def join_expressions(expressions) -> str:
    """"a", "a and b", "a, b and c": the one sentence that names every target (inverse of :func:`split_expressions`)."""
    ex = [str(e).strip() for e in expressions]
    if not ex or any(not e for e in ex):
        raise ExpressionError(f"every target needs a non-empty expression, got {list(expressions)!r}")
    if len(ex) == 1:
        return ex[0]
    return ", ".join(ex[:-1]) + " and " + ex[-1]


def _starts_phrase(piece: str) -> bool:
    words = piece.split(None, 1)
    return bool(words) and words[0].lower() in DETERMINERS


def split_expressions(sentence: str, n: int | None = None) -> list[str]:
    """The expressions a sentence names, in order; with ``n``, exactly ``n`` of them or an :class:`ExpressionError`.

    Pieces between separators that begin with a determiner open an expression;
    the others are glued back onto the expression before them with the
    separator they had. If no piece (after the first) begins with a
    determiner, every piece is an expression.
    """
    s = " ".join(str(sentence).split())
    if not s:
        raise ExpressionError("the sentence is empty; say what to find")
    pieces, seps, pos = [], [], 0
    for m in _SEP.finditer(s):
        pieces.append(s[pos:m.start()])
        seps.append(m.group(0))
        pos = m.end()
    pieces.append(s[pos:])
    if n == 1:
        return [s]  # one target: the sentence is its expression, "and" and commas included
    if any(not p.strip() for p in pieces):
        raise ExpressionError(f"{sentence!r} has an empty expression between separators")
    if any(_starts_phrase(p) for p in pieces[1:]):
        out = [pieces[0]]
        for sep, p in zip(seps, pieces[1:]):
            if _starts_phrase(p):
                out.append(p)
            else:
                out[-1] = out[-1] + sep + p
    else:
        out = pieces
    out = [p.strip() for p in out]
    if n is not None and len(out) != n:
        raise ExpressionError(f"{sentence!r} names {len(out)} target(s) ({'; '.join(out)}), expected {n}; "
                              "begin each expression with 'the' or 'a' and separate them with ',' or 'and'")
    return out
