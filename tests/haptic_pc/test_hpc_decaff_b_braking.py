"""Issue 10, DECAFF-B at speed: the drum stops on its latch instead of running past it.

Evidence first: a drum held at the surface from the start (perfect knowledge)
stops a 2000 deg/s finger within 2 deg, so what put DECAFF-B 30-60 deg past
the surface was the drum's own momentum (a force-limited servo sent to a latch
tens of degrees away), not the finger's. Angles on the true finger, the bound
computed from the measured step, never a time.
"""

from __future__ import annotations

import math

import pytest

import protocol
from experiments.contact_semantics import bound_point, cruise_surface_deg
from haptic_pc.controllers import (
    DRUM_BRAKE_DEG_S2,
    DecaffA,
    DecaffB,
    DrumTracker,
    braking_reference_deg,
)
from shared.spec import DEVICE
from simulation.params import DrumParams, FingerParams
from vr_pc.contact_model import ContactModel, ContactParams, Surface
from vr_pc.display_peer import DisplayPeer

# -- the pure parts ---------------------------------------------------------------------------


def test_drum_brake_is_the_modelled_drums_force_limit_over_its_mass() -> None:
    d, f = DrumParams(), FingerParams()
    expected = math.degrees(d.force_max_n / d.mass_kg / f.radius_m)
    assert DRUM_BRAKE_DEG_S2 == pytest.approx(expected)


def test_braking_reference_brakes_only_inside_the_stopping_distance() -> None:
    a = 1000.0  # deg/s^2: 100 deg/s stops in 5 deg
    # moving toward a target 4 deg away at 100 deg/s: inside 5 deg, brake (reference = drum)
    assert braking_reference_deg(14.0, 10.0, 100.0, a) == 10.0
    # 6 deg away: still outside the stopping distance, go for the target
    assert braking_reference_deg(16.0, 10.0, 100.0, a) == 16.0
    # moving away from the target: the servo's pull toward it is the braking
    assert braking_reference_deg(14.0, 10.0, -100.0, a) == 14.0
    # the mirror image (approaching from above)
    assert braking_reference_deg(6.0, 10.0, -100.0, a) == 10.0
    # unknown drum position, or no deceleration given: the target, unchanged
    assert braking_reference_deg(14.0, math.nan, 100.0, a) == 14.0
    assert braking_reference_deg(14.0, 10.0, 100.0, 0.0) == 14.0


def test_drum_tracker_differences_and_forgets_an_unknown_position() -> None:
    t = DrumTracker()
    assert t.update(0.000, 10.0) == 0.0
    assert t.update(0.002, 11.0) == pytest.approx(500.0)
    assert t.update(0.003, math.nan) == 0.0
    assert t.update(0.004, 20.0) == 0.0  # a fresh start, no jump from the old sample


@pytest.mark.parametrize("step", [0.0, 1.0, 5.0, 14.0, 20.0, 40.0])
def test_zone_braking_term_only_deepens_where_the_speed_zone_leaves_too_little(step) -> None:
    brake = DRUM_BRAKE_DEG_S2 * 0.01**2  # a T^2 at 100 Hz: 14.3 deg
    betas = (50.0, 50.0 + step)
    plain = protocol.zone_depth_deg(10.0, betas, "speed")
    braking = protocol.zone_depth_deg(10.0, betas, "speed", brake_deg=brake)
    # the entry leaves depth - step ahead; the drum needs step^2 / (a T^2) of it
    assert braking - step >= protocol.braking_gap_deg(step, brake) + 1.0 - 1e-9
    if step <= brake:  # the speed zone's own step + 1 already covers the drum
        assert braking == plain
    else:
        assert braking > plain


def test_display_and_haptic_side_agree_on_the_braking_zone() -> None:
    ctl = DecaffB()  # zone braking is the default: T travels in the handshake
    period = 0.01
    brake = ctl.zone_brake_deg(period)
    assert brake == pytest.approx(DRUM_BRAKE_DEG_S2 * period**2)
    assert DecaffB(zone_braking=False).zone_brake_deg(period) == 0.0
    assert DecaffB(zone_rule="fixed").zone_brake_deg(period) == 0.0
    model = ContactModel(
        Surface(150.0, 7142.0, 246.0),
        ContactParams(coding="decaff-b", zone_brake_deg=brake),
    )
    betas = [20, 44, 68, 92]  # 24 deg per exchange: 2400 deg/s at 100 Hz
    for i, b in enumerate(betas):
        state = model.update(b, i * period)
        expected = protocol.zone_depth_deg(10.0, tuple(betas[max(0, i - 2) : i + 1]), "speed",
                                           brake_deg=brake)  # fmt: skip
        assert state.zone_depth_deg == pytest.approx(expected)
    assert state.command.code is protocol.StatusCode.ZONE_OCCUPIED  # 150 - 92 < depth


def test_the_period_is_announced_in_whole_ms_and_both_sides_use_that_t() -> None:
    ctl = DecaffB()
    # 29 Hz at 1 kHz is 34 cycles: exactly 34 ms; a period between whole ms rounds half up
    assert ctl.announced_period_ms(0.034) == 34 and ctl.announced_period_ms(0.0345) == 35
    assert ctl.zone_brake_deg(0.0345) == DEVICE.zone_brake_deg(35)
    # S below 10.5 Hz: nothing to announce, and no braking term on either side
    assert ctl.announced_period_ms(0.2) is None and ctl.zone_brake_deg(0.2) == 0.0
    for law in (DecaffB(zone_braking=False), DecaffB(zone_rule="fixed"), DecaffA()):
        assert law.announced_period_ms(0.01) is None  # their handshake is unchanged
    # through the wire: the display's connection and its contact model get the same term
    h = protocol.HapticConnection(coding="decaff-b", exchange_period_ms=34)
    peer = DisplayPeer(ContactModel(Surface(150.0, 7142.0, 246.0), ContactParams()))
    for b in h.hello(0.0):
        peer(b, 0.0)
    assert peer.connection.peer_period_ms == 34
    assert peer.model.params.zone_brake_deg == ctl.zone_brake_deg(0.034)
    assert peer.model.params.coding == "decaff-b"


def test_zone_brake_is_validated() -> None:
    with pytest.raises(ValueError, match="zone braking term"):
        ContactParams(zone_brake_deg=-1.0)
    with pytest.raises(ValueError, match="drum_brake_deg_s2"):
        DecaffB(drum_brake_deg_s2=math.inf)


# -- in lockstep ------------------------------------------------------------------------------


def test_the_hardware_stops_a_2000_deg_s_finger_when_the_drum_is_already_there() -> None:
    r = bound_point("oracle", 2000.0, 100.0)
    assert abs(r["error_deg"]) <= 2.0
    assert r["step_deg"] > 20.0  # the finger did arrive at about 2000 deg/s


@pytest.mark.parametrize("speed, hz", [(2000.0, 100.0), (2000.0, 29.0)])
def test_braking_reference_keeps_the_drum_from_running_past_its_latch(speed, hz) -> None:
    shaped = bound_point("decaff-b", speed, hz)
    unshaped = bound_point("decaff-b-unshaped", speed, hz)
    assert unshaped["error_deg"] > unshaped["bound_deg"]  # the defect, as it was
    assert shaped["error_deg"] < unshaped["error_deg"] / 2  # at least halved


@pytest.mark.parametrize(
    "speed, hz, approach",
    [(2000.0, 100.0, "rest"), (1500.0, 100.0, "rest"), (1000.0, 29.0, "rest"),
     (2000.0, 100.0, "cruise"), (800.0, 17.0, "cruise")],
)  # fmt: skip
def test_decaff_b_stops_within_what_its_code_says_plus_the_hardwares_own_limit(
    speed, hz, approach
) -> None:
    """The achieved bound: half the interval the zone entry leaves for the surface, the
    betas' last degree, and what a drum already at the surface allows (its impact)."""
    r = bound_point("decaff-b", speed, hz, approach)
    hardware = bound_point("oracle", speed, hz, approach)
    limit = r["entry_half_width_deg"] + 1.0 + max(0.0, hardware["error_deg"])
    assert abs(r["error_deg"]) <= limit, (r, hardware)
    if approach == "cruise":  # at constant speed the interval is the step: the bound
        assert abs(r["error_deg"]) <= r["bound_deg"], r


@pytest.mark.parametrize("speed", [1500.0, 2000.0])
def test_zone_braking_meets_the_bound_at_constant_speed_where_the_drum_needs_it(speed) -> None:
    assert cruise_surface_deg(speed, 100.0) <= 175.0  # the finger's range holds the approach
    plain = bound_point("decaff-b-plain", speed, 100.0, "cruise")
    braking = bound_point("decaff-b", speed, 100.0, "cruise")
    assert plain["error_deg"] > plain["bound_deg"]  # the zone warned the drum too late
    assert abs(braking["error_deg"]) <= braking["bound_deg"], braking
