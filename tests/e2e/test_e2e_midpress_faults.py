"""Faults during a held press (issue 26): real vr-pc and haptic-pc, a real relay between.

The cable is two socat pairs joined by ``e2e_relay.py`` (a real process that
forwards every byte both ways and injects bytes toward haptic-pc on a
signal), so the fault comes from the display's side of the line while both
programs run unchanged. DECAFF-A, the rigid surface at 60 deg, the hold
operator (a press to 70 deg, held): the drum holds the finger at the wall.

* one stray HELLO byte mid-press: the wall stays latched at 60 deg, the finger
  goes no deeper, haptic-pc counts ``stray_hello`` = 1 and says so once;
* a 5 s flood of invalid bytes mid-press: no watchdog trip, the drum does not
  move, the loop keeps >= 95 % of its rate before the flood (the same run).

Times are read from haptic-pc's own log (its time base).
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

RELAY = str(Path(__file__).resolve().parent / "e2e_relay.py")
HOLD = ("--operator", "hold")


def _cable(spawn, tmp_path, e2e):
    """vr-pc's pty <-> relay <-> haptic-pc's pty; returns (vr port, haptic port, relay)."""
    ends = []
    for name in ("disp", "dev"):
        a, b = str(tmp_path / f"{name}A"), str(tmp_path / f"{name}B")
        spawn(["bash", e2e.SOCAT_PAIR, a, b], name=f"socat-{name}").wait_for_line("PAIR ", 10)
        ends.append((a, b))
    (vr_port, relay_disp), (relay_dev, hp_port) = ends
    relay = spawn(
        [sys.executable, RELAY, "--display", relay_disp, "--device", relay_dev], name="relay"
    )
    relay.wait_for_line("READY", 20)
    return vr_port, hp_port, relay


def _held(e2e, log, hold_s: float) -> float:
    """Wait until the log shows the finger held at the wall for ``hold_s``; its time."""
    first = e2e.wait_for_row(
        log, lambda r: r["mode"] == "hold" and r["motor_on"] == "1", 30, "the press held"
    )
    t0 = float(first["t_s"])
    row = e2e.wait_for_row(log, lambda r: float(r["t_s"]) >= t0 + hold_s, 30, "the hold")
    return float(row["t_s"])


def _run(spawn, tmp_path, e2e, seconds: float, fault, settle_s: float):
    vr_port, hp_port, relay = _cable(spawn, tmp_path, e2e)
    vr = spawn(e2e.vr_args(vr_port, None, *e2e.RIGID), name="vr")
    vr.wait_for_line("READY", 30)
    log = tmp_path / "haptic.csv"
    hp = spawn(e2e.haptic_args(hp_port, log, seconds, *HOLD, "--report-every", "0"), name="hp")
    hp.wait_for_line("READY", 30)
    t_fault = _held(e2e, log, settle_s)
    relay.signal(fault)
    assert hp.wait(seconds + 60) == 0, hp.stderr()[-3000:]
    vr.signal(signal.SIGTERM)
    assert vr.wait(30) == 0, vr.stderr()[-3000:]
    relay.signal(signal.SIGTERM)
    assert relay.wait(30) == 0
    for child in (hp, vr, relay):
        assert "Traceback" not in child.stderr(), child.stderr()[-3000:]
    return e2e.stats_line(hp.lines), e2e.read_rows(log), t_fault, hp.stderr(), relay.lines


def test_stray_hello_mid_press_keeps_the_wall(spawn, tmp_path, e2e) -> None:
    stats, rows, t_fault, err, relay_out = _run(
        spawn, tmp_path, e2e, 4.5, signal.SIGUSR1, settle_s=0.5
    )
    assert sum(ln.startswith("HELLO t=") for ln in relay_out) == 1
    assert json.loads(relay_out[-1])["hellos"] == 1
    t, beta = rows.floats("t_s"), rows.floats("beta_deg")
    gamma, modes = rows.floats("gamma_deg"), rows.cols["mode"]
    before = [i for i, ti in enumerate(t) if ti <= t_fault]
    after = [i for i, ti in enumerate(t) if ti > t_fault]
    assert t[-1] - t_fault > 1.5  # the run outlasted the coding window (1 s)
    # the wall stays latched where it was: held at 60 deg by position control
    assert all(modes[i] == "hold" for i in after), sorted({modes[i] for i in after})
    assert all(abs(gamma[i] - e2e.SURFACE_DEG) <= 1.0 for i in after)
    assert not any(rows.flags("watchdog"))
    # and the finger goes no deeper than before the HELLO (within 1 deg)
    deepest_before = max(beta[i] for i in before) - e2e.SURFACE_DEG
    deepest_after = max(beta[i] for i in after) - e2e.SURFACE_DEG
    assert deepest_after <= deepest_before + 1.0, (deepest_before, deepest_after)
    assert stats["link"]["stray_hello"] == 1
    assert err.count("a lone HELLO from the display mid-session") == 1
    print(f"stray HELLO: deepest {deepest_before:.2f} -> {deepest_after:.2f} deg, {stats['link']}")


def test_flood_during_hold_moves_nothing(spawn, tmp_path, e2e) -> None:
    stats, rows, t_fault, err, relay_out = _run(
        spawn, tmp_path, e2e, 8.0, signal.SIGUSR2, settle_s=0.8
    )
    counts = json.loads(relay_out[-1])
    assert counts["flood_s"] >= 4.9 and counts["flood_bytes"] > 0
    t, drum = rows.floats("t_s"), rows.floats("drum_deg")
    # the flood's span in log time: from the signal to 5 s later
    quiet = [ti for ti in t if t_fault - 0.8 <= ti <= t_fault]  # held, before the flood
    flooded = [i for i, ti in enumerate(t) if t_fault < ti <= t_fault + 5.0]
    assert len(quiet) > 400 and t[flooded[-1]] - t_fault > 4.9
    # every byte of the flood counted as invalid, none dropped, none delaying a reply
    assert stats["invalid_bytes"] == counts["flood_bytes"]
    assert stats["link"]["overrun_bytes"] == 0
    assert not any(rows.flags("watchdog")) and "link watchdog" not in err
    d = [drum[i] for i in flooded]
    assert max(d) - min(d) <= 0.5, (min(d), max(d))
    assert all(rows.cols["mode"][i] == "hold" for i in flooded)
    # the loop's rate during the flood against its rate just before, in the same run
    # (cycles per second of log time: one row a cycle, a skipped slot leaves a gap)
    rate_quiet = (len(quiet) - 1) / (quiet[-1] - quiet[0])
    rate_flood = (len(flooded) - 1) / (t[flooded[-1]] - t[flooded[0]])
    assert rate_flood >= 0.95 * rate_quiet, (rate_flood, rate_quiet)
    print(
        f"flood: {counts['flood_bytes']} bytes in {counts['flood_s']:.2f} s, drum "
        f"{min(d):.3f}..{max(d):.3f} deg, loop {rate_flood:.1f} vs {rate_quiet:.1f} Hz"
    )
