"""./run demo end to end: socat, vr-pc and haptic-pc as real processes, then the summary."""

from __future__ import annotations

import datetime
import json
import subprocess
import sys
from pathlib import Path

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
    assert "contact error" in out.stdout and (tmp_path / "latest" / "haptic_decaff-a.csv").exists()
    # the beta / drum / force PNG from the cycle log, in the run folder and listed
    plot = Path(doc["plot"])
    assert plot.name == "plot_decaff-a.png" and plot.parent == (tmp_path / "latest").resolve()
    assert f"beta / drum / force plots: {plot}" in out.stdout
    from matplotlib.image import imread

    from experiments.palette import controller_colour

    rgb = (imread(plot)[:, :, :3] * 255).round().astype(int).reshape(-1, 3)
    want = [int(controller_colour("decaff-a")[i : i + 2], 16) for i in (1, 3, 5)]
    assert (abs(rgb - want).max(axis=1) <= 20).sum() > 500  # the controller's own colour


def test_demo_rejects_bad_flags(tmp_path) -> None:
    out = subprocess.run(
        [sys.executable, "-m", "demo", "--surface", "400", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 2 and "surface" in out.stderr


def test_each_press_is_reported_and_no_reported_file_predates_the_run(tmp_path) -> None:
    """Off a terminal the readout has one line per press (each reaching the surface), and
    two runs into one base get their own folders; the summary names only this run's files."""
    runs = []
    for _ in range(2):
        out = subprocess.run(
            [sys.executable, "-m", "demo", "--seconds", "3", "--display", "headless",
             "--out", str(tmp_path)],
            capture_output=True, text=True, timeout=90,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr
        runs.append(out.stdout)
    folders = sorted(p for p in tmp_path.iterdir() if p.is_dir() and not p.is_symlink())
    assert len(folders) == 2
    latest = tmp_path / "latest"
    assert latest.is_symlink() and latest.resolve() == folders[-1].resolve()
    doc = json.loads((latest / "summary.json").read_text())
    started = datetime.datetime.fromisoformat(doc["started_utc"]).timestamp()
    reported = [doc["log"], doc["log_metadata"], doc["screenshot"], doc["plot"]]
    assert all(reported), doc
    for name in reported:
        path = Path(name)
        assert path.parent.resolve() == folders[-1].resolve(), name
        assert path.stat().st_mtime >= started - 1.0, name  # started_utc is whole seconds
    meta = json.loads(Path(doc["log_metadata"]).read_text())
    assert meta["surface_deg"] == 60 and meta["stiffness_n_per_m"] == 7142
    assert meta["damping_n_s_per_m"] == 650 and meta["surface_from"] == "vr_pc"
    # DECAFF-A with the demo's default local rendering (issue 24)
    assert meta["controller"] == "decaff-a-local" and meta["version"]
    press_lines = [ln for ln in runs[-1].splitlines() if " press " in ln and "peak beta" in ln]
    assert len(press_lines) >= doc["presses"] >= 3
    for line in press_lines:
        peak = float(line.split("peak beta")[1].split("deg")[0])
        assert 58.0 <= peak <= 61.0, line  # reached the surface, held by DECAFF-A
        assert "mode hold" in line or "hold" in line.split("mode ")[1], line
    assert "\r" not in runs[-1]  # no terminal: whole lines only
    assert "smaller is better" in runs[-1]  # the legend
