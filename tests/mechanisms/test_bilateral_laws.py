"""Bilateral DECAFF-A / -B per joint (eqs. 5.10-5.13) and the brake rule:
the laws alone, then closed on the simulated prismatic joint."""

from __future__ import annotations

import dataclasses
import math

import pytest

from haptic_pc.bilateral import BilateralConfig, BilateralDecaffA, BilateralDecaffB
from simulation.mechanisms import BilateralJoint, prismatic_params
from tests.rounding import joint_energy_bound, perturbed_steps

D, SPAN = 0.005, 0.04  # the source's d and D_x (m)
CFG = BilateralConfig(
    lower_face=D,
    upper_face=SPAN - D,
    alpha_star=0.01,
    alpha_max=0.05,
    trailing_margin=0.005,
    brake_epsilon=1e-5,
    exchange_period_s=1 / 29,
)


def test_direction_choice_puts_the_stop_ahead_eqs_5_10_5_11() -> None:
    law = BilateralDecaffA(CFG)
    law.step(0.0, 0.0, 0.02, 0.02)
    up = law.step(0.001, 0.0, 0.02, 0.02)  # moving up: stop A, G = x + a_A + d - D_x
    assert up.direction == 1 and up.target == pytest.approx(0.001 + 0.02 + D - SPAN)
    down = law.step(0.0005, 0.0, 0.02, 0.018)  # moving down: stop B, G = x - a_B - d
    assert down.direction == -1 and down.target == pytest.approx(0.0005 - 0.018 - D)
    still = law.step(0.0005, 0.0, 0.02, 0.018)  # still: the last direction holds
    assert still.direction == -1


def test_lead_is_capped_by_the_free_travel_between_the_stops() -> None:
    """alpha_max 50 mm cannot fit between stops 30 mm apart: the lead stops at
    30 - 5 mm, and the trailing stop stays 5 mm behind the link."""
    law = BilateralDecaffA(CFG)
    law.step(0.0, 0.0, math.inf, math.inf)
    cmd = law.step(0.001, 0.0, math.inf, math.inf)
    assert CFG.lead_cap == pytest.approx(0.025)
    trailing_face = cmd.target + CFG.lower_face
    assert 0.001 - trailing_face == pytest.approx(CFG.trailing_margin)


def test_latch_holds_through_a_reversal_until_the_distance_grows() -> None:
    law = BilateralDecaffA(CFG)
    law.step(0.0, 0.0, 0.03, 1.0)
    law.step(0.001, 0.0, 0.029, 1.0)
    cmd = law.step(0.022, 0.0, 0.008, 1.0)  # alpha <= alpha_star: latch at the surface
    surface_g = 0.03 - CFG.upper_face
    assert cmd.latched and cmd.target == pytest.approx(surface_g)
    cmd = law.step(0.025, 0.0, 0.005, 1.0)
    assert cmd.target == pytest.approx(surface_g)  # frozen while the link moves
    cmd = law.step(0.024, 0.0, 0.006, 1.0)  # backing away: still latched
    assert cmd.latched and cmd.target == pytest.approx(surface_g)
    cmd = law.step(0.018, 0.0, 0.012, 1.0)  # 12 mm > alpha_star from the surface: released
    assert not cmd.latched and cmd.direction == -1
    law.step(0.02, 0.0, 0.01, 1.0)  # latched again, moving up
    # backing away with the upper surface still near (9.5 mm), but an object
    # 3 mm below, nearer than stop B (19 mm below): stop B goes to meet it
    cmd = law.step(0.019, 0.0, 0.0095, 0.003)
    assert cmd.latched and cmd.direction == -1
    assert cmd.target == pytest.approx(0.019 - 0.003 - CFG.lower_face)


def test_nan_distance_is_ignored_and_bad_positions_raise() -> None:
    law = BilateralDecaffA(CFG)
    law.step(0.0, 0.0, 0.02, 0.02)
    a = law.step(0.001, 0.0, 0.02, 0.02)
    b = law.step(0.002, 0.0, math.nan, math.nan)
    assert b.target == pytest.approx(a.target + 0.001)  # the previous distance kept
    with pytest.raises(ValueError, match="must be finite"):
        law.step(math.nan, 0.0, 0.02, 0.02)


def test_brake_only_when_latched_settled_and_not_in_force_control() -> None:
    law = BilateralDecaffA(CFG)
    law.step(0.0, 0.0, 0.02, 1.0)
    assert not law.step(0.001, 0.0, 0.019, 1.0).brake  # free: no brake
    cmd = law.step(0.012, -0.010, 0.008, 1.0)  # latched, carrier still moving
    assert cmd.latched and not cmd.brake
    cmd = law.step(0.013, -0.0149, 0.007, 1.0)
    assert not cmd.brake  # moved 4.9 mm in a cycle
    cmd = law.step(0.014, -0.014905, 0.006, 1.0)
    assert cmd.brake  # moved 5 um < epsilon 10 um
    cmd = law.step(0.015, -0.014905, 0.0, 1.0, 40.0)  # soft contact: force control, no brake
    assert cmd.mode == "force" and cmd.duty == pytest.approx(0.4) and not cmd.brake
    assert cmd.force_sign == -1  # pushes against the upward motion
    cmd = law.step(0.015, -0.014905, 0.0, 1.0, 100.0)  # rigid: hold, brake again
    assert cmd.mode == "position" and cmd.brake


def test_decaff_b_half_sample_correction_mirrored() -> None:
    """On zone entry the latch is alpha_star - |v| T / 2 ahead, either way."""
    t = CFG.exchange_period_s
    for sign in (1, -1):
        law = BilateralDecaffB(CFG)
        law.step(0.0, 0.0, False, False, dt_s=1e-3)
        v = 0.2 * sign  # m/s
        x = v * 1e-3
        cmd = law.step(x, 0.0, sign > 0, sign < 0, dt_s=1e-3)
        lead = CFG.alpha_star - abs(v) * t / 2
        want = x + lead - CFG.upper_face if sign > 0 else x - lead - CFG.lower_face
        assert cmd.latched and cmd.target == pytest.approx(want)


def test_bad_config_is_refused() -> None:
    with pytest.raises(ValueError, match="alpha_star < alpha_max"):
        BilateralConfig(D, SPAN - D, 0.05, 0.01, 0.005, 1e-5)
    with pytest.raises(ValueError, match="trailing_margin"):
        BilateralConfig(D, SPAN - D, 0.01, 0.05, 0.025, 1e-5)


def walls_run(law_cls):
    """The closed loop of the test below: the joint, the peak penetrations at the
    upper and lower wall, the rests at each, and the cycles in contact on the
    wrong side."""
    x_lo, x_hi = -0.03, 0.03
    cfg = dataclasses.replace(CFG, exchange_period_s=1e-3)
    joint = BilateralJoint(prismatic_params(D, SPAN), x_link=0.0)
    law = law_cls(cfg)
    rate = 1000.0
    peak_hi = peak_lo = -1.0
    wrong_side = 0
    rest: dict[str, list[float]] = {"hi": [], "lo": []}
    for k in range(int(2.0 * rate)):
        t = k / rate
        # up to +40 mm by 0.5 s, hold, down to -40 mm by 1.5 s, hold
        if t < 0.5:
            xh = 0.04 * t / 0.5
        elif t < 0.8:
            xh = 0.04
        elif t < 1.5:
            xh = 0.04 - 0.08 * (t - 0.8) / 0.7
        else:
            xh = -0.04
        x = joint.x_link
        rigid = 100.0 if (x >= x_hi or x <= x_lo) else 0.0
        if law_cls is BilateralDecaffA:
            cmd = law.step(x, joint.x_carrier, max(0.0, x_hi - x), max(0.0, x - x_lo), rigid)
        else:
            cmd = law.step(
                x, joint.x_carrier, x_hi - x <= cfg.alpha_star, x - x_lo <= cfg.alpha_star, rigid
            )
        joint.set_target(cmd.target)
        joint.set_hand(xh, 0.0)
        joint.advance((k + 1) / rate)
        peak_hi = max(peak_hi, joint.x_link - x_hi)
        peak_lo = max(peak_lo, x_lo - joint.x_link)
        if 0.7 <= t < 0.8:
            rest["hi"].append(joint.x_link - x_hi)
        if 1.9 <= t:
            rest["lo"].append(x_lo - joint.x_link)
        if (joint.contact > 0 and joint.x_link < 0.0) or (joint.contact < 0 and joint.x_link > 0.0):
            wrong_side += 1
    return joint, peak_hi, peak_lo, rest, wrong_side


@pytest.mark.parametrize("law_cls", [BilateralDecaffA, BilateralDecaffB], ids=["A", "B"])
def test_closed_loop_on_the_prismatic_joint_stops_at_both_walls(law_cls) -> None:
    """Rigid walls 30 mm either side, distances (or zone flags) every 1 ms
    cycle; the hand presses 10 mm past the upper wall, then 10 mm past the
    lower one. The stop ahead meets the link at each wall: peak penetration
    and rest error under 1 mm, no limit cycle at rest, the trailing stop
    never touches, no energy added by the integrator."""
    joint, peak_hi, peak_lo, rest, wrong_side = walls_run(law_cls)
    assert joint.contacts_upper >= 1 and joint.contacts_lower >= 1
    assert peak_hi < 1e-3 and peak_lo < 1e-3
    for side in ("hi", "lo"):
        assert max(abs(v) for v in rest[side]) < 1e-3
        assert max(rest[side]) - min(rest[side]) < 1e-5  # at rest: no limit cycle
    assert wrong_side == 0
    assert abs(joint.energy_injected) < joint_energy_bound(joint, 1e-12)


def test_the_energy_bound_catches_a_step_matrix_off_by_1e_9() -> None:
    """The closed loop's energy bound above, with every step matrix scaled by
    1 + 1e-9: it fails by orders of magnitude (measured: the clean run sits at
    7e-4 of its bound, the perturbed one at 7,500 times it)."""
    with perturbed_steps(1e-9):
        joint = walls_run(BilateralDecaffA)[0]
    assert abs(joint.energy_injected) > 10.0 * joint_energy_bound(joint, 1e-12)
