"""Unit tests of the contact law's pure parts: zone rule, announcements, switching law."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

import protocol
from haptic_pc.controllers import ControlMode, DecaffA, DecaffB, ExchangeContext, FingerState
from protocol import Force, PreContact, Status, StatusCode
from vr_pc.contact_model import ContactModel, ContactParams, Surface
from vr_pc.display_peer import DisplayPeer

OCC = Status(StatusCode.ZONE_OCCUPIED)
EMPTY = Status(StatusCode.ZONE_EMPTY)


def ctx(sent, betas=(), bdot=0.0, T=1 / 29):
    return ExchangeContext(sent, sent, bdot, T, tuple(betas) or (sent,))


# -- the zone rule ---------------------------------------------------------------------


def test_zone_depth_fixed_and_speed() -> None:
    assert protocol.zone_depth_deg(10, (40, 47), "fixed") == 10
    assert protocol.zone_depth_deg(10, (40,), "speed") == 10  # never seen moving
    assert protocol.zone_depth_deg(10, (40, 43), "speed") == 10  # slow: alpha_star
    assert protocol.zone_depth_deg(10, (40, 60), "speed") == 2 * 20 + 1
    assert protocol.zone_depth_deg(10, (60, 40), "speed") == 10  # extension never deepens it
    with pytest.raises(ValueError, match="zone rule"):
        protocol.zone_depth_deg(10, (40,), "wide")


def test_fixed_zone_latch_is_eq_5_9_in_whole_degrees() -> None:
    # empty at 44 (s - 44 > 10), occupied at 51: s in (54, 61]; middle 57.5 = 51 + 10 - 7/2
    assert protocol.zone_entry_latch_deg(10, (44, 51), "fixed") == pytest.approx(57.5)


@given(
    speed=st.floats(20.0, 2000.0),
    period=st.sampled_from([1 / 11, 1 / 29, 1 / 100]),
    phase=st.floats(0.0, 1.0),
    surface=st.floats(90.0, 170.0),
)
def test_speed_zone_entry_brackets_the_surface_within_half_a_step_plus_one(
    speed, period, phase, surface
) -> None:
    """At constant speed (seen for two steps), whichever the phase: the latch is bounded."""
    model = ContactModel(Surface(surface, 7142.0, 0.0), ContactParams(coding="decaff-b"))
    sent: list[float] = []
    t = -phase * period
    while True:
        beta = round(max(0.0, 10.0 + speed * t))
        if beta > 180:
            return  # crossed everything within a step: nothing to latch
        sent.append(float(beta))
        code = model.update(int(beta), t + 1.0).command
        if code != EMPTY:
            break
        t += period
    if code != OCC or len(sent) < 3 or abs(sent[-1] - 2 * sent[-2] + sent[-3]) > 1:
        return  # a force code first (crossed in one step), or entered before a step was seen
    latch = protocol.zone_entry_latch_deg(10.0, tuple(sent[-3:]), "speed")
    step = sent[-1] - sent[-2] if len(sent) >= 2 else 0.0
    assert abs(latch - surface) <= max(step / 2, 1.0) + 1.0


# -- announcements ---------------------------------------------------------------------------


def test_class_announced_first_on_change_and_every_period() -> None:
    model = ContactModel(Surface(60, 7142.0, 0), ContactParams(announce_period_s=1.0))
    rigid, soft = int(StatusCode.SURFACE_RIGID), int(StatusCode.SURFACE_SOFT)
    display = DisplayPeer(model)
    assert display(30, 0.0) == (30, rigid)
    assert display(31, 0.5) == (29,)
    assert display(31, 1.0) == (29, rigid)  # healed every second
    model.surface = Surface(60, 71.42, 0)
    assert display(31, 1.1) == (29, soft)  # changed: at once
    assert display(int(StatusCode.STOP), 1.15) == ()
    assert display(31, 1.2) == (29, soft)  # after a STOP: again
    assert display(int(StatusCode.KEEPALIVE), 1.3) == ()


def test_announcements_are_commands_not_replies() -> None:
    # the surface class, and (issue 24) the local coding's K and B announcements
    local = {c for c in StatusCode if protocol.is_impedance_code(c)}
    assert protocol.ANNOUNCEMENTS == {StatusCode.SURFACE_RIGID, StatusCode.SURFACE_SOFT} | local
    for code in protocol.ANNOUNCEMENTS:
        assert protocol.decode_command(int(code)) == Status(code)
        assert 152 <= code <= 163  # 152..153 the class, 154..163 the local coding


# -- the switching law ---------------------------------------------------------------------


def latched_a(surface_class: str | None) -> DecaffA:
    c = DecaffA()
    if surface_class is not None:
        c.on_surface_class(surface_class == "rigid")
    c.on_command(PreContact(20), ctx(40.0))  # gamma* = 60
    c.on_command(PreContact(2), ctx(58.0))
    return c


@pytest.mark.parametrize("f", [0, 1, 42, 99, 100])
def test_rigid_holds_whatever_the_force_code(f) -> None:
    c = latched_a("rigid")
    c.on_command(Force(f), ctx(60.0))
    out = c.output(FingerState(0.0, 60.4, 0.0, 60.4))
    assert (out.mode, out.drum_target_deg, out.duty) == (ControlMode.HOLD, 60.0, 0.0)


def test_soft_yields_at_zero_and_follows_the_force() -> None:
    c = latched_a("soft")
    c.on_command(Force(0), ctx(59.0))  # the last degree: the drum goes limp
    assert c.output(FingerState(0.0, 59.5, 10.0, 60.0)).mode is ControlMode.FORCE
    c.on_command(Force(7), ctx(63.0))
    out = c.output(FingerState(0.0, 63.0, 0.0, 63.0))
    assert (out.mode, out.duty) == (ControlMode.FORCE, pytest.approx(0.07))


def test_soft_drum_is_a_stop_at_the_latch_with_hysteresis() -> None:
    c = latched_a("soft")
    c.on_command(Force(30), ctx(62.0))
    assert c.output(FingerState(0.0, 60.0, -50.0, 59.7)).mode is ControlMode.FORCE  # within tol
    assert c.output(FingerState(0.0, 59.0, -50.0, 59.4)).mode is ControlMode.HOLD  # beyond: stop
    assert c.output(FingerState(0.0, 59.5, 0.0, 59.8)).mode is ControlMode.HOLD  # still engaged
    assert c.output(FingerState(0.0, 59.9, 0.0, 59.95)).mode is ControlMode.FORCE  # back: released
    c.output(FingerState(0.0, 59.0, -50.0, 59.4))
    c.on_command(Force(0), ctx(60.0))
    assert c.output(FingerState(0.0, 59.6, 0.0, 59.6)).mode is ControlMode.FORCE  # 0 %: released


def test_unknown_class_keeps_the_source_law() -> None:
    c = latched_a(None)
    c.on_command(Force(0), ctx(60.0))
    assert c.output(FingerState(0.0, 60.0, 0.0, 60.0)).mode is ControlMode.HOLD  # eq. 3.4
    c.on_command(Force(42), ctx(60.0))
    out = c.output(FingerState(0.0, 60.0, 0.0, 60.0))
    assert (out.mode, out.duty) == (ControlMode.FORCE, pytest.approx(0.42))  # eq. 3.6


def test_decaff_a_keeps_its_latch_until_alpha_passes_alpha_star() -> None:
    """A moved surface (or a reply paired with a newer beta) does not move gamma*."""
    c = latched_a("rigid")
    c.on_command(Force(100), ctx(60.0))
    c.on_command(PreContact(10), ctx(45.0))  # the display now says 55
    assert c.latched_deg == 60.0  # eq. 3.4
    c.on_command(PreContact(31), ctx(24.0))  # withdrawn past alpha*: released
    c.on_command(PreContact(30), ctx(25.0))
    assert c.latched_deg == 55.0  # the moved surface, latched on the next approach


def test_decaff_b_speed_zone_latch_and_free_lead() -> None:
    c = DecaffB()
    c.on_surface_class(True)
    c.on_command(EMPTY, ctx(30.0, (10.0, 20.0, 30.0)))
    out = c.output(FingerState(0.0, 31.0, 300.0))
    assert out.mode is ControlMode.FREE and out.drum_target_deg == 31.0 + 21.0  # zone edge
    c.on_command(OCC, ctx(40.0, (20.0, 30.0, 40.0)))
    # s in (30 + 21, 40 + 21]: the middle
    assert c.latched_deg == pytest.approx((51.0 + 61.0) / 2)
    c.on_command(Force(50), ctx(56.0))
    assert c.output(FingerState(0.0, 56.0, 0.0, 56.0)).mode is ControlMode.HOLD  # rigid


def test_decaff_b_soft_relatches_at_the_first_force_code_and_passes_a_short_latch() -> None:
    c = DecaffB()
    c.on_surface_class(False)
    c.on_command(EMPTY, ctx(30.0, (30.0,)))
    c.on_command(OCC, ctx(31.0, (30.0, 31.0)))  # latch 30 + 10 - 1/2 ... = 40.5 (short)
    assert c.latched_deg < 45.0
    # the finger reaches the short latch with zone codes still coming: let through at 0 %
    out = c.output(FingerState(0.0, c.latched_deg, 20.0, c.latched_deg))
    assert (out.mode, out.duty) == (ControlMode.FORCE, 0.0)
    c.on_command(Force(0), ctx(44.0))
    assert c.latched_deg == 44.0  # the real surface, within the last degree
    assert math.isfinite(c.output(FingerState(0.0, 44.0, 0.0, 44.0)).drum_target_deg)
