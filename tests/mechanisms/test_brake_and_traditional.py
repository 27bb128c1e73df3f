"""The brake rule (engage only under the pre-contact freeze with the carrier
settled; release on motion away or a new pre-contact) and the traditional
per-joint baseline (force only after penetration), alone and closed on the
simulated prismatic joint."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from haptic_pc.bilateral import (
    BilateralConfig,
    BilateralDecaffA,
    BilateralDecaffB,
    TraditionalConfig,
    TraditionalJoint,
)
from simulation.mechanisms import BilateralJoint, prismatic_params
from tests.rounding import joint_energy_bound, perturbed_steps

D, SPAN = 0.005, 0.04
EPS = 1e-5
CFG = BilateralConfig(D, SPAN - D, 0.01, 0.05, 0.005, EPS, exchange_period_s=1e-3)


def latched_and_settled() -> BilateralDecaffA:
    """A DECAFF-A joint latched on a surface 30 mm up, its carrier settled."""
    law = BilateralDecaffA(CFG)
    law.step(0.0, 0.0, 0.03, math.inf)
    law.step(0.021, 0.0, 0.009, math.inf)  # latch: G* = 0.03 - upper_face
    g = 0.03 - CFG.upper_face
    law.step(0.022, g, 0.008, math.inf)
    cmd = law.step(0.023, g, 0.007, math.inf)
    assert cmd.brake
    return law


def test_engages_only_after_the_freeze_and_the_settling() -> None:
    law = BilateralDecaffA(CFG)
    assert not law.step(0.0, 0.0, 0.03, math.inf).brake  # free
    cmd = law.step(0.021, 0.0, 0.009, math.inf)
    assert cmd.latched and not cmd.brake  # frozen this cycle: the target just changed
    g = cmd.target
    assert not law.step(0.022, g - 0.003, 0.008, math.inf).brake  # carrier still moving
    assert not law.step(0.022, g, 0.008, math.inf).brake  # moved 3 mm this cycle
    assert law.step(0.023, g, 0.007, math.inf).brake  # settled: engaged


def test_holds_while_pressed_and_through_a_micrometre_bounce() -> None:
    law = latched_and_settled()
    g = law.latch
    for x in (0.025, 0.0251, 0.025095, 0.0251, 0.025098):  # pressing, bouncing by um
        cmd = law.step(x, g, 0.005, math.inf, 100.0)
        assert cmd.brake and cmd.target == g


def test_releases_on_motion_away() -> None:
    law = latched_and_settled()
    g = law.latch
    cmd = law.step(0.0225, g, 0.0075, math.inf)  # backing off 0.5 mm in a cycle
    assert cmd.latched and not cmd.brake  # still frozen, but the brake is open
    # on the face, a bounce of 50 um back is not leaving it
    law = latched_and_settled()
    face = law.latch + CFG.upper_face
    assert law.step(face + 0.0001, law.latch, 0.0, math.inf, 100.0).brake
    assert law.step(face + 0.00005, law.latch, 0.0, math.inf, 100.0).brake


def test_releases_on_a_new_precontact() -> None:
    law = latched_and_settled()
    g = law.latch
    # an object 3 mm below, nearer than stop B: a new latch on the other side
    cmd = law.step(0.02299, g, 0.0071, 0.003)
    assert cmd.latched and cmd.target != g and not cmd.brake
    # and the distance growing past alpha_star releases the freeze itself
    law = latched_and_settled()
    cmd = law.step(0.0179, law.latch, 0.0121, math.inf)
    assert not cmd.latched and not cmd.brake


def test_open_in_soft_contact() -> None:
    law = latched_and_settled()
    cmd = law.step(0.024, law.latch, 0.0, math.inf, 40.0)
    assert cmd.mode == "force" and not cmd.brake


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(-0.002, 0.002),  # link step per cycle (m)
            st.floats(-0.0001, 0.0001),  # carrier step
            st.floats(0.0, 0.04),  # distance up
            st.sampled_from([0.0, 0.0, 100.0, 50.0]),  # force_pct
        ),
        min_size=2,
        max_size=60,
    ),
    st.sampled_from(["A", "B"]),
)
def test_never_engaged_while_moving_or_unfrozen(steps, kind) -> None:
    law = BilateralDecaffA(CFG) if kind == "A" else BilateralDecaffB(CFG)
    x = carrier = 0.0
    prev = None
    for dx, dc, dist, f in steps:
        x_prev, c_prev = x, carrier
        x, carrier = x + dx, carrier + dc
        if kind == "A":
            cmd = law.step(x, carrier, dist, math.inf, f)
        else:
            cmd = law.step(x, carrier, dist < CFG.alpha_star, False, f)
        if cmd.brake:
            assert cmd.latched and cmd.mode == "position"
            assert prev is not None and cmd.target == prev.target
            assert abs(carrier - c_prev) < EPS
            face = law.latch + (CFG.upper_face if law.latch_dir > 0 else CFG.lower_face)
            assert (x - x_prev) * law.latch_dir >= -EPS or law.latch_dir * (face - x) <= EPS
        prev = cmd


# ------------------------------------------------------------ closed loop
def hand_path(t: float, wall: float, press_n: float, k_hand: float) -> tuple[float, float]:
    """Up to 1 mm past the wall at 0.1 m/s, rest there 0.3 s (the carrier
    settles, the brake may close), then press to ``press_n`` over 0.5 s."""
    touch = (wall + 0.001) / 0.1
    goal = wall + press_n / k_hand
    if t < touch:
        return 0.1 * t, 0.1
    if t < touch + 0.3:
        return wall + 0.001, 0.0
    if t < touch + 0.8:
        rate = (goal - wall - 0.001) / 0.5
        return wall + 0.001 + rate * (t - touch - 0.3), rate
    return goal, 0.0


def closed_loop(press_n: float, brake: bool) -> tuple[BilateralJoint, float, int]:
    """DECAFF-A on the prismatic joint, a rigid wall 30 mm up, the hand as in
    :func:`hand_path`; distances every 1 ms. Returns the joint, the link's
    final penetration past the wall and the cycles with the brake on."""
    wall = 0.03
    joint = BilateralJoint(prismatic_params(D, SPAN), x_link=0.0)
    law = BilateralDecaffA(CFG)
    braked = 0
    for k in range(1800):
        joint.set_hand(*hand_path(k * 1e-3, wall, press_n, joint.params.hand_stiffness))
        x = joint.x_link
        cmd = law.step(x, joint.x_carrier, max(0.0, wall - x), math.inf, 100.0 * (x >= wall))
        joint.set_target(cmd.target)
        joint.set_brake(brake and cmd.brake)
        braked += joint.braked
        joint.advance((k + 1) * 1e-3)
    return joint, joint.x_link - wall, braked


def test_the_brake_holds_a_press_the_motor_cannot() -> None:
    """30 N past the wall: the 10 N servo yields by centimetres; braked, the
    stop gives only the contact's and the brake's springs (0.45 mm)."""
    free, pen_free, _ = closed_loop(30.0, brake=False)
    held, pen_held, braked = closed_loop(30.0, brake=True)
    assert pen_free > 0.02
    assert pen_held < 30.0 / 1e5 + 30.0 / 2e5 + 1e-4
    assert braked > 1000 and held.brake_slips == 0 and held.braked
    for j in (free, held):
        assert abs(j.energy_injected) < joint_energy_bound(j, 1e-12)


def test_traditional_pushes_only_after_penetration() -> None:
    law = TraditionalJoint(TraditionalConfig(stiffness=2000.0, damping=5.0, force_max=10.0))
    assert law.step(-0.001, math.inf).force == 0.0  # 1 mm short of the wall
    assert law.step(0.0, math.inf).force == 0.0  # touching
    cmd = law.step(0.001, math.inf)  # 1 mm in, 1 m/s: 2 N + 5 N, pushing down
    assert cmd.force == pytest.approx(-(2000.0 * 0.001 + 5.0 * 1.0))
    cmd = law.step(0.0009, math.inf)  # leaving fast: the damper would pull, it does not
    assert cmd.force == pytest.approx(-max(0.0, 2000.0 * 0.0009 - 5.0 * 0.1))
    assert law.step(0.02, math.inf).saturated  # 40 N + ... capped at 10 N
    assert law.step(math.nan, math.inf).force == pytest.approx(-10.0)  # NaN: previous depth
    assert law.step(math.inf, 0.001).force > 0.0  # the lower side pushes up
    with pytest.raises(ValueError, match="force_max"):
        TraditionalConfig(1.0, 1.0, 0.0)


def test_traditional_on_the_joint_penetrates_and_decaff_does_not() -> None:
    """The same wall and press (5 N): traditional (sampled at 1 kHz) rests
    about F / K past it; DECAFF-A's stop holds it at under 0.2 mm."""
    wall = 0.03
    k_wall = 2000.0
    joint = BilateralJoint(prismatic_params(D, SPAN), x_link=0.0)
    law = TraditionalJoint(TraditionalConfig(k_wall, 5.0, 10.0))
    for k in range(1800):
        joint.set_hand(*hand_path(k * 1e-3, wall, 5.0, joint.params.hand_stiffness))
        joint.set_target(joint.x_link - 0.5 * (D + SPAN - D))  # stops parked around the link
        joint.set_link_force(law.step(joint.x_link - wall, math.inf).force)
        joint.advance((k + 1) * 1e-3)
    pen_trad = joint.x_link - wall
    assert joint.contacts_lower == joint.contacts_upper == 0  # only the motor acted
    assert pen_trad == pytest.approx(5.0 / (k_wall + 100.0), rel=0.05)
    _, pen_decaff, _ = closed_loop(5.0, brake=False)
    assert pen_trad > 3 * pen_decaff


@pytest.mark.parametrize("brake", [False, True], ids=["free", "braked"])
def test_the_energy_bounds_catch_a_step_matrix_off_by_1e_9(brake: bool) -> None:
    """The 30 N press's energy bounds above, with every step matrix scaled by
    1 + 1e-9: each fails by orders of magnitude (measured: clean 0.028 / 8e-4
    of the bound, free / braked; perturbed 4,500 / 1,800 times it)."""
    with perturbed_steps(1e-9):
        joint = closed_loop(30.0, brake=brake)[0]
    assert abs(joint.energy_injected) > 10.0 * joint_energy_bound(joint, 1e-12)
