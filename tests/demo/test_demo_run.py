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
    assert meta["controller"] == "decaff-a" and meta["version"]
    press_lines = [ln for ln in runs[-1].splitlines() if " press " in ln and "peak beta" in ln]
    assert len(press_lines) >= doc["presses"] >= 3
    for line in press_lines:
        peak = float(line.split("peak beta")[1].split("deg")[0])
        assert 58.0 <= peak <= 61.0, line  # reached the surface, held by DECAFF-A
        assert "mode hold" in line or "hold" in line.split("mode ")[1], line
    assert "\r" not in runs[-1]  # no terminal: whole lines only
    assert "smaller is better" in runs[-1]  # the legend


def test_the_issues_soft_surface_yields_to_its_equilibrium_where_the_sampled_loop_is_stable(
    tmp_path,
) -> None:
    """Issue 10's soft demo (K 71.42 N/m, B 6.5 N·s/m, the hold operator's 10 deg press).

    At S = 100 Hz the sampled force loop is stable (spectral radius 0.85,
    ``experiments.contact_semantics.contact_loop_spectral_radius``) and the finger
    rests at the hand-surface equilibrium; at the default 29 Hz the same B makes the
    loop unstable (radius 1.11, tests/haptic_pc/test_hpc_soft_loop_stability.py).
    """
    from experiments.contact_semantics import contact_loop_spectral_radius, equilibrium_deg

    assert contact_loop_spectral_radius(71.42, 6.5, 100.0) < 1.0
    summary = tmp_path / "summary.json"
    out = subprocess.run(
        [
            sys.executable, "-m", "demo", "--seconds", "6", "--quiet", "--display", "headless",
            "--stiffness", "71.42", "--damping", "6.5", "--operator", "hold",
            "--exchange-hz", "100", "--out", str(tmp_path), "--summary", str(summary),
        ],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    doc = json.loads(summary.read_text())
    eq = equilibrium_deg(71.42, 10.0)  # 4.83 deg: the hand's 100 N/m against the surface
    assert abs(doc["rest_penetration_deg"] - eq) <= max(0.2 * eq, 1.0), doc
    assert doc["max_penetration_deg"] < 2.0 * eq, doc
    # at rest, the end of the run: the last 10 angles sent spread by at most 2 deg (the
    # unstable 29 Hz loop swings 6-8 deg there). Not the summary's median over presses: on
    # a loaded machine a late reply can make the first press bounce once (2 presses, one
    # of them the bounce), which is the start's timing, not the rest's stability.
    from demo.summary import read_cycle_log

    trace = read_cycle_log(doc["log"])
    sent = trace.report_byte[(trace.report_byte >= 0) & (trace.report_byte <= 180)]
    assert len(sent) > 100 and sent[-10:].max() - sent[-10:].min() <= 2, sent[-10:]
