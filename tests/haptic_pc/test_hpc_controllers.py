"""Control laws against the source's equations, table-driven."""

from __future__ import annotations

import math

import pytest

from haptic_pc.controllers import (
    BrakingPulse,
    ControlMode,
    DecaffA,
    DecaffB,
    ExchangeContext,
    FingerState,
    PassivityControlled,
    Traditional,
    make_controller,
)
from protocol import Force, PreContact, Status, StatusCode

EMPTY = Status(StatusCode.ZONE_EMPTY)
OCC = Status(StatusCode.ZONE_OCCUPIED)


def ctx(beta_sent: float, beta_dot: float = 0.0, T: float = 1 / 29, now: float | None = None):
    return ExchangeContext(beta_sent, beta_sent if now is None else now, beta_dot, T)


# -- DECAFF-A: eqs. 3.2-3.6 ----------------------------------------------------------

# (step, message, beta sent with the exchange, beta now, expected mode, gamma, duty)
DECAFF_A_TABLE = [
    # eq. 3.2: alpha > alpha* -> gamma = beta + alpha (the surface at 60)
    ("free, nothing in range", PreContact(50), 5.0, 8.0, ControlMode.FREE, 58.0, 0.0),
    ("free approach", PreContact(40), 20.0, 22.0, ControlMode.FREE, 60.0, 0.0),
    ("free approach, closer", PreContact(31), 29.0, 33.0, ControlMode.FREE, 60.0, 0.0),
    # eq. 3.3: first alpha <= alpha* latches gamma* = beta + alpha
    ("latch", PreContact(30), 30.5, 34.0, ControlMode.HOLD, 60.5, 0.0),
    # eq. 3.4: while alpha <= alpha*, hold gamma* (no re-latch)
    ("hold", PreContact(10), 49.0, 52.0, ControlMode.HOLD, 60.5, 0.0),
    ("hold at 0 %", Force(0), 59.6, 59.8, ControlMode.HOLD, 60.5, 0.0),
    # eq. 3.5: rigid contact keeps position control
    ("rigid contact", Force(100), 61.0, 61.0, ControlMode.HOLD, 60.5, 0.0),
    # eq. 3.6 / 3.8: soft contact -> PWM at F / 100
    ("soft contact", Force(37), 62.0, 62.0, ControlMode.FORCE, 60.5, 0.37),
    # F = 0 deep inside a soft surface (damping cancels the spring): force control at 0
    ("deep, F = 0", Force(0), 75.0, 74.0, ControlMode.FORCE, 60.5, 0.0),
    ("deep, F = 100", Force(100), 74.0, 73.0, ControlMode.HOLD, 60.5, 0.0),
    ("back to hold", PreContact(5), 55.0, 54.0, ControlMode.HOLD, 60.5, 0.0),
    # release: alpha grows past alpha* again
    ("release", PreContact(35), 25.0, 24.0, ControlMode.FREE, 60.0, 0.0),
    ("re-latch", PreContact(30), 31.0, 31.0, ControlMode.HOLD, 61.0, 0.0),
]


def test_decaff_a_follows_eqs_3_2_to_3_6() -> None:
    c = DecaffA(alpha_star_deg=30, alpha_max_deg=50)
    for step, msg, sent, now, mode, gamma, duty in DECAFF_A_TABLE:
        c.on_command(msg, ctx(sent, now=now))
        out = c.output(FingerState(0.0, now))
        assert (out.mode, out.drum_target_deg, out.duty) == pytest.approx((mode, gamma, duty)), step


def test_decaff_a_literal_beta_uses_current_beta() -> None:
    c = DecaffA(use_sent_beta=False)
    c.on_command(PreContact(40), ctx(20.0, now=22.0))
    assert c.output(FingerState(0, 25.0)).drum_target_deg == 65.0  # beta(t) + alpha
    c.on_command(PreContact(30), ctx(30.0, now=33.0))
    assert c.latched_deg == 63.0


def test_decaff_a_before_any_command_leads_by_alpha_max() -> None:
    out = DecaffA().output(FingerState(0, 12.0))
    assert (out.mode, out.drum_target_deg) == (ControlMode.FREE, 62.0)


def test_decaff_a_force_without_latch_latches_at_sent_beta() -> None:
    c = DecaffA()
    c.on_command(Force(100), ctx(70.0))
    assert c.output(FingerState(0, 71.0)).drum_target_deg == 70.0
    assert c.in_contact and not c.outside_surfaces


def test_decaff_a_ignores_zone_and_other_codes() -> None:
    c = DecaffA()
    c.on_command(PreContact(40), ctx(20.0))
    for code in (StatusCode.ZONE_OCCUPIED, StatusCode.KEEPALIVE, StatusCode.HELLO_ACK):
        c.on_command(Status(code), ctx(20.0))
    assert c.output(FingerState(0, 20.0)).mode is ControlMode.FREE


# -- DECAFF-B: eqs. 5.1-5.9 ----------------------------------------------------------

# (message, beta sent, beta', expected mode, gamma, duty), alpha* = 10, alpha_max = 50,
# T = 0.04 s, with the half-sample correction: beta' T / 2 = 2 deg at 100 deg/s.
DECAFF_B_TABLE = [
    (EMPTY, 30.0, 100.0, ControlMode.FREE, 30.0 + 50, 0.0),  # eq. 5.1
    (OCC, 51.0, 100.0, ControlMode.HOLD, 51.0 + 10 - 2.0, 0.0),  # eq. 5.9
    (OCC, 55.0, 100.0, ControlMode.HOLD, 59.0, 0.0),  # no re-latch while occupied
    (Force(0), 59.5, 50.0, ControlMode.HOLD, 59.0, 0.0),  # eq. 5.4
    (Force(100), 60.0, 0.0, ControlMode.HOLD, 59.0, 0.0),  # eq. 5.4
    (Force(42), 60.0, 0.0, ControlMode.FORCE, 59.0, 0.42),  # eq. 5.3
    (Force(0), 70.0, -20.0, ControlMode.FORCE, 59.0, 0.0),  # deep inside: not a hold
    (OCC, 55.0, -50.0, ControlMode.HOLD, 59.0, 0.0),
    (EMPTY, 45.0, -50.0, ControlMode.FREE, 45.0 + 50, 0.0),  # released
    (OCC, 50.0, 0.0, ControlMode.HOLD, 60.0, 0.0),  # re-latch, no velocity
]


def test_decaff_b_follows_eqs_5_1_to_5_9() -> None:
    c = DecaffB(alpha_star_deg=10, alpha_max_deg=50, half_sample_correction=True, zone_rule="fixed")
    for i, (msg, sent, bdot, mode, gamma, duty) in enumerate(DECAFF_B_TABLE):
        c.on_command(msg, ctx(sent, bdot, T=0.04))
        out = c.output(FingerState(0.0, sent, bdot))
        assert (out.mode, out.drum_target_deg, out.duty) == pytest.approx((mode, gamma, duty)), i


def test_decaff_b_without_correction_is_eq_5_2() -> None:
    c = DecaffB(alpha_star_deg=10, half_sample_correction=False, zone_rule="fixed")
    c.on_command(EMPTY, ctx(40.0, 100.0, 0.04))
    c.on_command(OCC, ctx(51.0, 100.0, 0.04))
    assert c.latched_deg == 61.0


def test_decaff_b_accepts_alpha_codes() -> None:
    c = DecaffB(alpha_star_deg=10, half_sample_correction=False, zone_rule="fixed")
    c.on_command(PreContact(25), ctx(35.0))
    assert c.output(FingerState(0, 35.0)).mode is ControlMode.FREE
    c.on_command(PreContact(9), ctx(51.0))
    assert c.latched_deg == 61.0


def _b_worst_case(correction: bool, beta_dot: float, T: float, phases: int = 200) -> tuple:
    """Drum error gamma* - surface over every phase of the zone crossing within a sample.

    The finger moves at a constant ``beta_dot``; exchanges sample it every T;
    the display reports OCCUPIED on the first sample with beta >= s - alpha*.
    """
    surface, a_star = 60.0, 10.0
    errors = []
    for i in range(phases):
        phase = i / phases  # where in the sample period the zone edge is crossed
        c = DecaffB(alpha_star_deg=a_star, half_sample_correction=correction, zone_rule="fixed")
        t_cross = 1.0
        t = t_cross - phase * T - 5 * T
        while True:
            beta = (surface - a_star) + beta_dot * (t - t_cross)
            occupied = beta >= surface - a_star - 1e-12
            c.on_command(OCC if occupied else EMPTY, ctx(beta, beta_dot, T))
            if occupied:
                break
            t += T
        errors.append(c.latched_deg - surface)
    return min(errors), max(errors)


@pytest.mark.parametrize("beta_dot, T", [(500.0, 1 / 29), (200.0, 1 / 11), (974.0, 0.01)])
def test_decaff_b_worst_case_error_is_beta_dot_T_and_halved_by_correction(beta_dot, T) -> None:
    lo, hi = _b_worst_case(False, beta_dot, T)
    bound = beta_dot * T  # eq. 5.5
    assert lo >= -1e-9 and hi <= bound + 1e-9
    assert hi == pytest.approx(bound, rel=0.01)  # the sup is reached (phase -> 1)
    lo_c, hi_c = _b_worst_case(True, beta_dot, T)
    worst_c = max(abs(lo_c), abs(hi_c))
    assert worst_c == pytest.approx(bound / 2, rel=0.01)  # eq. 5.9 halves it
    assert worst_c <= bound / 2 + 1e-9


# -- traditional --------------------------------------------------------------------


TRADITIONAL_TABLE = [
    (PreContact(50), 10.0, ControlMode.FREE, 10.5, 0.0),
    (PreContact(2), 58.0, ControlMode.FREE, 58.5, 0.0),
    (Force(0), 59.5, ControlMode.FREE, 60.0, 0.0),
    (Force(100), 61.0, ControlMode.FORCE, 61.5, 1.0),
    (Force(25), 60.5, ControlMode.FORCE, 61.0, 0.25),
    (PreContact(3), 57.0, ControlMode.FREE, 57.5, 0.0),
    (EMPTY, 40.0, ControlMode.FREE, 40.5, 0.0),
]


def test_traditional_follows_finger_and_applies_force_only_in_contact() -> None:
    c = Traditional(lead_deg=0.5)
    for i, (msg, beta, mode, gamma, duty) in enumerate(TRADITIONAL_TABLE):
        c.on_command(msg, ctx(beta))
        out = c.output(FingerState(0, beta))
        assert (out.mode, out.drum_target_deg, out.duty) == pytest.approx((mode, gamma, duty)), i


@pytest.mark.parametrize("lead", [-0.1, 1.5, math.nan])
def test_traditional_lead_must_be_0_to_1_deg(lead) -> None:
    with pytest.raises(ValueError):
        Traditional(lead_deg=lead)


# -- braking pulse (eq. 2.3) ----------------------------------------------------------


def test_braking_pulse_adds_eq_2_3_pulse_for_one_exchange_period() -> None:
    T = 0.04
    c = BrakingPulse(k_pulse_n_per_m=500.0, k_v_n_s_per_m=10.0, fingertip_length_m=0.08, f_max_n=10)
    c.on_command(PreContact(5), ctx(55.0, T=T))
    c.on_command(Force(10), ctx(60.5, T=T))  # entry: dx = r * radians(5.5)
    dx = 0.08 * math.radians(5.5)
    expected = min(1.0, (500.0 + 10.0 / T) * dx / 10.0)
    out = c.output(FingerState(1.00, 60.5))
    assert out.mode is ControlMode.FORCE and out.duty == pytest.approx(expected)
    assert c.output(FingerState(1.00 + T / 2, 60.5)).duty == pytest.approx(expected)
    assert c.output(FingerState(1.00 + T, 60.5)).duty == pytest.approx(0.10)  # pulse over
    c.on_command(Force(20), ctx(61.0, T=T))  # still in contact: no second pulse
    assert c.output(FingerState(1.1, 61.0)).duty == pytest.approx(0.20)


def test_braking_pulse_small_gain_leaves_display_force() -> None:
    c = BrakingPulse(k_pulse_n_per_m=0.0, k_v_n_s_per_m=0.0)
    c.on_command(PreContact(5), ctx(55.0))
    c.on_command(Force(30), ctx(61.0))
    assert c.output(FingerState(0, 61)).duty == pytest.approx(0.30)


# -- passivity observer / controller -------------------------------------------------


def test_passivity_controller_keeps_port_energy_non_negative() -> None:
    dt, r, fmax = 1e-3, 0.08, 10.0
    c = PassivityControlled(fingertip_length_m=r, f_max_n=fmax)
    c.on_command(PreContact(5), ctx(55.0))
    c.on_command(Force(50), ctx(61.0))
    # pressing in at +20 deg/s for 50 ms stores energy; pulled out at -200 deg/s with
    # the same (delayed) force the plain law would return more than was stored.
    t = 0.0
    for _ in range(50):
        c.output(FingerState(t, 61.0, 20.0))
        t += dt
    stored = c.energy_j
    assert stored == pytest.approx(5.0 * 0.08 * math.radians(20.0) * 0.049, rel=0.05)
    duties = []
    for _ in range(50):
        duties.append(c.output(FingerState(t, 61.0, -200.0)).duty)
        t += dt
        assert c.energy_j >= -1e-12
    assert duties[0] == pytest.approx(0.5)  # still passive at first
    assert duties[-1] == 0.0  # then the force is cut to keep E >= 0
    assert c.dissipated_j > 0


def test_passivity_controller_is_traditional_while_passive() -> None:
    c = PassivityControlled()
    c.on_command(Force(40), ctx(61.0))
    assert c.output(FingerState(0.0, 61.0, 30.0)).duty == pytest.approx(0.4)
    assert c.output(FingerState(0.001, 61.0, 30.0)).duty == pytest.approx(0.4)


def test_make_controller_names() -> None:
    for name in ("decaff-a", "decaff-b", "traditional", "braking-pulse", "passivity"):
        assert make_controller(name).name == name
    with pytest.raises(ValueError, match="choose from"):
        make_controller("pid")


def test_decaff_a_a_force_code_straight_after_free_motion_latches_where_alpha_placed_it() -> None:
    """Issue 26: the wall was latched at the finger's beta when a force code came first
    (64 deg, inside a 60 deg surface); it is placed by the last alpha instead."""
    from haptic_pc.controllers import DecaffA, ExchangeContext
    from protocol import Force, PreContact

    c = DecaffA()
    c.on_surface_class(True)
    c.on_command(PreContact(40), ExchangeContext(20.0, 20.0, 500.0, 0.034, (20.0,)))
    assert c.latched_deg is None  # 40 deg away (alpha* 30): free
    c.on_command(Force(100), ExchangeContext(64.0, 64.0, 500.0, 0.034, (20.0, 64.0)))
    assert c.latched_deg == 60.0 and not c.provisional
    # no alpha at all since the reset: provisional at the finger (the safe start holds it)
    c.reset()
    c.on_command(Force(100), ExchangeContext(64.0, 64.0, 0.0, 0.034, (64.0,)))
    assert c.latched_deg == 64.0 and c.provisional
