"""The generator's command (docs/household.md, "Generated objects")::

    python -m lcom_plugins.environments.household.shapes build --per-category N --seed S --out DIR \\
        [--categories mug,bowl] [--quiet]
    python -m lcom_plugins.environments.household.shapes list

``build`` writes the objects and ``DIR/catalogue.json``; ``list`` names the categories it makes, their
families and size ranges. A bad value is one ``error:`` line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

from ..assets import CatalogueError
from ..meshes import AssetReadError
from .build import CATALOGUE_NAME, build
from .families import FAMILIES, GeneratorError, check_categories, generatable, size_range

PROG = "python -m lcom_plugins.environments.household.shapes"


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse whose errors reach :func:`main` (one ``error:`` line, no usage block, exit code 2)."""

    def error(self, message: str):
        raise _UsageError(message)


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--per-category must be a whole number, got {text!r}") from None
    if not 1 <= n <= 100000:
        raise argparse.ArgumentTypeError(f"--per-category must be 1 to 100000, got {n}")
    return n


def _seed(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seed must be a whole number, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"--seed must be ≥ 0, got {n}")
    return n


def _cmd_build(a) -> int:
    cats = [c.strip() for c in a.categories.split(",") if c.strip()] if a.categories is not None else None
    if cats is not None:
        if not cats:
            raise GeneratorError("--categories names no category")
        check_categories(cats)
    if os.path.exists(a.out) and not os.path.isdir(a.out):
        raise GeneratorError(f"--out {a.out!r} is a file, not a folder")
    entries = build(a.out, a.per_category, a.seed, cats, progress=not a.quiet)
    path = os.path.join(a.out, CATALOGUE_NAME)
    colours = sorted({e["colour"] for e in entries})
    print(f"wrote {len(entries)} objects of {len({e['category'] for e in entries})} categories to {path} "
          f"(split train; colours {', '.join(colours)})\nuse them: env.catalogue={path}")
    return 0


def _cmd_list(a) -> int:
    for c in generatable():
        lo, hi = size_range(c)
        print(f"{c:11s} {lo:.3f}-{hi:.3f} m  {FAMILIES[c].__module__.rsplit('.', 1)[-1]}.{FAMILIES[c].__name__}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = _Parser(prog=PROG, description="generated mesh objects for every household category (docs/household.md)")
    sub = p.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    b = sub.add_parser("build", help="generate objects and their catalogue")
    b.add_argument("--per-category", type=_count, required=True, help="objects of each category")
    b.add_argument("--seed", type=_seed, default=0)
    b.add_argument("--out", required=True, help="output folder (DIR/catalogue.json, DIR/<category>/*.obj)")
    b.add_argument("--categories", help="comma-separated categories (default: every one the generator makes)")
    b.add_argument("--quiet", action="store_true")
    sub.add_parser("list", help="the categories, their size ranges and families")
    try:
        a = p.parse_args(argv)
        return {"build": _cmd_build, "list": _cmd_list}[a.cmd](a)
    except (_UsageError, GeneratorError, CatalogueError, AssetReadError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
