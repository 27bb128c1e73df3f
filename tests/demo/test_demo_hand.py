"""./run demo --fingers N: the hand's pure pieces, and one real run of both programs."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from demo.hand import finger_surfaces, finger_view, hand_operator_args, hand_summary, worst
from haptic_pc.hand_log import hand_columns

FINGER_KEYS = ("finger", "surface_deg", "contact_error_deg", "max_penetration_deg",
               "oscillation_deg", "presses")  # fmt: skip


def test_finger_surfaces_default_and_checked() -> None:
    assert finger_surfaces(60, 3) == [60.0, 60.0, 60.0]
    assert finger_surfaces(60, 3, "55,60,65") == [55.0, 60.0, 65.0]
    for bad, says in (("55,60", "2 values"), ("a,b,c", "numbers"), ("55,60,170", "30..165"),
                      ("55,nan,60", "30..165")):  # fmt: skip
        with pytest.raises(ValueError, match=says):
            finger_surfaces(60, 3, bad)


def test_hand_operator_args_give_each_finger_its_own_tap() -> None:
    argv = hand_operator_args([55.0, 65.0], 8, stagger_s=0.1)
    assert argv[:4] == ["--fingers", "2", "--finger-stagger", "0.1"]
    assert "taps=12" in argv and "rate_hz=1.5" in argv
    params = [argv[i + 1] for i, a in enumerate(argv) if a == "--finger-param"]
    assert params == ["1:rest_deg=25", "1:press_deg=70", "2:rest_deg=35", "2:press_deg=80"]


def test_finger_view_and_worst() -> None:
    cols = hand_columns(2)
    row = {c: c for c in cols}
    v = finger_view(row, 1)
    assert v["beta_deg"] == "finger2_beta_deg" and v["t_s"] == "t_s"  # index 1: finger 2
    assert "finger1_beta_deg" not in v.values()
    assert worst([0.2, -1.5, 1.0], signed=True) == -1.5
    assert worst([0.2, math.nan, 1.0]) == 1.0 and math.isnan(worst([math.nan]))


def test_hand_summary_worst_finger_from_a_log(tmp_path) -> None:
    """A hand log with two fingers pressing 0.5 and 2.0 deg past 60: the hand's
    max penetration is the worse finger's, presses are summed."""
    cols = hand_columns(2)
    lines = [",".join(cols)]
    for k in range(400):
        t = k / 1000
        row = dict.fromkeys(cols, "0")
        row["t_s"] = f"{t:.3f}"
        for i, peak in enumerate((60.5, 62.0)):
            beta = 40 + (peak - 40) * math.sin(math.pi * k / 400)
            f = f"finger{i + 1}_"
            row[f + "beta_deg"] = f"{beta:.3f}"
            row[f + "mode"] = "free"
            row[f + "report_byte"] = str(round(beta)) if k % 34 == 0 else ""
            row[f + "cmd_byte"] = row[f + "force_pct"] = ""
        lines.append(",".join(row[c] for c in cols))
    log = tmp_path / "hand.csv"
    log.write_text("\n".join(lines) + "\n")
    fingers, whole = hand_summary(log, [60.0, 60.0])
    assert [f["finger"] for f in fingers] == [1, 2]
    assert fingers[0]["max_penetration_deg"] == pytest.approx(0.5, abs=1e-3)
    assert fingers[1]["max_penetration_deg"] == pytest.approx(2.0, abs=1e-3)
    assert whole["max_penetration_deg"] == pytest.approx(2.0, abs=1e-3)
    assert whole["presses"] == fingers[0]["presses"] + fingers[1]["presses"] == 2
    assert whole["contact_error_deg"] == pytest.approx(fingers[1]["contact_error_deg"])


def test_demo_rejects_bad_hand_flags(tmp_path) -> None:
    for argv, says in (
        (["--fingers", "6"], "--fingers"),
        (["--fingers", "3", "--surfaces", "50,60"], "--surfaces"),
        (["--surfaces", "50,60"], "are for --fingers 2..5"),
        (["--object", "cylinder:25"], "are for --fingers 2..5"),
        (["--fingers", "2", "--surfaces", "50,60", "--object", "cylinder:25"], "exclude"),
        (["--fingers", "2", "--device", "firmata"], "--device simulated"),
        (["--fingers", "2", "--finger-stagger", "nan"], "--finger-stagger"),
    ):
        out = subprocess.run(
            [sys.executable, "-m", "demo", *argv, "--out", str(tmp_path)],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        assert out.returncode == 2, (argv, out.stderr)
        assert says in out.stderr, (argv, out.stderr)


@pytest.mark.integration
def test_demo_with_three_fingers_writes_the_per_finger_summary(tmp_path) -> None:
    summary = tmp_path / "summary.json"
    out = subprocess.run(
        [sys.executable, "-m", "demo", "--fingers", "3", "--surfaces", "55,60,65",
         "--seconds", "3", "--quiet", "--display", "headless", "--out", str(tmp_path),
         "--summary", str(summary)],
        capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    doc = json.loads(summary.read_text())
    assert len(doc["fingers"]) == 3
    for i, f in enumerate(doc["fingers"]):
        assert all(k in f for k in FINGER_KEYS)
        assert f["finger"] == i + 1 and f["surface_deg"] == (55.0, 60.0, 65.0)[i]
    assert doc["max_penetration_deg"] == max(f["max_penetration_deg"] for f in doc["fingers"])
    assert doc["invalid_bytes"] == 0 and doc["frames_lost"] == 0
    assert 25 < doc["exchanges_per_s"] < 35
    assert len(doc["plots"]) == 3 and all(doc["plots"])
    assert "finger   surface" in out.stdout
    if doc["display"] == "vr-pc":  # a display with the contact model: a real grasp
        for f in doc["fingers"]:
            assert f["presses"] >= 2 and f["max_penetration_deg"] <= 1.0, f


def test_object_surfaces_come_from_vr_pcs_ready_line() -> None:
    from demo.__main__ import DemoError, ready_surfaces

    line = "READY vr_pc port=/tmp/a pid=1 surface_deg=60 fingers=3 surfaces_deg=59.3,69.6,60.1"
    assert ready_surfaces(line, 3) == [59.3, 69.6, 60.1]
    with pytest.raises(DemoError, match="no 4 surfaces"):
        ready_surfaces(line, 4)
