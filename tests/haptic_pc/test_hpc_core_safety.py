"""The core and its safety layer, cycle by cycle (scripted fake device, no physics)."""

from __future__ import annotations

import math

import pytest

from haptic_pc.calibration import Calibration
from haptic_pc.controllers import ControlMode, make_controller
from haptic_pc.core import CoreConfig, HapticCore, exchange_every_for
from haptic_pc.safety import SafetyConfig
from lockstep import run_lockstep
from protocol import Force, PeerStopped, PreContact, StatusCode, decode_command
from shared.device import DriveMode, SensorReading

DT = 1e-3


def volts(beta_deg: float) -> float:
    return 5.0 * beta_deg / 180.0


def make_core(controller: str = "decaff-a", **safety) -> HapticCore:
    cfg = CoreConfig(
        rate_hz=1000.0, exchange_every=10, safety=SafetyConfig(**{"ramp_s": 0.0, **safety})
    )
    return HapticCore(Calibration.nominal(), make_controller(controller), config=cfg)


def reading(t: float, beta: float, **kw) -> SensorReading:
    return SensorReading(t, volts(beta), volts(90.0), **kw)


def test_exchange_every_for() -> None:
    assert exchange_every_for(1000, 29) == 34
    assert exchange_every_for(1000, 11) == 91
    assert exchange_every_for(100, 1000) == 1


def test_report_byte_every_f_cycles_and_pairing_with_sent_beta() -> None:
    core = make_core()
    reports = [core.cycle(reading(k * DT, 20.0 + k * 0.1)).report_byte for k in range(25)]
    assert [k for k, r in enumerate(reports) if r is not None] == [0, 10, 20]
    assert reports[20] == 22  # whole degrees, rounded
    # the reply latches against the beta that was sent (22), not the current one
    res = core.cycle(reading(0.025, 23.0), [PreContact(30)])
    assert core.controller.latched_deg == 52.0
    assert res.mode is ControlMode.HOLD


def test_safe_start_no_force_until_command_and_outside_then_ramp() -> None:
    core = make_core(ramp_s=0.1)
    r = core.cycle(reading(0.0, 70.0))
    assert r.mode is ControlMode.SAFE and not r.motor_on and not r.armed
    assert r.command.mode is DriveMode.OFF
    # a force code first: the finger is inside a surface -> still not armed
    r = core.cycle(reading(0.001, 70.0), [Force(50)])
    assert not r.armed and not r.motor_on and r.safe_reason.startswith("waiting for the finger")
    r = core.cycle(reading(0.002, 50.0), [PreContact(10)])
    assert r.armed and r.mode is ControlMode.HOLD and "armed" in r.events[0]
    duties = []
    for k in range(3, 200):
        r = core.cycle(reading(k * DT, 61.0), [Force(80)] if k == 3 else [])
        duties.append(r.duty)
    assert duties[0] < 0.05 and duties[50] == pytest.approx(0.8 * 0.51, abs=0.01)
    assert duties[-1] == pytest.approx(0.8)
    assert all(b >= a - 1e-12 for a, b in zip(duties, duties[1:], strict=False))


def _armed_core_in_force(**safety) -> HapticCore:
    core = make_core(**safety)
    core.cycle(reading(0.0, 50.0), [PreContact(10)])
    r = core.cycle(reading(0.001, 61.0), [Force(100)])
    assert r.armed
    r = core.cycle(reading(0.002, 61.0), [Force(60)])
    assert r.mode is ControlMode.FORCE
    return core


def test_foot_switch_release_cuts_motor_in_the_same_cycle() -> None:
    core = _armed_core_in_force()
    for k in range(3, 20):  # PWM at 60 %: the relay is on in most cycles
        core.cycle(reading(k * DT, 61.0))
    r = core.cycle(reading(0.02, 61.0, foot_switch_pressed=False))
    assert r.command.mode is DriveMode.OFF and not r.command.motor_on
    assert r.safe_reason == "foot switch released"
    # pressing again re-arms only through the safe start
    r = core.cycle(reading(0.021, 61.0))
    assert not r.motor_on
    r = core.cycle(reading(0.022, 40.0), [PreContact(20)])
    assert r.armed and r.command.mode is DriveMode.POSITION


def test_kill_and_sensor_fault_cut_motor_in_the_same_cycle() -> None:
    core = _armed_core_in_force()
    r = core.cycle(reading(0.003, 61.0, kill=True))
    assert r.command.mode is DriveMode.OFF and r.safe_reason == "kill input active"
    core = _armed_core_in_force()
    bad = SensorReading(0.003, math.nan, volts(60.0))
    r = core.cycle(bad)
    assert r.command.mode is DriveMode.OFF and "sensor fault" in r.safe_reason
    assert math.isfinite(r.command.servo_target_v)


def test_watchdog_trips_within_its_timeout_and_recovers() -> None:
    timeout = 0.05
    core = _armed_core_in_force(watchdog_s=timeout, retract_s=0.01)
    last_valid = 0.002
    trip = None
    for k in range(3, 200):
        r = core.cycle(reading(k * DT, 61.0))
        if r.watchdog:
            trip = k * DT
            break
    assert trip is not None and trip - last_valid <= timeout + DT + 1e-9
    assert any("link watchdog" in e and "drum retracted" in e for e in r.events)
    # retracting first (motor on, position control to beta + alpha_max), then motor off
    assert r.command.mode is DriveMode.POSITION
    assert r.gamma_deg == pytest.approx(61.0 + 50.0)
    modes = [core.cycle(reading(trip + k * DT, 61.0)).command.mode for k in range(1, 30)]
    assert modes[-1] is DriveMode.OFF and DriveMode.FORCE not in modes
    # bytes again: recovery, then the safe start
    r = core.cycle(reading(trip + 0.031, 40.0), [PreContact(20)])
    assert not r.watchdog and r.armed
    assert r.events[0].startswith("link recovered")


def test_peer_stop_goes_safe() -> None:
    core = _armed_core_in_force()
    r = core.cycle(reading(0.003, 61.0), [PeerStopped()])  # the connection decodes STOP
    assert r.peer_stopped and not r.motor_on


def test_nothing_out_of_range_reaches_the_actuator() -> None:
    core = make_core("traditional")
    core.cycle(reading(0.0, 10.0), [PreContact(40)])
    for k, beta in enumerate([0.0, 179.9, 180.0, -5.0, 200.0, math.inf, math.nan]):
        r = core.cycle(SensorReading((k + 1) * DT, volts(beta), math.nan))
        assert 0.0 <= r.command.servo_target_v <= 5.0
        assert 0.0 <= r.gamma_deg <= 180.0
        if math.isfinite(r.beta_deg):
            assert 0.0 <= r.beta_deg <= 180.0


def test_force_clamp() -> None:
    core = make_core("traditional", max_duty=0.3)
    core.cycle(reading(0.0, 50.0), [PreContact(10)])
    r = core.cycle(reading(0.001, 61.0), [Force(100)])
    assert r.duty == pytest.approx(0.3) and r.clamped


def test_every_byte_is_safe_to_receive() -> None:
    """Any of the 256 bytes, decoded as the Endpoint would, never yields a bad command."""
    core = make_core()
    core.cycle(reading(0.0, 30.0), [PreContact(30)])
    for b in range(256):
        msg = decode_command(b)
        r = core.cycle(reading((b + 1) * DT, 30.0 + (b % 50)), [msg])
        assert math.isfinite(r.command.servo_target_v) and 0 <= r.duty <= 1


def test_lockstep_with_scripted_device_and_contact_model(scripted_device) -> None:
    from vr_pc.contact_model import ContactModel, Surface

    dev = scripted_device(lambda t: min(20.0 + 500.0 * max(t - 0.2, 0.0), 100.0))
    core = make_core()
    model = ContactModel(Surface(60.0, 7142.0, 650.0))
    res = run_lockstep(core, dev, model.respond, seconds=0.6)
    assert res.peak_penetration_deg(60.0) <= 1.0
    assert res.first_contact_deg(60.0) == pytest.approx(60.0, abs=1.0)
    assert res.mode_fraction("hold") > 0.3
    silent = run_lockstep(make_core(), scripted_device(lambda t: 20.0), None, seconds=0.1)
    assert not silent.motor_on.any() and silent.mode_fraction("safe") == 1.0


def test_lockstep_stepper_is_the_same_exchange_model(scripted_device) -> None:
    from lockstep import LockstepStepper
    from vr_pc.contact_model import ContactModel, Surface

    def traj(t: float) -> float:
        return min(20.0 + 400.0 * max(t - 0.1, 0.0), 100.0)

    ref = run_lockstep(
        make_core(), scripted_device(traj), ContactModel(Surface(60, 7142, 650)).respond,
        seconds=0.4, delay_s=0.003,
    )  # fmt: skip
    dev = scripted_device(traj)
    step = LockstepStepper(make_core(), ContactModel(Surface(60, 7142, 650)).respond, delay_s=0.003)
    betas = []
    for k in range(400):
        r = dev.read(k * DT)
        dev.write(step(r))
        betas.append(step.last.beta_deg)
    assert betas == list(ref.beta_deg)
    with pytest.raises(ValueError):
        LockstepStepper(make_core(), None, delay_s=-1.0)


def test_mode_is_reported_to_the_display_when_it_changes(scripted_device) -> None:
    from vr_pc.contact_model import ContactModel, Surface
    from vr_pc.display_peer import DisplayPeer

    model = ContactModel(Surface(60, 7142, 650))
    display = DisplayPeer(model)
    sent = []

    def peer(byte: int, t: float):
        sent.append(byte)
        return display(byte, t)

    dev = scripted_device(lambda t: min(20.0 + 400.0 * max(t - 0.1, 0.0), 100.0))
    res = run_lockstep(make_core(), dev, peer, seconds=0.4)
    modes = [b for b in sent if b >= 200]
    assert modes[:2] == [int(StatusCode.MODE_SAFE), int(StatusCode.MODE_FREE)]
    assert int(StatusCode.MODE_HOLD) in modes
    assert all(a != b for a, b in zip(modes, modes[1:], strict=False))  # only changes
    assert model.haptic_mode == "hold"
    assert res.invalid_bytes == 0
    quiet = HapticCore(
        Calibration.nominal(),
        make_controller("decaff-a"),
        config=CoreConfig(exchange_every=10, report_mode=False),
    )
    assert quiet.cycle(reading(0.0, 20.0)).mode_report is None


def test_a_retract_begun_by_the_watchdog_finishes_when_the_link_returns_sooner() -> None:
    """Issue 26: haptic-pc's own 0.5 s stall ended with the link back 27 ms into the
    retract; the motor was cut mid-swing and the drum coasted to 187.8 deg. The retract
    now runs its --retract time (position control, toward beta + 50 clamped to 180)."""
    retract = 0.3
    core = _armed_core_in_force(watchdog_s=0.05, retract_s=retract)
    k = 3
    while not (r := core.cycle(reading(k * DT, 61.0))).watchdog:
        k += 1
    trip = k * DT
    # the finger still pressed (a force code): the link is back, not yet armed
    after = [core.cycle(reading(trip + j * DT, 61.0), [Force(100)] if j >= 20 else [])
             for j in range(1, 400)]  # fmt: skip
    assert not after[25].watchdog and not after[25].armed  # recovered, waiting
    for j, r in enumerate(after, start=1):
        t = trip + j * DT
        if t - trip < retract - DT:  # the retract runs on: drum driven, never coasting free
            assert r.command.mode is DriveMode.POSITION and r.command.motor_on, j
            assert r.gamma_deg == pytest.approx(min(61.0 + 50.0, 180.0))
        elif t - trip > retract + DT:
            assert r.command.mode is DriveMode.OFF, j  # then the motor off, as before
