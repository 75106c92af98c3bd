"""The docs read as a manual: no page too long, no history in the product's pages.

- no Markdown file under docs/, nor README.md, exceeds 600 lines; a planner page (docs/planners/) 400;
- no doc (README, docs/, CHANGELOG) cites a commit (a 7–40 hex-digit word in backticks, or "commit abc1234")
  or speaks of the work's sessions, issues or stages; the history goes to CHANGELOG.md by version and date.
"""

from __future__ import annotations

import re

import pytest
from _docs import DOCS, markdown_files, product_files, rel

MAX_LINES = 600
MAX_PLANNER_LINES = 400

# a hex word of 7-40 digits in backticks, with a digit and a letter in it (`defaced` is a word, `1000000` a number)
HASH_IN_BACKTICKS = re.compile(r"`(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}`")
COMMIT_CITED = re.compile(r"\bcommits?\s+`?[0-9a-f]{7,40}\b", re.IGNORECASE)
# the work's own bookkeeping; "session" as a product term (the robot server's client sessions) is allowed
HISTORY = [
    re.compile(r"\bsession[- ]?\d+", re.IGNORECASE),
    re.compile(r"\b(this|that|the same|same|an earlier|earlier|a previous|previous|a later|later|the last|the next|"
               r"another|a prior|prior|one|each) (work(ing)? )?sessions?\b(?! (id|field|key))", re.IGNORECASE),
    re.compile(r"\bissues?\s*#?\d+", re.IGNORECASE),
    re.compile(r"\bstage[- ]?\d+", re.IGNORECASE),
    re.compile(r"\bthe first run\b", re.IGNORECASE),
    re.compile(r"\b(was|were) more loaded\b|\bthe machine was\b", re.IGNORECASE),
]


def _lines(p):
    return p.read_text(encoding="utf-8").splitlines()


def test_there_are_docs():
    assert (DOCS / "planners").is_dir()
    assert len(markdown_files()) > 5


@pytest.mark.parametrize("path", markdown_files(), ids=rel)
def test_no_doc_exceeds_its_length(path):
    n = len(_lines(path))
    limit = MAX_PLANNER_LINES if path.parent == DOCS / "planners" else MAX_LINES
    assert n <= limit, f"{rel(path)} has {n} lines, more than {limit}: split it"


def _hits(path, patterns):
    out = []
    for i, line in enumerate(_lines(path), 1):
        for pat in patterns:
            m = pat.search(line)
            if m:
                out.append(f"{rel(path)}:{i}: {m.group(0)!r} in {line.strip()[:120]!r}")
    return out


@pytest.mark.parametrize("path", product_files(), ids=rel)
def test_no_commit_citations(path):
    hits = _hits(path, [HASH_IN_BACKTICKS, COMMIT_CITED])
    assert not hits, "commit hashes in a product doc (history goes to CHANGELOG.md by version and date):\n" + \
        "\n".join(hits)


@pytest.mark.parametrize("path", product_files(), ids=rel)
def test_no_sessions_issues_or_stages(path):
    hits = _hits(path, HISTORY)
    assert not hits, "a product doc speaks of the work's history (sessions, issues, stages, first runs):\n" + \
        "\n".join(hits)


def test_the_patterns_catch_what_they_should():
    bad = ["at commit 2420dd1", "commit `5c6360a`", "see `6eb0742`", "session 10's operating point",
           "the stage-3 hu weights", "issue 12", "issue #4", "measured in the same session", "the first run had",
           "the machine was more loaded then"]
    good = ["`decade`", "`1000000`", "the `session` that `start` returns", "`--max-sessions`",
            "A session takes one request at a time", "a client session has ended", "the first runs of a process"]
    pats = [HASH_IN_BACKTICKS, COMMIT_CITED, *HISTORY]
    for s in bad:
        assert any(p.search(s) for p in pats), s
    for s in good:
        assert not any(p.search(s) for p in pats), s
