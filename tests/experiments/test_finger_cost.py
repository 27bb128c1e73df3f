"""What each finger costs: the quick grid's shape and physics, the report section, the README."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from experiments import finger_cost
from experiments.__main__ import main as experiments_main
from experiments.sweep import SweepOptions
from lockstep.hand import hand_wire, paced_exchange_every

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("finger_cost")
    opts = SweepOptions(workers=1, cache_dir=out / "cache", progress=False)
    return finger_cost.build(out, quick=True, sweep_options=opts), out


def _row(sec: dict, ctl: str, baud: int, n: int) -> dict:
    rows = [
        r
        for r in sec["data"]["rows"]
        if (r["controller"], r["baud"], r["fingers"]) == (ctl, baud, n)
    ]
    assert len(rows) == 1
    return rows[0]


def test_quick_grid_is_finite_and_shaped(built) -> None:
    sec, out = built
    data = sec["data"]
    assert data["failures"] == 0
    bauds, fingers = finger_cost.QUICK_BAUDS, finger_cost.QUICK_FINGERS
    assert len(data["records"]) == len(finger_cost.CONTROLLERS) * len(bauds) * len(fingers)
    for rec in data["records"]:
        val = rec["result"]
        assert len(val["fingers"]) == rec["fingers"]
        assert val["frames_lost"] == 0 and val["invalid_bytes"] == 0 and not val["ended_early"]
        wire = hand_wire(rec["fingers"], rec["baud"])
        assert val["exchange_hz"] == pytest.approx(1000.0 / paced_exchange_every(1000.0, wire))
        assert val["exchange_hz"] <= wire.ceiling_hz
        for f in val["fingers"]:
            for key in ("contact_error_deg", "max_penetration_deg", "oscillation_deg"):
                assert math.isfinite(f[key]), (rec, key)
            assert f["max_penetration_deg"] >= 0 and f["oscillation_deg"] >= 0
    for name in sec["figures"]:
        assert (out / name).stat().st_size > 5000 and name in sec["markdown"]
    assert "| 9600 | 2 | 111.1 |" in sec["markdown"]  # 2 fingers: 8 bytes -> 9 cycles
    json.dumps(data)


def test_a_finger_costs_rate_and_traditional_pays_for_it_decaff_a_does_not(built) -> None:
    sec, _ = built
    one, two = _row(sec, "traditional", 9600, 1), _row(sec, "traditional", 9600, 2)
    assert two["exchange_hz"] < one["exchange_hz"] / 2  # 4-byte frames against 1 byte
    assert two["max_penetration_deg"] > one["max_penetration_deg"] + 0.5
    assert two["oscillation_deg"] > one["oscillation_deg"]
    for baud in finger_cost.QUICK_BAUDS:
        for n in finger_cost.QUICK_FINGERS:
            assert _row(sec, "decaff-a", baud, n)["max_penetration_deg"] <= 1.0
    # at 115200 baud two fingers still exchange at the loop's 1 kHz: nothing to pay
    fast = _row(sec, "traditional", 115200, 2)
    assert fast["exchange_hz"] == 1000.0
    assert fast["max_penetration_deg"] < two["max_penetration_deg"]


def test_the_report_section_renders(built, tmp_path) -> None:
    _, out = built
    rc = experiments_main(
        ["report", "--out", str(tmp_path), "--only", "finger_cost", "--quick", "--no-progress"]
        + ["--workers", "1", "--cache-dir", str(out / "cache")]
    )
    assert rc == 0
    html = (tmp_path / "index.html").read_text()
    assert "What each finger costs" in html and 'src="finger_cost.png"' in html
    assert "<th>baud</th>" in html and "Per finger at 9600 baud" in html
    assert (tmp_path / "finger_cost.png").stat().st_size > 5000
    data = json.loads((tmp_path / "data.json").read_text())
    assert data["finger_cost"]["failures"] == 0


def test_readme_table_is_the_committed_run_and_that_run_is_todays_code(built) -> None:
    readme = (REPO / "docs" / "wire.md").read_text()
    assert finger_cost.readme_markdown() in readme, (
        "docs/wire.md's finger-cost table is stale: python -m experiments finger-cost "
        "--data experiments/data/finger_cost.json --readme-figure docs/finger_cost.png"
    )
    assert "(finger_cost.png)" in readme and finger_cost.README_FIGURE.stat().st_size > 5000
    records, _ = finger_cost.load_data()
    assert len(records) == 60  # 3 controllers x 4 bauds x 5 finger counts
    committed = {(r["controller"], r["baud"], r["fingers"]): r["result"] for r in records}
    sec, _ = built
    for rec in sec["data"]["records"]:  # the quick grid is part of the full one
        got, want = rec["result"], committed[(rec["controller"], rec["baud"], rec["fingers"])]
        assert got["exchange_hz"] == want["exchange_hz"]
        for fg, fw in zip(got["fingers"], want["fingers"], strict=True):
            for key, value in fw.items():
                assert fg[key] == pytest.approx(value, rel=1e-9, abs=1e-12), (rec, key)
