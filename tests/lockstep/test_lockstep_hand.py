"""The lockstep hand: N=1 is today's lockstep, the wire arithmetic, no cross-talk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.finger_cost import (
    B_RIGID,
    K_RIGID,
    SLEW_M_PER_S,
    SURFACES_DEG,
    grasp_scripts,
    run_grasp,
)
from haptic_pc.simulated import make_operator, open_simulated
from lockstep import DEFAULT_DELAY_S, build_lockstep, default_calibration, true_angles_probe
from lockstep.hand import build_hand, hand_wire, paced_exchange_every
from protocol import exchange_ceiling_hz
from shared.device import Device, SensorReading
from vr_pc.contact_model import Surface

SURFACE = Surface(60.0, 7142.0, 650.0)
COLUMNS = (
    "t_s",
    "beta_deg",
    "beta_dot_deg_s",
    "drum_deg",
    "gamma_deg",
    "duty",
    "mode",
    "motor_on",
    "watchdog",
    "armed",
    "report_byte",
    "command_byte",
)


def _same_trace(a, b) -> None:
    assert len(a) == len(b) > 0
    for key in COLUMNS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert set(a.probes) == set(b.probes)
    for key in a.probes:
        np.testing.assert_array_equal(a.probes[key], b.probes[key], err_msg=key)
    assert a.events == b.events


# -- the wire ---------------------------------------------------------------------------


def test_wire_arithmetic_from_the_frame_bytes_at_the_baud():
    one = hand_wire(1, 9600)
    assert one.frame_bytes == 1 and one.byte_s == pytest.approx(10 / 9600)
    assert one.round_trip_s == pytest.approx(DEFAULT_DELAY_S)  # 2.08 ms: today's delay
    five = hand_wire(5, 9600)
    assert five.frame_bytes == 7  # start, 5 slots, end
    assert five.frame_s == pytest.approx(7 * 10 / 9600)
    assert five.round_trip_s == pytest.approx(14 * 10 / 9600)
    for n in range(1, 6):
        for baud in (9600, 19200, 57600, 115200):
            w = hand_wire(n, baud)
            assert w.ceiling_hz == pytest.approx(exchange_ceiling_hz(n, baud))
            assert w.ceiling_hz * w.round_trip_s == pytest.approx(1.0)


def test_paced_exchange_period_is_the_whole_cycles_no_shorter_than_the_round_trip():
    assert paced_exchange_every(1000.0, hand_wire(1, 9600)) == 3  # 2.08 ms -> 3 cycles
    assert paced_exchange_every(1000.0, hand_wire(5, 9600)) == 15  # 14.58 ms -> 15
    assert paced_exchange_every(1000.0, hand_wire(3, 19200)) == 6  # 5.21 ms -> 6
    assert paced_exchange_every(1000.0, hand_wire(1, 115200)) == 1  # the loop caps it
    for n in range(1, 6):
        for baud in (9600, 19200, 57600, 115200):
            w = hand_wire(n, baud)
            every = paced_exchange_every(1000.0, w)
            assert every / 1000.0 >= w.round_trip_s - 1e-12
            assert every == 1 or (every - 1) / 1000.0 < w.round_trip_s
    # a slower requested rate is honoured; a faster one is refused, naming the ceiling
    assert paced_exchange_every(1000.0, hand_wire(5, 9600), 29.0) == 34
    with pytest.raises(ValueError, match=r"exchange_hz 100 exceeds .* 5 finger\(s\) at 9600"):
        paced_exchange_every(1000.0, hand_wire(5, 9600), 100.0)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="exchange_hz"):
            paced_exchange_every(1000.0, hand_wire(2, 9600), bad)
    with pytest.raises(ValueError, match="baud"):
        hand_wire(2, 0)
    with pytest.raises(ValueError, match="fingers"):
        hand_wire(6, 9600)


@pytest.mark.parametrize(("fingers", "baud"), [(1, 9600), (3, 9600), (5, 19200), (2, 115200)])
def test_the_first_reply_reaches_the_core_one_round_trip_after_the_first_report(fingers, baud):
    res = run_grasp("decaff-a", fingers, baud, calibration=default_calibration(), seconds=0.1)
    w = hand_wire(fingers, baud)
    first = math.ceil(w.round_trip_s * 1000.0 - 1e-9)  # the first cycle at or after it
    for tr in res.fingers:
        assert tr.report_byte[0] >= 0  # cycle 0 reports
        assert (tr.command_byte[:first] == -1).all()
        assert tr.command_byte[first] >= 0
    assert res.frames_lost == 0 and res.invalid_bytes == 0 and res.unpaired_replies == 0
    assert res.exchange_hz == pytest.approx(1000.0 / paced_exchange_every(1000.0, w))


# -- one finger is today's lockstep ----------------------------------------------------


def _slow():
    return open_simulated(make_operator("slow", speed_deg_s=300, target_deg=90))


@pytest.mark.parametrize("controller", ["decaff-a", "decaff-b", "traditional"])
@pytest.mark.parametrize("exchange_hz", [29.0, None])
def test_one_finger_hand_is_the_single_finger_lockstep_trace_for_trace(controller, exchange_hz):
    cal = default_calibration()
    hand = build_hand(
        controller, [SURFACE], [_slow()], baud=9600, exchange_hz=exchange_hz, calibration=cal
    )
    got = hand.run(1.2, probe=true_angles_probe)
    every = hand.exchange_every
    assert every == (34 if exchange_hz else 3)
    rig = build_lockstep(controller, SURFACE, _slow(), exchange_hz=1000.0 / every, calibration=cal)
    want = rig.run(1.2, probe=true_angles_probe)  # the default delay: 9600 baud
    _same_trace(got.fingers[0], want)
    assert got.frames_sent == int((want.report_byte >= 0).sum())  # single bytes, no frames


# -- no cross-talk ------------------------------------------------------------------------


@pytest.mark.parametrize("controller", ["decaff-a", "decaff-b", "traditional"])
def test_each_finger_of_a_hand_is_a_lone_finger_at_the_same_period_and_delay(controller):
    """Block-diagonal: finger i of 3 on one framed link == finger i alone, given the hand's
    exchange period and its round trip as the one-byte lockstep's delay."""
    cal = default_calibration()
    seconds = 1.3
    hand = run_grasp(controller, 3, 9600, calibration=cal, seconds=seconds)
    assert hand.frames_sent > 100 and hand.frames_lost == 0
    for i, script in enumerate(grasp_scripts(3)):
        dev = open_simulated(script, slew_limit_m_per_s=SLEW_M_PER_S)
        lone = build_lockstep(
            controller,
            Surface(SURFACES_DEG[i], K_RIGID, B_RIGID),
            dev,
            exchange_hz=hand.exchange_hz,
            calibration=cal,
        )
        assert lone.core.config.exchange_every == hand.exchange_every == 11
        want = lone.run(seconds, delay_s=hand.wire.round_trip_s, probe=true_angles_probe)
        _same_trace(hand.fingers[i], want)
    # and the fingers really differ (each its own surface and arrival)
    assert len({float(tr.probes["true_deg"].max()) for tr in hand.fingers}) == 3


class _FingerFault(Device):
    """A device whose finger pot reads NaN from ``from_s`` on (a broken wire)."""

    def __init__(self, inner: Device, from_s: float) -> None:
        self.inner = inner
        self.from_s = from_s
        self.servo_min_v = inner.servo_min_v
        self.servo_max_v = inner.servo_max_v

    def read(self, t_s: float) -> SensorReading:
        r = self.inner.read(t_s)
        if t_s >= self.from_s:
            return SensorReading(r.t_s, math.nan, r.drum_pot_v, r.foot_switch_pressed, r.kill)
        return r

    def write(self, cmd) -> None:
        self.inner.write(cmd)

    def close(self) -> None:
        self.inner.close()

    @property
    def world(self):
        return self.inner.world


def test_one_fingers_sensor_fault_sends_it_safe_alone_and_the_others_run_on_unchanged():
    cal = default_calibration()
    scripts = grasp_scripts(3)
    surfaces = [Surface(s, K_RIGID, B_RIGID) for s in SURFACES_DEG[:3]]

    def devices(fault: bool):
        out = [open_simulated(s, slew_limit_m_per_s=SLEW_M_PER_S) for s in scripts]
        if fault:
            out[1] = _FingerFault(out[1], 0.3)
        return out

    runs = [
        build_hand("decaff-a", surfaces, devices(fault), calibration=cal).run(
            1.0, probe=true_angles_probe
        )
        for fault in (False, True)
    ]
    clean, faulty = runs
    _same_trace(faulty.fingers[0], clean.fingers[0])
    _same_trace(faulty.fingers[2], clean.fingers[2])
    broken = faulty.fingers[1]
    after = broken.t_s >= 0.3
    assert (broken.mode[after] == 3).all()  # safe from its first invalid reading on
    # and no reply reached it since (the replies in its old slot were withheld): it got
    # the replies to the frames sent before 0.3 s only, the others every one
    every, rt = faulty.exchange_every, faulty.wire.round_trip_s
    before = len(range(0, 300, every))
    assert clean.finger_replies == (faulty.replies,) * 3
    assert faulty.finger_replies[0] == faulty.finger_replies[2] == faulty.replies
    assert faulty.finger_replies[1] == before
    assert faulty.replies == len(range(0, math.floor((1.0 - rt) * 1000) + 1, every))
    assert not (clean.fingers[1].mode[after] == 3).any()
    np.testing.assert_array_equal(broken.mode[~after], clean.fingers[1].mode[~after])
    assert faulty.frames_lost == 0 and faulty.invalid_bytes == 0
