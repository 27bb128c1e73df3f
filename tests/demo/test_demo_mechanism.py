"""./run demo --mechanism: haptic-pc and vr-pc --mechanism over socat, the tip's figures.

The issue's line: with DECAFF-A the tip stops within 1 mm of a rigid wall and
traditional penetrates at least 3x more, for the RRR arm, the prismatic and the
revolute joint. Each run is the scene's operator pushing the tip 10 mm past
the wall (multidof_<M>_wall) and holding it there.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration

KEYS = (
    "mechanism", "controller", "contact_error_mm", "max_penetration_mm", "oscillation_mm",
    "contact_error_deg", "max_penetration_deg", "oscillation_deg", "exchanges_per_s",
    "invalid_bytes", "loop_achieved_hz",
)  # fmt: skip


def _demo(tmp_path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "demo", "--quiet", "--display", "headless",
         "--out", str(tmp_path), *args],
        capture_output=True, text=True, timeout=timeout,
    )  # fmt: skip


def _run(tmp_path, mechanism: str, controller: str, seconds: float = 2.5) -> dict:
    summary = tmp_path / f"{mechanism}_{controller}.json"
    out = _demo(tmp_path, "--mechanism", mechanism, "--controller", controller,
                "--seconds", f"{seconds:g}", "--summary", str(summary))  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    doc = json.loads(summary.read_text())
    assert all(k in doc for k in KEYS), sorted(set(KEYS) - set(doc))
    assert doc["mechanism"] == mechanism and doc["controller"] == controller
    assert doc["invalid_bytes"] == 0 and doc["safe_reason"] in (None, "")
    assert 20 < doc["exchanges_per_s"] < 35  # S = 29 Hz by default
    assert "max penetration" in out.stdout
    return doc


@pytest.mark.parametrize("mechanism", ["rrr", "prismatic", "revolute"])
def test_decaff_a_stops_the_tip_at_the_wall_and_traditional_goes_3x_deeper(
    tmp_path, mechanism: str
) -> None:
    a = _run(tmp_path, mechanism, "decaff-a")
    t = _run(tmp_path, mechanism, "traditional")
    assert a["contact_error_mm"] is not None and abs(a["contact_error_mm"]) <= 1.0
    assert a["max_penetration_mm"] <= 1.0 and abs(a["rest_error_mm"]) <= 1.0
    assert t["max_penetration_mm"] >= 3.0 * max(a["max_penetration_mm"], 0.1)
    if mechanism == "revolute":  # the tip figures as angles on the lever, as the scenes do
        assert a["max_penetration_deg"] is not None
    else:
        assert a["max_penetration_deg"] is None


def test_a_scene_of_another_mechanism_is_refused_in_one_line(tmp_path) -> None:
    out = _demo(tmp_path, "--mechanism", "rrr", "--scene", "multidof_3p_wall", timeout=30)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1].endswith("is a 3p scene; --mechanism is rrr")
    out = _demo(tmp_path, "--mechanism", "rrr", "--fingers", "3", timeout=30)
    assert out.returncode == 2 and "--fingers" in out.stderr
    for bad in ("inf", "nan"):  # refused before any process starts
        out = _demo(tmp_path, "--mechanism", "rrr", "--seconds", bad, timeout=30)
        assert out.returncode == 2 and "argument --seconds: " in out.stderr
        assert f"'{bad}' is not finite" in out.stderr and len(out.stderr.splitlines()) == 1
