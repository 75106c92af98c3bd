"""docs/paper_table.md has one row for every variant `+experiment=paper` sweeps, and no other.

The variants are read from the sweep itself (conf/experiment/paper.yaml, `hydra.sweeper.params`'s
`+paper_variant`), each a file of conf/paper_variant/; a variant added to the sweep without a row here fails.
A row's first cell is its variant in backticks; its `run` cell ends in the job number, the variant's place in
the sweep, as `python -m lcom.report` prints it.
"""

from __future__ import annotations

import re

import yaml
from _docs import DOCS, ROOT

TABLE = DOCS / "paper_table.md"
SWEEP = ROOT / "conf" / "experiment" / "paper.yaml"
VARIANTS = ROOT / "conf" / "paper_variant"


def swept_variants() -> list[str]:
    cfg = yaml.safe_load(SWEEP.read_text(encoding="utf-8"))
    params = cfg["hydra"]["sweeper"]["params"]
    return [v.strip() for v in str(params["+paper_variant"]).split(",") if v.strip()]


def table_rows() -> list[list[str]]:
    """The body rows of every table whose first header cell is `variant`."""
    rows, in_table = [], False
    for line in TABLE.read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            in_table = False
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0].lower() == "variant":
            in_table = True
            header = cells
            continue
        if in_table and not set(line) <= set("|-: "):
            rows.append(dict(zip(header, cells)))
    return rows


def test_the_sweep_is_read():
    variants = swept_variants()
    assert len(variants) >= 14 and len(set(variants)) == len(variants)
    for v in variants:
        assert (VARIANTS / f"{v}.yaml").is_file(), f"the sweep names {v}, which conf/paper_variant/ lacks"


def problems(variants: list[str], rows: list[dict]) -> list[str]:
    """What keeps the table from holding exactly one row per swept variant."""
    out, named = [], []
    for row in rows:
        m = re.fullmatch(r"`([A-Za-z0-9_]+)`", row["variant"])
        if not m:
            out.append(f"a row's first cell must be its variant in backticks, got {row['variant']!r}")
            continue
        named.append(m.group(1))
    missing = [v for v in variants if v not in named]
    extra = [v for v in named if v not in variants]
    twice = sorted({v for v in named if named.count(v) > 1})
    if missing:
        out.append(f"docs/paper_table.md lacks a row for {missing} (python -m lcom -m +experiment=paper runs them)")
    if extra:
        out.append(f"docs/paper_table.md has rows for {extra}, which the sweep does not run")
    if twice:
        out.append(f"docs/paper_table.md has more than one row for {twice}")
    return out


def test_every_swept_variant_has_one_row():
    found = problems(swept_variants(), table_rows())
    assert not found, "\n".join(found)


def test_a_variant_added_without_a_row_fails():
    rows = table_rows()
    assert problems([*swept_variants(), "hu_new_variant"], rows)
    assert problems(swept_variants(), rows[1:])
    assert problems(swept_variants(), [*rows, rows[0]])


def test_job_numbers_are_the_sweeps():
    order = {v: i for i, v in enumerate(swept_variants())}
    for row in table_rows():
        v = row["variant"].strip("`")
        m = re.search(r"\((\d+)\)\s*$", row.get("run", ""))
        if m:
            assert int(m.group(1)) == order[v], f"{v}'s row names job {m.group(1)}; the sweep runs it as job {order[v]}"


def test_a_row_without_a_measurement_says_so():
    for row in table_rows():
        for k in ("completion", "SPL"):
            cell = row.get(k, "")
            assert re.search(r"\d", cell) or "not measured" in cell, \
                f"{row['variant']}: its {k} cell holds neither a number nor 'not measured': {cell!r}"


def test_the_held_out_asset_rows_name_variants_the_paper_assets_sweep_runs():
    cfg = yaml.safe_load((ROOT / "conf" / "experiment" / "paper_assets.yaml").read_text(encoding="utf-8"))
    swept = [v.strip() for v in str(cfg["hydra"]["sweeper"]["params"]["+paper_assets_variant"]).split(",")]
    for v in swept:
        assert (ROOT / "conf" / "paper_assets_variant" / f"{v}.yaml").is_file(), v
    named = re.findall(r"^\| `([a-z_]+)` \|", TABLE.read_text(encoding="utf-8").split("+experiment=paper_assets_large`:")[1]
                       .split("\n## ")[0], flags=re.M)
    assert len(named) >= 6 and set(named) <= set(swept) and len(set(named)) == len(named)
