"""The hand (haptic_pc.hand): N finger channels, one framed link, faults isolated per finger.

In-process: the simulated hand (simulation.hand_device), the real pure
connections on both sides (protocol.HapticConnection / DisplayConnection)
and a display stand-in answering each finger from its own rigid surface, one
cycle of delay each way. No clock, no port.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

import protocol
from haptic_pc.calibration import Calibration
from haptic_pc.controllers import ControlMode, make_controller
from haptic_pc.core import CoreConfig, HapticCore
from haptic_pc.hand import ChannelCheck, HandCore
from haptic_pc.hand_log import HandCycleLog, finger_rows, hand_columns
from haptic_pc.replay import ReplayDevice
from haptic_pc.simulated import make_operator, simulated_calibration
from protocol import (
    DisplayConnection,
    Force,
    FrameReply,
    HapticConnection,
    PeerStopped,
    PreContact,
    ReportFrame,
    Status,
    StatusCode,
)
from shared.device import (
    ActuatorCommand,
    DriveMode,
    HandReading,
    OneFingerHand,
    SensorReading,
)
from simulation.hand_device import Delayed, SimulatedHand, staggered_hand

PERIOD_S = 1e-3
SURFACES = (55.0, 60.0, 65.0)


@pytest.fixture(scope="module")
def calibration() -> Calibration:
    return simulated_calibration()


def tap_scripts(surfaces=SURFACES):
    return [
        make_operator("tap", rest_deg=s - 30, press_deg=s + 15, rate_hz=1.5, taps=10)
        for s in surfaces
    ]


def hand_core(cal: Calibration, device, controller: str = "decaff-a") -> HandCore:
    return HandCore(
        [
            HapticCore(
                cal,
                make_controller(controller),
                config=CoreConfig(exchange_every=34),
                servo_min_v=device.servo_min_v[i],
                servo_max_v=device.servo_max_v[i],
            )
            for i in range(device.fingers)
        ]
    )


class Rig:
    """The hand against an in-process display: each finger's own rigid surface.

    ``answer``: the display replies (False: it has gone silent). ``per_finger``
    counts, per finger, the replies its core received.
    """

    def __init__(self, core: HandCore, device, surfaces=SURFACES) -> None:
        self.core, self.device, self.surfaces = core, device, surfaces
        n = core.fingers
        self.hc = HapticConnection(fingers=n, watchdog_s=core.config.safety.watchdog_s)
        self.dc = DisplayConnection(fingers=None)
        self.to_display = b""
        self.to_haptic = b""
        self.answer = True
        self.stop_at_s: float | None = None
        self.k = 0
        self.results = []
        self.replies_per_finger = [0] * n
        self._handshake()

    def _handshake(self) -> None:
        t = 0.0
        self.to_display = self.hc.hello(t)
        for _ in range(10):
            self.dc.receive_data(self.to_display, t)
            self.to_display = b""
            self.hc.receive_data(self.dc.data_to_send(), t)
            if self.hc.fingers_settled:
                break
        assert self.hc.fingers == self.core.fingers

    def _display(self, t: float) -> None:
        events = self.dc.receive_data(self.to_display, t)
        self.to_display = b""
        out = bytearray(self.dc.data_to_send())
        for ev in events:
            if isinstance(ev, ReportFrame) and self.answer:
                cmds = []
                for i, b in enumerate(ev.betas):
                    alpha = self.surfaces[i] - b.beta_deg
                    cmds.append(protocol.command_for_contact(alpha, 100.0 if alpha < 0 else 0.0))
                out += self.dc.send_frame(cmds, ev.seq)
        if self.stop_at_s is not None and t >= self.stop_at_s:
            out += bytes((int(StatusCode.STOP),))
            self.stop_at_s = None
        self.to_haptic = bytes(out)

    def run(self, seconds: float) -> None:
        end = self.k + round(seconds / PERIOD_S)
        while self.k < end:
            t = self.k * PERIOD_S
            valid = self.hc.stats.valid
            events = self.hc.receive_data(self.to_haptic, t) + self.hc.check(t)
            self.to_haptic = b""
            for ev in events:
                if isinstance(ev, FrameReply):
                    for i in range(self.core.fingers):
                        self.replies_per_finger[i] += 1
            res = self.core.cycle(
                self.device.read_hand(t), events, heard=self.hc.stats.valid != valid
            )
            self.device.write_hand(res.commands)
            if res.report_frame is not None:
                self.to_display += self.hc.send_frame(res.report_frame, t)
                if res.mode_frame is not None:
                    self.to_display += self.hc.send_announcement_frame(
                        [Status(c) for c in res.mode_frame]
                    )
            self._display(t)
            self.results.append(res)
            self.k += 1

    def finger(self, i: int, since_s: float = 0.0):
        return [r.fingers[i] for r in self.results if r.t_s >= since_s]


def _pot_at(volts: float, from_s: float):
    def hook(v: float, channel: int, t_s: float) -> float:
        return volts if channel == 0 and t_s >= from_s else v

    return hook


def _trace(results) -> list[tuple]:
    return [(r.command, r.mode, r.gamma_deg, r.last_command_byte) for r in results]


# -- routing -----------------------------------------------------------------------


def test_each_slot_of_a_reply_frame_reaches_its_own_finger(calibration) -> None:
    device = staggered_hand(tap_scripts())
    core = hand_core(calibration, device)
    first = core.cycle(device.read_hand(0.0))
    assert first.report_frame is not None and len(first.report_frame) == 3
    cmds = (PreContact(7), Force(42), PreContact(31))
    reply = FrameReply(cmds, first.report_frame, 0.0, 0)
    res = core.cycle(device.read_hand(PERIOD_S), [reply], heard=True)
    got = [r.last_command_byte for r in res.fingers]
    assert got == [protocol.encode_command(c) for c in cmds]
    assert [r.force_percent for r in res.fingers] == [None, 42, None]


def test_announcement_frame_slots_set_each_finger_surface_class(calibration) -> None:
    device = staggered_hand(tap_scripts())
    core = hand_core(calibration, device)
    core.cycle(device.read_hand(0.0))
    rigid, soft = Status(StatusCode.SURFACE_RIGID), Status(StatusCode.SURFACE_SOFT)
    core.cycle(device.read_hand(PERIOD_S), [protocol.AnnouncementFrame((soft, rigid, soft))])
    assert [c.controller.surface_class for c in core.cores] == ["soft", "rigid", "soft"]


def test_link_events_reach_every_finger(calibration) -> None:
    device = staggered_hand(tap_scripts())
    core = hand_core(calibration, device)
    core.cycle(device.read_hand(0.0))
    res = core.cycle(device.read_hand(PERIOD_S), [PeerStopped()], heard=True)
    assert res.peer_stopped and all(r.peer_stopped for r in res.fingers)


def test_cores_must_share_rate_and_exchange(calibration) -> None:
    a = HapticCore(calibration, make_controller("decaff-a"), config=CoreConfig(exchange_every=34))
    b = HapticCore(calibration, make_controller("decaff-a"), config=CoreConfig(exchange_every=10))
    with pytest.raises(ValueError, match="one loop needs one rate and one exchange"):
        HandCore([a, b])
    with pytest.raises(ValueError, match="its own HapticCore"):
        HandCore([a, a])
    with pytest.raises(ValueError, match="1..5"):
        HandCore([])


# -- grasping, and faults isolated per finger ------------------------------------------


def test_hand_holds_each_finger_at_its_own_surface(calibration) -> None:
    device = staggered_hand(tap_scripts(), stagger_s=0.1)
    rig = Rig(hand_core(calibration, device), device)
    rig.run(1.5)
    for i, surface in enumerate(SURFACES):
        betas = [r.beta_deg for r in rig.finger(i)]
        assert max(betas) - surface < 1.5, (i, max(betas))
        assert any(r.mode is ControlMode.HOLD for r in rig.finger(i))
    # every finger got every reply frame's slot
    assert rig.replies_per_finger[0] > 40
    assert len(set(rig.replies_per_finger)) == 1


def test_one_finger_sensor_fault_leaves_the_others_running_exactly(calibration) -> None:
    """Finger 2's pot reads 6 V (a broken wire) from 0.6 s: finger 2 goes safe, motor off,
    in that cycle; fingers 1 and 3 run on bit for bit as in a run without the fault."""
    fault_s = 0.6
    healthy_dev = staggered_hand(tap_scripts(), stagger_s=0.05)
    healthy = Rig(hand_core(calibration, healthy_dev), healthy_dev)
    healthy.run(1.6)
    faulty_dev = staggered_hand(
        tap_scripts(), stagger_s=0.05, sensor_hooks=[[], [_pot_at(6.0, fault_s)], []]
    )
    faulty = Rig(hand_core(calibration, faulty_dev), faulty_dev)
    faulty.run(1.6)

    after = faulty.finger(1, fault_s)
    assert after and all(r.command.mode is DriveMode.OFF for r in after)
    assert all(not r.command.motor_on and r.duty == 0.0 for r in after)
    assert all(r.mode is ControlMode.SAFE for r in after)
    events = [e for r in faulty.results for e in r.events]
    assert any(e.startswith("finger 2: channel fault: bend pot out of range") for e in events)
    assert not any(e.startswith(("finger 1: channel", "finger 3: channel")) for e in events)
    faults = [r.channel_faults for r in faulty.results if r.t_s >= fault_s]
    assert all(f[1] and not f[0] and not f[2] for f in faults)

    for i in (0, 2):
        # the same cycles, the same commands, the same replies as without the fault
        assert _trace(faulty.finger(i)) == _trace(healthy.finger(i)), i
        running = [r for r in faulty.finger(i, fault_s) if r.command.mode is not DriveMode.OFF]
        assert len(running) == len(faulty.finger(i, fault_s)) > 900
        changes = {r.last_command_byte for r in faulty.finger(i, fault_s)}
        assert len(changes) > 5  # replies kept arriving and changing
    # finger 2's slot still travels (its last beta): the frame stays whole
    assert all(len(r.report_frame) == 3 for r in faulty.results if r.report_frame)


def test_nan_reading_on_one_finger_is_safe_alone(calibration) -> None:
    device = staggered_hand(tap_scripts(), sensor_hooks=[[_pot_at(math.nan, 0.3)], [], []])
    rig = Rig(hand_core(calibration, device), device)
    rig.run(0.8)
    assert all(r.command.mode is DriveMode.OFF for r in rig.finger(0, 0.3))
    assert all(
        any(r.command.mode is not DriveMode.OFF for r in rig.finger(i, 0.3)) for i in (1, 2)
    )


def test_link_loss_makes_the_whole_hand_safe(calibration) -> None:
    device = staggered_hand(tap_scripts(), stagger_s=0.05)
    core = hand_core(calibration, device)
    rig = Rig(core, device)
    rig.run(0.8)
    assert all(r.command.mode is not DriveMode.OFF for r in rig.results[-1].fingers)
    rig.answer = False  # the display goes silent at 0.8 s
    rig.run(1.0)
    safety = core.config.safety
    late = [r for r in rig.results if r.t_s >= 0.8 + safety.watchdog_s + safety.retract_s + 0.1]
    assert late
    for res in late:
        assert all(r.watchdog for r in res.fingers)
        assert all(r.command.mode is DriveMode.OFF for r in res.fingers)


def test_stop_from_the_display_makes_the_whole_hand_safe(calibration) -> None:
    device = staggered_hand(tap_scripts())
    rig = Rig(hand_core(calibration, device), device)
    rig.run(0.5)
    rig.stop_at_s = 0.5
    rig.run(0.2)
    stopped = [r for r in rig.results if r.peer_stopped]
    assert stopped and stopped[0].t_s < 0.51
    for res in stopped[1:]:
        assert all(r.command.mode is DriveMode.OFF for r in res.fingers)


def test_one_foot_switch_for_the_hand(calibration) -> None:
    """The pedal released at 0.5 s cuts every finger's motor in that same cycle."""
    device = staggered_hand(tap_scripts(), foot_switch=lambda t: t < 0.5)
    rig = Rig(hand_core(calibration, device), device)
    rig.run(0.8)
    before = [r for r in rig.results if 0.3 <= r.t_s < 0.5]
    assert all(any(f.command.motor_on for f in r.fingers) for r in before[-10:])
    after = [r for r in rig.results if r.t_s >= 0.5]
    assert after[0].t_s == pytest.approx(0.5) and not after[0].foot_switch
    for res in after:
        assert all(not f.foot_switch and not f.command.motor_on for f in res.fingers)


def test_hand_reading_gives_every_finger_the_one_pedal_and_kill() -> None:
    r = HandReading(1.0, (1.0, 2.0), (3.0, 4.0), False, True, ("", "encoder stuck"))
    a, b = r.finger(0), r.finger(1)
    assert (a.finger_pot_v, a.drum_pot_v, a.foot_switch_pressed, a.kill) == (1.0, 3.0, False, True)
    assert math.isnan(b.finger_pot_v) and math.isnan(b.drum_pot_v)  # a distrusted channel
    assert r.fault(1) == "encoder stuck" and r.fault(0) == ""


def test_stuck_drum_encoder_is_latched_for_that_finger(calibration) -> None:
    check = ChannelCheck(calibration, stuck_error_deg=20.0, stuck_s=0.5)
    v = calibration.drum.volts_for_deg(40.0)
    fv = calibration.finger.volts(30.0)

    class Last:
        command = ActuatorCommand(DriveMode.POSITION, 0.0, True)
        gamma_deg = 90.0  # driven 50 deg away from where the encoder says it is

    last = Last()
    assert check.fault(0.0, fv, v, last) == ""
    assert check.fault(0.3, fv, v, last) == ""
    # a drum that moves (however little) is not stuck: the timer restarts
    assert check.fault(0.4, fv, v + 1e-3, last) == ""
    assert check.fault(0.8, fv, v + 1e-3, last) == ""
    why = check.fault(0.95, fv, v + 1e-3, last)
    assert why.startswith("drum encoder stuck") and "latched" in why
    assert check.fault(5.0, fv, calibration.drum.volts_for_deg(90.0), None) == why
    # within reach of its target it never trips
    near = ChannelCheck(calibration)
    last.gamma_deg = 45.0
    assert all(near.fault(t / 10, fv, v, last) == "" for t in range(30))


# -- the log -------------------------------------------------------------------------


def test_hand_log_columns_and_readers(calibration, tmp_path) -> None:
    device = staggered_hand(tap_scripts(), sensor_hooks=[[], [], [_pot_at(6.0, 0.4)]])
    rig = Rig(hand_core(calibration, device), device)
    path = tmp_path / "hand.csv"
    log = HandCycleLog(path, 3)
    readings = []
    orig = device.read_hand

    def recording(t):
        readings.append(orig(t))
        return readings[-1]

    device.read_hand = recording  # type: ignore[method-assign]
    rig.run(0.6)
    for reading, res in zip(readings, rig.results, strict=True):
        log.write(reading, res)
    log.close()
    header = path.read_text().splitlines()[0].split(",")
    assert tuple(header) == hand_columns(3)
    assert header[:4] == ["t_s", "foot_switch", "kill", "finger1_finger_pot_v"]
    assert "finger2_beta_deg" in header and "finger1_channel_fault" in header
    rows = finger_rows(path, 2)
    assert len(rows) == len(rig.results)
    assert rows[-1]["channel_fault"] == "1" and rows[-1]["mode"] == "safe"
    assert float(rows[-1]["finger_pot_v"]) == pytest.approx(6.0)  # the raw reading kept
    assert {r["channel_fault"] for r in finger_rows(path, 0)} == {"0"}
    # each finger's report byte is its slot of the frame
    sent = [r for r in finger_rows(path, 1) if r["report_byte"]]
    frames = [res.report_frame for res in rig.results if res.report_frame]
    assert [int(r["report_byte"]) for r in sent] == [f[1] for f in frames]
    # the replay backend reads one finger of it
    replay = ReplayDevice(path, finger=1)
    assert len(replay) == len(rig.results)
    assert replay.read(0.0).finger_pot_v == pytest.approx(readings[0].finger_pot_v[1], abs=1e-5)
    with pytest.raises(ValueError, match="no finger 4"):
        finger_rows(path, 3)
    from demo.summary import read_cycle_log

    trace = read_cycle_log(path, finger=0)
    assert len(trace) == len(rig.results)
    assert trace.beta_deg[-1] == pytest.approx(rig.results[-1].fingers[0].beta_deg, abs=1e-3)


# -- the device contract ---------------------------------------------------------------


def test_a_one_finger_device_is_a_hand_of_one(scripted_device) -> None:
    dev = scripted_device(lambda t: 30.0)
    hand = OneFingerHand(dev)
    assert hand.fingers == 1 and hand.servo_min_v == (dev.servo_min_v,)
    r = hand.read_hand(0.5)
    assert isinstance(r.finger(0), SensorReading) and r.finger(0) == dev.read(0.5)
    cmd = ActuatorCommand(DriveMode.POSITION, 2.0, True)
    hand.write_hand((cmd,))
    assert dev.commands[-1] == cmd
    with pytest.raises(ValueError, match="one command"):
        hand.write_hand((cmd, cmd))


def test_simulated_hand_fingers_are_independent_worlds() -> None:
    scripts = tap_scripts()
    hand = staggered_hand(scripts, stagger_s=0.2)
    assert isinstance(hand, SimulatedHand) and hand.fingers == 3
    r = hand.read_hand(0.15)
    assert r.t_s == pytest.approx(0.15)
    # finger 3 starts 0.4 s later: still at its rest angle
    assert hand.devices[2].world.finger_deg == pytest.approx(SURFACES[2] - 30, abs=0.5)
    assert hand.devices[0].world.finger_deg > SURFACES[0] - 30 + 1
    with pytest.raises(ValueError, match="3 commands"):
        hand.write_hand(())
    d = Delayed(scripts[0], 0.5)
    assert d.intent_deg(0.2) == (scripts[0].intent_deg(0.0)[0], 0.0)
    assert d.intent_deg(0.7) == pytest.approx(scripts[0].intent_deg(0.7 - 0.5))
    with pytest.raises(ValueError, match="1..5"):
        staggered_hand(tap_scripts() * 2)


def test_events_name_the_fingers_they_concern(calibration) -> None:
    device = staggered_hand(tap_scripts())
    core = hand_core(calibration, device)
    res = core.cycle(device.read_hand(0.0))
    fingers = tuple(
        replace(r, events=ev)
        for r, ev in zip(res.fingers, (("a", "b"), ("a",), ("a", "c")), strict=True)
    )
    assert replace(res, fingers=fingers).events == (
        "all fingers: a",
        "finger 1: b",
        "finger 3: c",
    )
    fingers = tuple(
        replace(r, events=ev) for r, ev in zip(res.fingers, (("x",), (), ("x",)), strict=True)
    )
    assert replace(res, fingers=fingers).events == ("fingers 1, 3: x",)


def test_terminal_and_scripted_pedal_act_on_the_whole_hand() -> None:
    from haptic_pc.loop import InputOverrides

    reading = HandReading(1.0, (1.0, 2.0, 3.0), (1.0, 2.0, 3.0))
    ov = InputOverrides(foot_switch_script=[(0.5, False)])
    off = ov.apply(reading)
    assert isinstance(off, HandReading) and not off.foot_switch_pressed
    assert all(not off.finger(i).foot_switch_pressed for i in range(3))
    ov = InputOverrides(kill=True)
    assert all(ov.apply(reading).finger(i).kill for i in range(3))
    assert InputOverrides().apply(reading) is reading


@pytest.mark.parametrize("kind", ["rail", "nan", "low"])
def test_every_sensor_fault_kind_is_a_channel_fault_of_that_finger(calibration, kind) -> None:
    """Issue 26: a NaN pot left ``channel_fault`` at 0 (the core went safe on its own);
    every kind --sensor-fault injects is now the channel's fault, finger 1's alone."""
    from haptic_pc.cli import _pot_fault, _sensor_fault

    from_s, got = _sensor_fault(0, f"0.3:{kind}")
    assert (from_s, got) == (0.3, kind)
    device = staggered_hand(tap_scripts(), sensor_hooks=[[_pot_fault(from_s, kind)], [], []])
    rig = Rig(hand_core(calibration, device), device)
    rig.run(0.6)
    faults = [r.channel_faults for r in rig.results if r.t_s >= from_s]
    assert faults and all(f and f[0] and not f[1] and not f[2] for f in faults), faults[:3]
    assert all(r.command.mode is DriveMode.OFF for r in rig.finger(0, from_s))


@pytest.mark.parametrize("bad", ["0.3:stuk", "x:rail", "nan:rail", "-1", ""])
def test_a_bad_sensor_fault_is_refused(bad) -> None:
    from haptic_pc.cli import _sensor_fault

    with pytest.raises(ValueError, match="--sensor-fault 2"):
        _sensor_fault(1, bad)
