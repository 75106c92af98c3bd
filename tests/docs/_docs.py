"""Shared helpers of the documentation tests: where the docs are, and reading them."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def markdown_files() -> list[Path]:
    """README.md and every Markdown file under docs/."""
    return [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]


def product_files() -> list[Path]:
    """The files that describe the product: the Markdown files above and the changelog."""
    return [*markdown_files(), ROOT / "CHANGELOG.md"]


def rel(p: Path) -> str:
    return str(p.relative_to(ROOT))
