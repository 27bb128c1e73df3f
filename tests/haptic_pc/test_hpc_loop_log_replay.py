"""The real-time loop over an in-memory link, the CSV log, and the replay backend."""

from __future__ import annotations

import csv
import signal
import sys
import threading

import pytest

import protocol
from haptic_pc.controllers import make_controller
from haptic_pc.core import CoreConfig, HapticCore
from haptic_pc.cycle_log import COLUMNS, CycleLog
from haptic_pc.loop import (
    InputOverrides,
    LoopStats,
    RealTimeLoop,
    TimingRecorder,
    parse_foot_switch_script,
)
from haptic_pc.replay import ReplayDevice, ReplayError
from haptic_pc.safety import SafetyConfig
from shared.app import ExitCode
from shared.device import EndOfInput
from shared.endpoint import Endpoint
from shared.link import memory_link_pair
from vr_pc.contact_model import ContactModel, Surface


def approach(t: float) -> float:
    return min(20.0 + 300.0 * max(t - 0.1, 0.0), 90.0)


def test_loop_runs_fixed_cycle_count_exchanges_and_logs(
    tmp_path, vr_responder, scripted_device, nominal_cal
):
    a, b = memory_link_pair()
    stop = threading.Event()
    model = ContactModel(Surface(60, 7142, 650))
    th = threading.Thread(target=vr_responder, args=(b, model, stop))
    th.start()
    try:
        ep = Endpoint(a, protocol.decode_command)
        ep.initiate_handshake(2.0)
        # a 2 s watchdog: a stalled CI machine must not drop the kinematic wall here
        cfg = CoreConfig(exchange_every=10, safety=SafetyConfig(watchdog_s=2.0))
        core = HapticCore(nominal_cal, make_controller("decaff-a"), config=cfg)
        log_path = tmp_path / "run.csv"
        messages = []
        with CycleLog(log_path) as log:
            loop = RealTimeLoop(
                core,
                scripted_device(approach),
                ep,
                seconds=0.4,
                log=log,
                report_every_s=0.1,
                out=sys.stderr,
                on_cycle=lambda r: messages.extend(r.events),
            )
            outcome = loop.run()
    finally:
        stop.set()
        th.join(2)
    assert outcome.exit_code == 0 and outcome.reason == "finished"
    st = outcome.stats
    # the run lasts 0.4 s of monotonic time (not 400 cycles): slots skipped on a
    # loaded machine are not made up for
    assert st.elapsed_s >= 0.4 and st.cycles <= 400 and st.cycles + st.skipped <= 400
    assert st.work_p50_s <= st.work_p99_s <= st.work_max_s
    assert 0 <= st.missed <= st.cycles
    assert any("armed" in m for m in messages)
    rows = list(csv.DictReader(open(log_path)))
    # one row per cycle, then the safe command the device was left with
    assert len(rows) == st.cycles + 1 and tuple(rows[0]) == COLUMNS
    assert rows[-1]["mode"] == "safe" and rows[-1]["motor_on"] == "0"
    assert rows[-1]["drive"] == "off" and float(rows[-1]["t_s"]) > float(rows[-2]["t_s"])
    assert {r["mode"] for r in rows} >= {"free", "hold"}
    sent = [r for r in rows if r["report_byte"]]
    assert len(sent) == (st.cycles + 9) // 10  # every 10th cycle
    assert max(float(r["beta_deg"]) for r in rows) <= 61.0  # the kinematic drum held it


def test_loop_stops_on_request_and_on_link_loss(scripted_device, nominal_cal):
    a, b = memory_link_pair()
    core = HapticCore(nominal_cal, make_controller("traditional"))
    loop = RealTimeLoop(core, scripted_device(lambda t: 30.0), Endpoint(a, protocol.decode_command))
    loop.request_stop("test says stop")
    assert loop.run().reason == "test says stop"
    b.close()
    loop = RealTimeLoop(core, scripted_device(lambda t: 30.0), Endpoint(a, protocol.decode_command))
    out = loop.run()
    # the one exit-code table: 4 = link lost (3 before it, now "port unavailable" only)
    assert out.exit_code == ExitCode.LINK_LOST == 4 and out.reason.startswith("link lost")


def test_input_overrides_and_foot_switch_script(scripted_device, nominal_cal):
    script = parse_foot_switch_script("0.5:up, 1.0:down")
    assert script == [(0.5, False), (1.0, True)]
    ov = InputOverrides(foot_switch_script=script)
    dev = scripted_device(lambda t: 30.0)
    assert ov.apply(dev.read(0.2)).foot_switch_pressed
    assert not ov.apply(dev.read(0.7)).foot_switch_pressed
    assert ov.apply(dev.read(1.2)).foot_switch_pressed
    ov.kill = True
    assert ov.apply(dev.read(1.3)).kill
    for bad in ("1.0", "x:up", "-1:up", "1:sideways", "nan:up", "inf:down", "1e308:up", ":up"):
        with pytest.raises(ValueError):
            parse_foot_switch_script(bad)
    # within the run: an event after --seconds is refused, one at its end taken
    assert parse_foot_switch_script("5:up", 5.0) == [(5.0, False)]
    assert parse_foot_switch_script("1e5:up", None) == [(1e5, False)]  # until stopped
    with pytest.raises(ValueError, match="after the run's end"):
        parse_foot_switch_script("5.01:up", 5.0)


def test_loop_stats_summary():
    import numpy as np

    st = LoopStats.from_samples(np.array([1e-4, 2e-4, 3e-4, 1e-3]), 0.004, 1, 0)
    assert st.achieved_hz == pytest.approx(1000.0) and st.missed_fraction == 0.25
    assert "missed 1 (25.00 %)" in st.summary() and st.to_dict()["cycles"] == 4


def _record(tmp_path, scripted_device, nominal_cal, n=300):
    core = HapticCore(nominal_cal, make_controller("decaff-a"))
    dev = scripted_device(approach, foot=lambda t: t < 0.2)
    path = tmp_path / "rec.csv"
    with CycleLog(path) as log:
        for k in range(n):
            r = dev.read(k * 1e-3)
            res = core.cycle(r, [protocol.PreContact(40)] if k == 1 else [])
            dev.write(res.command)
            log.write(r, res)
    return path


def test_log_rows_reach_the_file_as_they_are_written(tmp_path, nominal_cal):
    from shared.device import SensorReading

    core = HapticCore(nominal_cal, make_controller("decaff-a"))
    path = tmp_path / "live.csv"
    log = CycleLog(path)
    for k in range(5):
        r = SensorReading(k * 1e-3, 1.0, 2.0)
        log.write(r, core.cycle(r))
        # read back through a separate handle while the log is still open
        assert path.read_text().count("\n") == k + 2
    log.close()


def test_log_survives_sigkill_losing_at_most_the_last_row(tmp_path, spawn):
    path = tmp_path / "killed.csv"
    code = f"""
import sys, time
from haptic_pc.calibration import Calibration
from haptic_pc.controllers import make_controller
from haptic_pc.core import HapticCore
from haptic_pc.cycle_log import CycleLog
from shared.device import SensorReading
core = HapticCore(Calibration.nominal(), make_controller("decaff-a"))
log = CycleLog({str(path)!r})
k = 0
while True:
    r = SensorReading(k * 1e-3, 1.0, 2.0)
    log.write(r, core.cycle(r))
    k += 1
    if k == 200:
        print("ROWS 200", flush=True)
    time.sleep(0.0005)
"""
    child = spawn([sys.executable, "-c", code], name="logger")
    child.wait_for_line("ROWS 200", timeout_s=30)
    child.signal(signal.SIGKILL)
    child.wait(10)
    lines = path.read_text().splitlines()
    assert len(lines) >= 201  # header + every row written before the kill
    complete = [ln for ln in lines[1:] if ln.count(",") == len(COLUMNS) - 1]
    assert len(complete) >= len(lines) - 2  # at most the last row is partial


def test_replay_serves_the_recorded_readings(tmp_path, scripted_device, nominal_cal):
    path = _record(tmp_path, scripted_device, nominal_cal)
    rows = list(csv.DictReader(open(path)))
    dev = ReplayDevice(path)
    assert len(dev) == 300 and dev.name == "replay"
    for k in (0, 57, 150, 299):
        r = dev.read(k * 1e-3)
        assert r.finger_pot_v == pytest.approx(float(rows[k]["finger_pot_v"]), abs=1e-5)
        assert r.foot_switch_pressed == (rows[k]["foot_switch"] == "1")
    assert not dev.read(0.25).foot_switch_pressed
    with pytest.raises(EndOfInput):
        dev.read(0.31)


def test_replay_refusals_and_truncated_last_row(tmp_path, scripted_device, nominal_cal):
    with pytest.raises(ReplayError, match="cannot read"):
        ReplayDevice(tmp_path / "nope.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,beta_deg\n0.0,10\n")
    with pytest.raises(ReplayError, match="lacks column"):
        ReplayDevice(bad)
    path = _record(tmp_path, scripted_device, nominal_cal, n=50)
    text = path.read_text()
    path.write_text(text + "0.050000,0.9")  # a crash in the middle of a row
    assert len(ReplayDevice(path)) == 50


def test_backends_are_registered_and_lazy(tmp_path, scripted_device, nominal_cal):
    import subprocess

    from haptic_pc.backends import (
        BackendUnavailable,
        available_backends,
        open_device,
        register_backend,
    )

    assert {"simulated", "replay"} <= set(available_backends())
    with pytest.raises(BackendUnavailable, match="unknown device backend 'daq'"):
        open_device("daq")
    register_backend("broken", "no_such_module_here:Device")
    with pytest.raises(BackendUnavailable, match="cannot be loaded"):
        open_device("broken")
    path = _record(tmp_path, scripted_device, nominal_cal, n=20)
    assert open_device("replay", path=str(path)).name == "replay"
    with pytest.raises(BackendUnavailable, match="refused to open"):
        open_device("simulated", operator="moonwalk")
    # importing haptic_pc (and its backends) imports neither the simulation nor pyserial
    code = (
        "import sys, haptic_pc, haptic_pc.backends, haptic_pc.core, haptic_pc.loop; "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('simulation', 'serial', 'scipy')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_terminal_keys_toggle_foot_switch_and_kill_and_quit(scripted_device, nominal_cal, capsys):
    import io

    from haptic_pc.loop import KeyboardControl

    core = HapticCore(nominal_cal, make_controller("decaff-a"))
    loop = RealTimeLoop(core, scripted_device(lambda t: 30.0), None, out=sys.stderr)
    keys = KeyboardControl(loop, io.StringIO("f\nk\nhelp\nq\nf\n"))
    keys.run()
    assert not loop.overrides.foot_switch_pressed and loop.overrides.kill
    assert loop.stop_requested.is_set() and loop.stop_reason == "stopped from the terminal"
    err = capsys.readouterr().err
    assert "foot switch released (terminal)" in err and "kill ON" in err and "f = foot" in err
    # the overrides act on the very next reading: motor off in that cycle
    r = loop.overrides.apply(scripted_device(lambda t: 30.0).read(0.0))
    assert not r.foot_switch_pressed and r.kill
    res = core.cycle(r, [protocol.PreContact(20)])
    assert not res.motor_on and res.safe_reason == "kill input active"


def test_run_length_is_time_even_at_a_rate_the_loop_cannot_reach(scripted_device, nominal_cal):
    """Issue 11, item 4: ``--rate 1e9 --seconds 2`` counted cycles and never ended."""
    core = HapticCore(nominal_cal, make_controller("traditional"), config=CoreConfig(rate_hz=1e6))
    loop = RealTimeLoop(core, scripted_device(lambda t: 30.0), None, seconds=0.2)
    out = loop.run()
    st = out.stats
    assert out.reason == "finished" and st.elapsed_s >= 0.2
    # a cycle takes tens of microseconds: far fewer than the 200,000 slots ran
    assert st.cycles < 0.5 * 0.2 * 1e6 and st.skipped > st.cycles


def test_timing_recorder_memory_is_bounded() -> None:
    """Issue 11, item 4: with ``--seconds 0`` the recorder grew ~8 kB/s without bound."""
    rec = TimingRecorder(capacity=1000)
    for k in range(3500):
        rec.add(k / 1e6, missed=k % 7 == 0)
    assert rec.n == 3500 and len(rec.work_s) == 1000 and rec._ring.nbytes == 8000
    assert rec.work_s[0] == 2500 / 1e6 and rec.work_s[-1] == 3499 / 1e6  # the last 1000, in order
    assert list(rec.since(3497)) == [3497 / 1e6, 3498 / 1e6, 3499 / 1e6]
    assert rec.since(10).size == 1000  # older than the ring: what is left
    assert rec.max_s == 3499 / 1e6 and rec.missed == 500
    st = LoopStats.from_samples(rec.work_s, 3.5, rec.missed, 0, cycles=rec.n, max_s=rec.max_s)
    assert st.cycles == 3500 and st.achieved_hz == 1000.0
