"""One finger gets the hand's channel check: a pot beyond its span goes safe, not 180 deg.

Before, a one-finger haptic-pc mapped a broken wire's rail voltage (6 V on a 0..5 V
pot) to 180 deg through the calibration's clamp and went on driving the drum from it;
only a hand checked each channel. Now the loop checks the one finger the same way.
"""

from __future__ import annotations

import sys
import threading

import protocol
from haptic_pc.controllers import ControlMode, make_controller
from haptic_pc.core import CoreConfig, HapticCore
from haptic_pc.loop import RealTimeLoop
from haptic_pc.safety import SafetyConfig
from shared.device import DriveMode
from shared.endpoint import Endpoint
from shared.link import memory_link_pair
from vr_pc.contact_model import ContactModel, Surface

FAULT_S = 0.25


def _run(vr_responder, scripted_device, nominal_cal, beta_of_t):
    a, b = memory_link_pair()
    stop = threading.Event()
    model = ContactModel(Surface(60, 7142, 650))
    th = threading.Thread(target=vr_responder, args=(b, model, stop))
    th.start()
    results = []
    try:
        ep = Endpoint(a, protocol.decode_command)
        ep.initiate_handshake(2.0)
        cfg = CoreConfig(exchange_every=10, safety=SafetyConfig(watchdog_s=2.0))
        core = HapticCore(nominal_cal, make_controller("decaff-a"), config=cfg)
        device = scripted_device(beta_of_t, blocking=False)
        loop = RealTimeLoop(
            core, device, ep, seconds=0.5, report_every_s=0, out=sys.stderr,
            on_cycle=results.append,
        )  # fmt: skip
        loop.run()
    finally:
        stop.set()
        th.join(2)
    return results


def test_a_pot_at_the_rail_makes_one_finger_safe_with_the_motor_off(
    vr_responder, scripted_device, nominal_cal
) -> None:
    # 216 deg on the nominal 0..5 V pot is 6 V: beyond the span by far more than 30 deg
    results = _run(
        vr_responder, scripted_device, nominal_cal, lambda t: 30.0 if t < FAULT_S else 216.0
    )
    before = [r for r in results if r.t_s < FAULT_S - 0.05]
    after = [r for r in results if r.t_s >= FAULT_S]
    assert before and after
    assert any(r.command.motor_on for r in before)  # it was running
    assert all(r.mode is ControlMode.SAFE for r in after)
    assert all(r.command.mode is DriveMode.OFF and not r.command.motor_on for r in after)
    assert all("sensor fault" in r.safe_reason for r in after)
    reports = {r.report_byte for r in after if r.report_byte is not None}
    assert reports == {int(protocol.StatusCode.KEEPALIVE)}  # never a made-up 180
    events = [e for r in results for e in r.events]
    notes = [e for e in events if e.startswith("channel fault: bend pot out of range")]
    assert len(notes) == 1 and "6.000 V" in notes[0]


def test_a_pot_within_its_margin_is_not_a_fault(vr_responder, scripted_device, nominal_cal) -> None:
    # 185 deg (5.14 V) is past the span but within the 30-deg margin: clamped, not a fault
    results = _run(
        vr_responder, scripted_device, nominal_cal, lambda t: 30.0 if t < FAULT_S else 185.0
    )
    events = [e for r in results for e in r.events]
    assert not any(e.startswith("channel fault") for e in events)
    assert not any("sensor fault" in r.safe_reason for r in results)
