"""./run demo end to end: socat, vr-pc and haptic-pc as real processes, then the summary."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration

KEYS = (
    "controller",
    "contact_error_deg",
    "max_penetration_deg",
    "oscillation_deg",
    "exchanges_per_s",
    "reply_latency_ms_p50",
    "reply_latency_ms_p99",
    "invalid_bytes",
)


def test_demo_runs_and_writes_the_summary(tmp_path) -> None:
    summary = tmp_path / "summary.json"
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "demo",
            "--seconds",
            "3",
            "--quiet",
            "--display",
            "headless",
            "--out",
            str(tmp_path),
            "--summary",
            str(summary),
        ],
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(summary.read_text())
    assert all(k in doc for k in KEYS)
    assert doc["controller"] == "decaff-a" and doc["invalid_bytes"] == 0
    assert doc["presses"] >= 2  # repeated grasps
    assert abs(doc["contact_error_deg"]) < 1.0  # DECAFF-A stops the finger at the surface
    assert 25 < doc["exchanges_per_s"] < 35  # S = 29 Hz by default
    assert "contact error" in out.stdout and (tmp_path / "haptic_decaff-a.csv").exists()


def test_demo_rejects_bad_flags(tmp_path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "demo", "--surface", "400", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 2 and "surface" in out.stderr
