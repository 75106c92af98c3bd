"""Every relative Markdown link in README.md and docs/**/*.md points at a file (or folder) that exists, and a
link to a heading of a Markdown file (`page.md#heading`) names a heading that page has (GitHub's anchors)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from _docs import ROOT, markdown_files, rel

# [text](target) and ![alt](target); the target ends at whitespace or ')'
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
FENCE = re.compile(r"^\s*(```|~~~)")


def links(path: Path) -> list[tuple[int, str]]:
    out, in_code = [], False
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if FENCE.match(line):
            in_code = not in_code
            continue
        if in_code:
            continue
        line = re.sub(r"`[^`]*`", "", line)  # inline code is not a link
        out += [(i, m.group(1)) for m in LINK.finditer(line)]
    return out


def _relative(target: str) -> bool:
    return not (re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE) or target.startswith("#"))


@pytest.mark.parametrize("path", markdown_files(), ids=rel)
def test_relative_links_resolve(path):
    broken = []
    for line, target in links(path):
        if not _relative(target):
            continue
        file_part = target.split("#", 1)[0].split("?", 1)[0]
        if not file_part:
            continue
        dest = (ROOT / file_part.lstrip("/")) if file_part.startswith("/") else (path.parent / file_part)
        if not dest.exists():
            broken.append(f"{rel(path)}:{line}: {target}")
    assert not broken, "links to files that do not exist:\n" + "\n".join(broken)


def anchors(path: Path) -> set[str]:
    """The heading anchors GitHub makes for a Markdown file: lower case, punctuation dropped, spaces to '-'."""
    out, seen, in_code = set(), {}, False
    for line in path.read_text(encoding="utf-8").splitlines():
        if FENCE.match(line):
            in_code = not in_code
            continue
        m = None if in_code else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
    return out


@pytest.mark.parametrize("path", markdown_files(), ids=rel)
def test_heading_links_resolve(path):
    broken = []
    for line, target in links(path):
        if not _relative(target) and not target.startswith("#"):
            continue
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else path.parent / file_part
        if anchor and dest.suffix == ".md" and dest.is_file() and anchor not in anchors(dest):
            broken.append(f"{rel(path)}:{line}: {target}")
    assert not broken, "links to headings that do not exist:\n" + "\n".join(broken)


def test_the_link_reader():
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "a.md"
        p.write_text("see [b](b.md#x), ![pic](img/p.png) and [web](https://example.org)\n"
                     "```\n[not](a link.md)\n```\n`[nor](this.md)`\n", encoding="utf-8")
        assert [t for _, t in links(p)] == ["b.md#x", "img/p.png", "https://example.org"]
        p.write_text("# The `paper` suite (30 tasks)\n## Budgets, and the paper's settings\n## Notes\n## Notes\n",
                     encoding="utf-8")
        assert anchors(p) == {"the-paper-suite-30-tasks", "budgets-and-the-papers-settings", "notes", "notes-1"}
