"""Faults during a held press (issue 26): real vr-pc and haptic-pc, a real relay between.

The cable is two socat pairs joined by ``e2e_relay.py`` (a real process that
forwards every byte both ways and injects bytes toward haptic-pc on a
signal), so the fault comes from the display's side of the line while both
programs run unchanged. DECAFF-A, the rigid surface at 60 deg.

One held press (the hold operator: a press to 70 deg, held; the drum holds
the finger at the wall) takes five faults in turn, each once the previous
one is over (module scope: one run, each test reads its own window):

1. one stray HELLO byte: the wall stays latched at 60 deg, the finger goes no
   deeper, haptic-pc counts ``stray_hello`` = 1 and says so once;
2. a 5 s flood of invalid bytes: no watchdog trip, the drum does not move, the
   loop keeps >= 95 % of its rate before the flood;
3. vr-pc frozen 80 ms (SIGSTOP, shorter than the watchdog): nothing changes;
4. haptic-pc itself stalled 0.5 s: its watchdog trips on waking, the retract
   runs to its end though vr-pc's bytes are back at once (the drum never
   coasts past 180 deg), and the finger, still pressing, stays safe with one
   instruction to withdraw it (docs/faults.md: a held press is never
   re-engaged);
5. vr-pc frozen 1.3 s: the watchdog trips again; safe through it, to the end.

A tapping finger takes the two freezes too: after the 1.3 s one it re-arms
outside the surface and its first press stops within 1 deg of the wall.
Fault times are read from haptic-pc's own log (its time base); no drum
reading ever leaves the drum's 0..180 deg.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from .conftest import SOCAT_PAIR, CycleRows, _Proc, haptic_args, read_rows, stats_line, vr_args
from .conftest import last_row as _last_row
from .conftest import wait_for_row as _wait_for_row

pytestmark = pytest.mark.integration

RELAY = str(Path(__file__).resolve().parent / "e2e_relay.py")
RIGID = ("--stiffness", "7142", "--damping", "650")
SURFACE_DEG = 60.0
WATCHDOG_S = 0.25
CODING_WINDOW_S = 1.0
FLOOD_S = 5.0
DRUM_RANGE_DEG = (0.0, 180.0)
#: the drum map's rounding in the log (3 decimals) and the pot's 12-bit step
DRUM_READ_FLOOR_DEG = 0.05


@dataclass
class FaultRun:
    stats: dict
    rows: CycleRows
    times: dict[str, float]  # log time at which each fault began (and ended)
    haptic_err: str
    relay_out: list[str]


def _held_for(log: Path, hold_s: float) -> float:
    first = _wait_for_row(
        log, lambda r: r["mode"] == "hold" and r["motor_on"] == "1", 30, "the press held"
    )
    t0 = float(first["t_s"])
    return float(_wait_for_row(log, lambda r: float(r["t_s"]) >= t0 + hold_s, 30, "a hold")["t_s"])


def _until(log: Path, t_s: float, what: str) -> float:
    return float(_wait_for_row(log, lambda r: float(r["t_s"]) >= t_s, 30, what)["t_s"])


def _freeze(vr: _Proc, log: Path, seconds: float, times: dict, name: str) -> None:
    times[name] = float(_last_row(log)["t_s"])
    vr.signal(signal.SIGSTOP)
    times[name + "_end"] = _until(log, times[name] + seconds, name)
    vr.signal(signal.SIGCONT)


def _system(d: Path, operator: list[str], seconds: float, script) -> FaultRun:
    d.mkdir(parents=True)
    procs: list[_Proc] = []
    try:
        ends = []
        for name in ("disp", "dev"):
            a, b = str(d / f"{name}A"), str(d / f"{name}B")
            socat = _Proc(["bash", SOCAT_PAIR, a, b], d / f"{name}.out", d / f"{name}.err")
            procs.append(socat)
            socat.wait_for_line("PAIR ", 10)
            ends.append((a, b))
        (vr_port, relay_disp), (relay_dev, hp_port) = ends
        relay = _Proc(
            [sys.executable, RELAY, "--display", relay_disp, "--device", relay_dev,
             "--flood-s", f"{FLOOD_S:g}"],
            d / "relay.out", d / "relay.err",
        )  # fmt: skip
        procs.append(relay)
        relay.wait_for_line("READY", 20)
        vr = _Proc(vr_args(vr_port, None, *RIGID), d / "vr.out", d / "vr.err")
        procs.append(vr)
        vr.wait_for_line("READY", 30)
        log = d / "haptic.csv"
        hp = _Proc(
            haptic_args(hp_port, log, seconds, *operator, "--report-every", "0"),
            d / "hp.out", d / "hp.err",
        )  # fmt: skip
        procs.append(hp)
        hp.wait_for_line("READY", 30)
        times: dict[str, float] = {}
        script(relay, vr, hp, log, times)
        assert hp.proc.wait(seconds + 60) == 0, hp.stderr()[-3000:]
        assert vr.stop() == 0, vr.stderr()[-3000:]
        assert relay.stop() == 0, relay.stderr()[-3000:]
        for p in (hp, vr, relay):
            assert "Traceback" not in p.stderr(), p.stderr()[-3000:]
        return FaultRun(stats_line(hp.lines()), read_rows(log), times, hp.stderr(), relay.lines())
    finally:
        for p in reversed(procs):
            p.stop()


def _held_script(relay: _Proc, vr: _Proc, hp: _Proc, log: Path, times: dict) -> None:
    times["hello"] = _held_for(log, 0.5)
    relay.signal(signal.SIGUSR1)
    # the flood once the HELLO's coding window is over (it is counted stray by then)
    times["flood"] = _until(log, times["hello"] + CODING_WINDOW_S + 0.3, "the coding window")
    relay.signal(signal.SIGUSR2)
    times["flood_end"] = _until(log, times["flood"] + FLOOD_S + 0.3, "the flood's end")
    _freeze(vr, log, 0.08, times, "freeze_80ms")
    times["stall"] = _until(log, times["freeze_80ms_end"] + 0.5, "a hold after it")
    # haptic-pc's own stall: its log stops, so the wall clock times it
    hp.signal(signal.SIGSTOP)
    time.sleep(0.5)
    hp.signal(signal.SIGCONT)
    t = _until(log, times["stall"] + 0.6, "the loop after its stall")
    _freeze(vr, log, 1.3, times, "freeze_1300ms")
    assert times["freeze_1300ms"] >= t


def _tap_script(relay: _Proc, vr: _Proc, hp: _Proc, log: Path, times: dict) -> None:
    t = _held_for(log, 0.05)
    _freeze(vr, log, 0.08, times, "freeze_80ms")
    _until(log, max(t, times["freeze_80ms_end"]) + 1.0, "taps after the short freeze")
    _freeze(vr, log, 1.3, times, "freeze_1300ms")


@pytest.fixture(scope="module")
def held(tmp_path_factory) -> FaultRun:
    return _system(tmp_path_factory.mktemp("held") / "run", ["--operator", "hold"], 14.0,
                   _held_script)  # fmt: skip


@pytest.fixture(scope="module")
def tapped(tmp_path_factory) -> FaultRun:
    taps = ["--operator", "tap", "--operator-param", "taps=40"]
    return _system(tmp_path_factory.mktemp("tapped") / "run", taps, 5.0, _tap_script)


def _window(rows: CycleRows, t0: float, t1: float) -> list[int]:
    return [i for i, t in enumerate(rows.floats("t_s")) if t0 < t <= t1]


def test_stray_hello_mid_press_keeps_the_wall(held) -> None:
    rows, t_hello = held.rows, held.times["hello"]
    assert sum(ln.startswith("HELLO t=") for ln in held.relay_out) == 1
    beta, gamma, modes = rows.floats("beta_deg"), rows.floats("gamma_deg"), rows.cols["mode"]
    before = _window(rows, t_hello - 0.5, t_hello)
    after = _window(rows, t_hello, held.times["flood"])
    # the wall stays latched where it was: held at 60 deg by position control
    assert all(modes[i] == "hold" for i in after), sorted({modes[i] for i in after})
    assert all(abs(gamma[i] - SURFACE_DEG) <= 1.0 for i in after)
    assert not any(rows.flags("watchdog")[i] for i in after)
    # and the finger goes no deeper than before the HELLO (within 1 deg)
    deepest_before = max(beta[i] for i in before) - SURFACE_DEG
    deepest_after = max(beta[i] for i in after) - SURFACE_DEG
    assert deepest_after <= deepest_before + 1.0, (deepest_before, deepest_after)
    assert held.stats["link"]["stray_hello"] == 1
    assert held.haptic_err.count("a lone HELLO from the display mid-session") == 1
    print(f"stray HELLO: deepest {deepest_before:.2f} -> {deepest_after:.2f} deg")


def test_flood_during_hold_moves_nothing(held) -> None:
    rows, t0 = held.rows, held.times["flood"]
    counts = json.loads(held.relay_out[-1])
    assert counts["flood_s"] >= FLOOD_S - 0.1 and counts["flood_bytes"] > 0
    t, drum = rows.floats("t_s"), rows.floats("drum_deg")
    quiet = _window(rows, t0 - 0.8, t0)  # held, after the HELLO, before the flood
    flooded = _window(rows, t0, t0 + FLOOD_S)
    assert len(quiet) > 400 and t[flooded[-1]] - t0 > FLOOD_S - 0.1
    # every byte of the flood counted as invalid, none dropped, none delaying a reply
    assert held.stats["invalid_bytes"] == counts["flood_bytes"]
    assert held.stats["link"]["overrun_bytes"] == 0
    assert not any(rows.flags("watchdog")[i] for i in flooded)
    d = [drum[i] for i in flooded]
    assert max(d) - min(d) <= 0.5, (min(d), max(d))
    assert all(rows.cols["mode"][i] == "hold" for i in flooded)
    # the loop's rate during the flood against its rate just before, in the same run
    # (rows a second of log time: one row a cycle, a skipped slot leaves a gap)
    rate_quiet = (len(quiet) - 1) / (t[quiet[-1]] - t[quiet[0]])
    rate_flood = (len(flooded) - 1) / (t[flooded[-1]] - t[flooded[0]])
    assert rate_flood >= 0.95 * rate_quiet, (rate_flood, rate_quiet)
    print(
        f"flood: {counts['flood_bytes']} bytes in {counts['flood_s']:.2f} s, drum "
        f"{min(d):.3f}..{max(d):.3f} deg, loop {rate_flood:.1f} vs {rate_quiet:.1f} Hz"
    )


def _no_drum_past_its_range(run: FaultRun) -> None:
    drum = run.rows.floats("drum_deg")
    lo, hi = DRUM_RANGE_DEG
    assert lo - DRUM_READ_FLOOR_DEG <= min(drum) and max(drum) <= hi + DRUM_READ_FLOOR_DEG


def test_an_80_ms_freeze_during_hold_changes_nothing(held) -> None:
    rows, t0 = held.rows, held.times["freeze_80ms"]
    beta, modes = rows.floats("beta_deg"), rows.cols["mode"]
    before = _window(rows, t0 - 0.5, t0)
    after = _window(rows, t0, held.times["stall"])
    assert not any(rows.flags("watchdog")[i] for i in after)
    assert all(modes[i] == "hold" for i in after)
    grew = max(beta[i] for i in after) - max(beta[i] for i in before)
    assert grew <= 1.0
    print(f"80 ms freeze, held: deepest grew {grew:+.2f} deg")


def test_haptic_pcs_own_stall_mid_press_never_lets_the_drum_coast_past_its_range(held) -> None:
    """haptic-pc SIGSTOPped 0.5 s in the held press: on waking its watchdog trips and
    vr-pc's bytes are back within ~30 ms; the retract it began runs to its end (the motor
    was cut mid-swing and the drum coasted to 187.8 deg, issue 26), then the finger, still
    pressing, stays safe until withdrawn."""
    rows = held.rows
    wd, drum = rows.flags("watchdog"), rows.floats("drum_deg")
    stalled = _window(rows, held.times["stall"], held.times["freeze_1300ms"])
    k = next(i for i in stalled if wd[i])  # the stall tripped the watchdog
    k_back = next(i for i in stalled if i > k and not wd[i])  # and the link came back
    assert all(rows.cols["mode"][i] == "safe" for i in stalled if i >= k)
    assert held.haptic_err.count("withdraw it to re-arm") == 1  # said once, at the first gap
    _no_drum_past_its_range(held)
    t = rows.floats("t_s")
    print(f"haptic-pc stall: link back {t[k_back] - t[k]:.3f} s after the trip, max drum "
          f"{max(drum[i] for i in stalled):.2f} deg")  # fmt: skip


def test_a_1300_ms_freeze_during_hold_stays_safe_until_withdrawn(held) -> None:
    """(After the stall above the finger is already held safe; the freeze trips the
    watchdog again, and the device stays safe through it and to the end.)"""
    rows, t0 = held.rows, held.times["freeze_1300ms"]
    t, beta, wd = rows.floats("t_s"), rows.floats("beta_deg"), rows.flags("watchdog")
    after = _window(rows, t0, t[-1])
    k_wd = next(i for i in after if wd[i])
    assert t[k_wd] - t0 <= WATCHDOG_S + 0.05  # tripped within the watchdog
    k_back = next(i for i in after if i > k_wd and not wd[i])  # the link came back ...
    # ... and the finger, still pressing, stays safe (motor off) to the end: never
    # re-engaged, the drum never brought back into a press in progress
    assert all(rows.cols["mode"][i] == "safe" for i in after)
    assert all(rows.cols["motor_on"][i] == "0" for i in range(k_back, len(t)))
    err = held.haptic_err
    assert err.count("withdraw it to re-arm") == 1 and err.count("link recovered") == 2
    assert held.stats["link"]["silences"] == 2  # the stall's and the freeze's
    _no_drum_past_its_range(held)
    stale = held.stats["link"]["stale_replies"]
    print(
        f"1.3 s freeze, held: watchdog after {t[k_wd] - t0:.3f} s, link back after "
        f"{t[k_back] - t0:.3f} s, finger at {beta[-1]:.2f} deg ({beta[-1] - SURFACE_DEG:.2f} "
        f"in), {stale} stale replies in the run, max drum {max(rows.floats('drum_deg')):.2f} deg"
    )


def _presses(beta: list[float], idx: list[int]) -> list[float]:
    """Peak penetration of each press (a run of rows past the surface - 5 deg)."""
    peaks, cur = [], None
    for i in idx:
        if beta[i] >= SURFACE_DEG - 5.0:
            cur = max(cur if cur is not None else -1e9, beta[i] - SURFACE_DEG)
        elif cur is not None:
            peaks.append(cur)
            cur = None
    return peaks


def test_freezes_while_tapping_the_first_press_after_stops_at_the_wall(tapped) -> None:
    rows = tapped.rows
    t, beta, wd = rows.floats("t_s"), rows.floats("beta_deg"), rows.flags("watchdog")
    t80, t13 = tapped.times["freeze_80ms"], tapped.times["freeze_1300ms"]
    short = _window(rows, t80, t13)
    assert not any(wd[i] for i in short)
    assert max(_presses(beta, short)) <= 1.0
    after = _window(rows, t13, t[-1])
    k_back = next(i for i in after if i > next(j for j in after if wd[j]) and not wd[i])
    presses = _presses(beta, [i for i in after if i >= k_back])
    assert presses, "no press after the link came back"
    assert presses[0] <= 1.0, presses
    assert "armed: finger outside" in tapped.haptic_err.split("link recovered")[1]
    _no_drum_past_its_range(tapped)
    print(f"freezes, tapped: presses after 80 ms {max(_presses(beta, short)):.2f} deg, "
          f"after 1.3 s first {presses[0]:.2f} deg, then {presses[1:4]}")  # fmt: skip
