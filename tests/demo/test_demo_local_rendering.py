"""Issue 24 through ./run demo: the local rendering rests a soft surface the source's law
limit-cycles at 29 Hz, and the summary says what rendered it and where it should rest.

(This replaces issue 10's soft demo, which ran the display's law at 100 Hz where its
sampled loop is stable; that law's soft rest is checked in lockstep by
tests/haptic_pc/test_hpc_soft_loop_stability.py.)"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from demo.__main__ import operator_params
from demo.rendering import operator_press_deg, rendering_summary


@pytest.mark.integration
def test_a_soft_surface_rests_under_the_local_rendering_at_29_hz(tmp_path) -> None:
    summary = tmp_path / "summary.json"
    out = subprocess.run(
        [
            sys.executable, "-m", "demo", "--seconds", "3", "--quiet", "--display", "headless",
            "--stiffness", "1000", "--damping", "2", "--operator", "hold",
            "--out", str(tmp_path), "--summary", str(summary),
        ],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    doc = json.loads(summary.read_text())
    r = doc["rendering"]
    assert r["rendered_as"] == "local" and r["by"] == "haptic-pc" and r["reason"] == "", r
    assert r["requested_k_n_per_m"] == 1000 and r["requested_b_n_s_per_m"] == 2, r
    assert r["disagreements"] == 0 and r["checks"] > 10, r  # the display's codes agree
    eq = doc["rest_equilibrium_deg"]
    assert eq == pytest.approx(10.0 * 66.667 / (66.667 + 1000.0), rel=1e-3)  # series springs
    assert doc["oscillation_deg"] <= 1.0, doc
    assert abs(doc["rest_penetration_deg"] - eq) <= max(0.1 * eq, 0.2), doc
    # at rest at the run's end: the last 10 angles sent spread by at most 1 deg (the source's
    # law on this surface swings 7-8 deg there)
    from demo.summary import read_cycle_log

    trace = read_cycle_log(doc["log"])
    sent = trace.report_byte[(trace.report_byte >= 0) & (trace.report_byte <= 180)]
    assert len(sent) > 50 and sent[-10:].max() - sent[-10:].min() <= 1, sent[-10:]
    logs = sorted(Path(doc["log"]).parent.glob("*_pc_decaff-a.log"))
    said = [ln for p in logs for ln in p.read_text().splitlines() if "rendering:" in ln]
    assert len(said) == 2, said  # once in each program's log


def test_the_display_law_says_when_it_limit_cycles() -> None:
    doc = rendering_summary(
        local=False, stiffness_n_per_m=300.0, damping_n_s_per_m=0.0, exchange_hz=29.0,
        vr_stats={}, haptic_stats={}, press_deg=10.0,
    )  # fmt: skip
    r = doc["rendering"]
    assert r["rendered_as"] == "display" and r["rho"] > 1.0 and "limit-cycles" in r["reason"]
    rigid = rendering_summary(
        local=False, stiffness_n_per_m=7142.0, damping_n_s_per_m=650.0, exchange_hz=29.0,
        vr_stats={}, haptic_stats={}, press_deg=10.0,
    )  # fmt: skip
    assert rigid["rendering"]["rendered_as"] == "stop" and rigid["rest_equilibrium_deg"] == 0


def test_hold_follows_the_runs_surface() -> None:
    args = argparse.Namespace(operator="hold", operator_param=[], surface=45.0, seconds=6.0)
    assert operator_params(args) == ["surface_deg=45"]
    args.operator_param = ["surface_deg=50", "depth_deg=5"]
    assert operator_params(args) == ["surface_deg=50", "depth_deg=5"]
    assert operator_press_deg("hold", {"depth_deg": 5.0}, 50.0) == 5.0


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--controller", "decaff-b"], "--rendering local is DECAFF-A's"),
        (["--controller", "traditional"], "--rendering local is DECAFF-A's"),
        (["--fingers", "3"], "renders one finger"),
        (["--rendering", "nan"], "invalid choice"),
        (["--rendering", ""], "invalid choice"),
    ],
)
def test_local_rendering_is_one_decaff_a_finger_only(extra: list[str], says: str, capsys) -> None:
    from haptic_pc.cli import main

    argv = ["--port", "/nonexistent/tty", "--rendering", "local", "--seconds", "1", *extra]
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own refusal
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == 2 and says in err, err
    assert len(err.strip().splitlines()) == 1, err
