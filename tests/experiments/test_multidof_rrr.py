"""The RRR experiment (DECAFF-A, DECAFF-B with and without the brake,
traditional; S = 11, 29, 100 Hz; a rigid wall and box): the kept grid is what
the code produces (two cells re-run), its table is the README's, and what it
shows holds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from experiments.__main__ import main as experiments_main
from experiments.multidof_rrr import CELLS, DATA, KEYS, QUICK_CELLS, run_cell, table_markdown

README = Path(__file__).resolve().parents[2] / "docs" / "multidof.md"


def _kept() -> list[dict]:
    return json.loads(DATA.read_text())["rows"]


def _same_cell(a: dict, b: dict) -> bool:
    return all(a[k] == b[k] for k in ("shape", "label", "rate_hz"))


def test_kept_grid_is_complete_and_the_readme_shows_it() -> None:
    rows = _kept()
    assert len(rows) == len(CELLS)
    assert table_markdown(rows) in README.read_text(), (
        "docs/multidof.md's table stale: "
        "python -m experiments.multidof_rrr experiments/data/multidof_rrr.json"
    )


@pytest.mark.parametrize("cell", QUICK_CELLS, ids=lambda c: f"{c['label']}-{c['rate_hz']:g}")
def test_the_code_reproduces_the_kept_cells(cell: dict) -> None:
    got = run_cell(cell)
    (kept,) = [r for r in _kept() if _same_cell(r, cell)]
    for key in KEYS:
        if kept[key] is None:
            assert got[key] is None
        else:
            assert got[key] == pytest.approx(kept[key], rel=1e-6, abs=1e-9), key


def test_what_the_grid_shows() -> None:
    rows = _kept()
    # no energy added: under 1e-9 of the exchanged, and within 1e-11 J either way (the
    # DOP853 work integrals' absolute tolerance is 1e-12 J; measured -1.3e-12 J at worst)
    assert all(r["finite"] and r["energy_injected_fraction"] < 1e-9 for r in rows)
    assert all(abs(r["energy_injected_j"]) < 1e-11 for r in rows)
    assert all(r["brake_slips"] == 0 and r["overloads"] == 0 for r in rows)
    for shape in ("wall", "box"):
        for rate in (11.0, 29.0, 100.0):
            cell = {r["label"]: r for r in rows if r["shape"] == shape and r["rate_hz"] == rate}
            a, b, bb, t = (cell[k] for k in ("DECAFF-A", "DECAFF-B", "DECAFF-B + brake",
                                              "traditional"))  # fmt: skip
            # DECAFF-A holds the tip within 1 mm; DECAFF-B within 2 mm, never inside
            assert a["max_penetration_mm"] < 1.0 and abs(a["rest_error_mm"]) < 1.0
            assert b["max_penetration_mm"] < 1.0 and abs(b["rest_error_mm"]) < 2.0
            # the brake closes on the held stop and takes out the servo's give
            assert bb["braked_cycles"] > 1000 and b["braked_cycles"] == 0
            assert bb["rest_error_mm"] > b["rest_error_mm"]
            # traditional penetrates at least 3x more and oscillates
            assert t["max_penetration_mm"] > 3 * max(a["max_penetration_mm"], 0.1)
            assert t["oscillation_mm"] > 10 * max(a["oscillation_mm"], b["oscillation_mm"], 0.1)


def test_the_report_section_builds_quick(tmp_path: Path) -> None:
    rc = experiments_main(["report", "--out", str(tmp_path), "--only", "multidof", "--quick",
                           "--no-progress", "--workers", "1", "--no-cache"])  # fmt: skip
    assert rc == 0
    md = (tmp_path / "index.md").read_text()
    assert "The RRR arm on a rigid wall and box" in md and "| wall | DECAFF-A | 29 |" in md
    assert (tmp_path / "multidof_rrr.png").stat().st_size > 5000
    data = json.loads((tmp_path / "data.json").read_text())
    assert data["multidof"]["decaff_a_worst_penetration_mm"] < 1.0
