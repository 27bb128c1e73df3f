"""Bilateral prismatic and revolute joints: the stop chosen by the sign of
the velocity (eqs. 5.10-5.13), exact stepping (refinement), no energy added
by the integrator, finite under abuse."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from simulation.mechanisms import BilateralJoint, JointParams, prismatic_params, revolute_params
from tests.rounding import energy_bound, joint_energy_bound, perturbed_steps

PRISMATIC = prismatic_params()
REVOLUTE = revolute_params()


def drive(joint: BilateralJoint, intent, seconds: float, rate_hz: float = 1000.0) -> list[float]:
    """Hold the hand's intent ``intent(t) -> (x, v)`` per operator tick;
    return the stored energy after each tick."""
    energies = []
    n = round(seconds * rate_hz)
    for k in range(n):
        joint.set_hand(*intent(k / rate_hz))
        joint.advance((k + 1) / rate_hz)
        energies.append(joint.energy())
    return energies


def ramp(x0: float, speed: float):
    return lambda t: (x0 + speed * t, speed)


# ------------------------------------------------------------ direction choice
@pytest.mark.parametrize("speed, stop", [(-0.3, "lower"), (0.3, "upper")])
def test_prismatic_stop_chosen_by_velocity_sign_eqs_5_10_5_11(speed: float, stop: str) -> None:
    """G_x = B_x - dx_B - d (moving left) puts stop B dx_B away; G_x = B_x +
    dx_A + d - D_x (moving right) puts stop A dx_A away: the link touches
    exactly there."""
    d, span = 0.005, 0.04
    bx, dx = 0.1, 0.012
    g = bx - dx - d if speed < 0 else bx + dx + d - span
    joint = BilateralJoint(prismatic_params(d, span), x_link=bx, x_carrier=g)
    joint.set_target(g)
    drive(joint, ramp(bx, speed), 0.2)
    t, x, tag = joint.first_contact
    assert tag == stop
    assert x == pytest.approx(bx - dx if speed < 0 else bx + dx, abs=1e-12)
    assert (joint.contacts_lower > 0) == (stop == "lower")
    assert (joint.contacts_upper > 0) == (stop == "upper")


@pytest.mark.parametrize("omega, stop", [(-3.0, "lower"), (3.0, "upper")])
def test_revolute_drum_chosen_by_rotation_sign_eqs_5_12_5_13(omega: float, stop: str) -> None:
    """gamma = beta + delta + alpha_A - theta (CCW) and gamma = beta - delta -
    alpha_B (CW): drum A or B touches the link after exactly alpha."""
    delta, theta = math.radians(5.0), math.radians(40.0)
    beta, alpha = math.radians(30.0), math.radians(8.0)
    gamma = beta + delta + alpha - theta if omega > 0 else beta - delta - alpha
    joint = BilateralJoint(revolute_params(delta, theta), x_link=beta, x_carrier=gamma)
    joint.set_target(gamma)
    drive(joint, ramp(beta, omega), 0.2)
    _, x, tag = joint.first_contact
    assert tag == stop
    assert x == pytest.approx(beta + alpha if omega > 0 else beta - alpha, abs=1e-12)


# ------------------------------------------------------------ energy and refinement
def presses(x_stop_lo: float, x_stop_hi: float, depth: float):
    """Alternate presses into each stop, ``depth`` past it (hard enough to
    saturate the servo when depth * hand stiffness > force_max)."""

    def intent(t: float) -> tuple[float, float]:
        phase = (t % 0.4) / 0.4
        mid = 0.5 * (x_stop_lo + x_stop_hi)
        lo, hi = x_stop_lo - depth, x_stop_hi + depth
        w = 2.0 * math.pi / 0.4
        if phase < 0.5:
            return mid + (hi - mid) * math.sin(w * t), (hi - mid) * w * math.cos(w * t)
        return mid + (mid - lo) * math.sin(w * t), (mid - lo) * w * math.cos(w * t)

    return intent


def pressed_both_ways(params: JointParams) -> BilateralJoint:
    """1.2 s of presses into both stops, 1.5 times the servo's force past each."""
    joint = BilateralJoint(
        params, x_link=0.0, x_carrier=-0.5 * (params.lower_face + params.upper_face)
    )
    g = joint.x_carrier
    joint.set_target(g)
    depth = 1.5 * params.force_max / params.hand_stiffness  # 15 N (m) or 1.2 N m (rad)
    drive(joint, presses(g + params.lower_face, g + params.upper_face, depth), 1.2)
    return joint


@pytest.mark.parametrize("params", [PRISMATIC, REVOLUTE], ids=["prismatic", "revolute"])
def test_no_energy_added_with_contacts_both_ways_and_saturation(params: JointParams) -> None:
    joint = pressed_both_ways(params)
    assert joint.contacts_lower >= 2 and joint.contacts_upper >= 2
    assert joint.n_events > 8  # contacts, losses and servo saturations
    assert joint.work_exchanged > 1e-4
    assert abs(joint.energy_injected) < joint_energy_bound(joint, 1e-12)
    assert joint.energy_worst_piece < energy_bound(
        1e-13, joint.work_exchanged, 1, joint.balance_magnitude_j
    )  # one piece's floor
    # the books balance: work in = stored change + dissipated (1e-12)
    assert all(math.isfinite(v) for v in joint.s)


@pytest.mark.parametrize("params", [PRISMATIC, REVOLUTE], ids=["prismatic", "revolute"])
def test_results_unchanged_when_step_refined(params: JointParams) -> None:
    runs = []
    for max_step in (1e-3, 2.5e-4, 1e-4 / 3):
        joint = BilateralJoint(params, x_link=0.0, max_step_s=max_step)
        g = joint.x_carrier
        joint.set_target(g)
        depth = 1.5 * params.force_max / params.hand_stiffness
        drive(joint, presses(g + params.lower_face, g + params.upper_face, depth), 0.8)
        runs.append(joint)
    scale = params.upper_face - params.lower_face
    for other in runs[1:]:
        assert other.n_events == runs[0].n_events
        assert other.first_contact[0] == pytest.approx(runs[0].first_contact[0], abs=1e-12)
        for a, b in zip(runs[0].s, other.s, strict=True):
            assert a == pytest.approx(b, abs=1e-9 * scale * 100)


def test_passive_energy_never_grows_with_inputs_held() -> None:
    """Hand held 30 mm past stop A, carrier target held: the stored energy
    only decreases (dissipation), through the impact and bounces on the stop.
    (A servo big enough not to saturate: a saturated servo is a force
    source, not a spring, and its work is in the energy balance instead.)"""
    joint = BilateralJoint(prismatic_params(force_max=1000.0), x_link=0.0)
    joint.set_target(joint.x_carrier)
    upper = joint.x_carrier + PRISMATIC.upper_face
    joint.set_hand(upper + 0.03, 0.0)
    e = []
    for k in range(400):
        joint.advance((k + 1) * 1e-3)
        e.append(joint.energy())
    assert joint.contacts_upper >= 1
    assert all(b <= a + 1e-15 for a, b in zip(e, e[1:], strict=False))
    assert e[-1] < e[0]


def test_servo_saturates_and_the_press_pushes_the_stop_back() -> None:
    """A 25 N press (hand 0.25 m past stop A) beats the 10 N servo: the stop
    yields, the carrier moves, and the link rests where hand and F_max balance."""
    joint = BilateralJoint(PRISMATIC, x_link=0.0)
    g = joint.x_carrier
    joint.set_target(g)
    upper = g + PRISMATIC.upper_face
    joint.set_hand(upper + 0.25, 0.0)
    joint.advance(1.5)
    assert joint.sigma == -1
    assert joint.x_carrier - g > 0.05
    assert -joint.contact_force() == pytest.approx(PRISMATIC.force_max, rel=0.05)


@given(
    st.floats(10.0, 1000.0),
    st.floats(0.0, 20.0),
    st.floats(1e3, 3e5),
    st.floats(0.0, 200.0),
    st.floats(0.005, 0.3),
)
@settings(max_examples=8, deadline=None)
def test_random_hardware_stays_finite_and_passive(k_h, b_h, k_c, b_c, depth) -> None:
    params = prismatic_params(
        hand_stiffness=k_h, hand_damping=b_h, contact_stiffness=k_c, contact_damping=b_c
    )
    joint = random_hardware_run(params, depth)
    assert all(math.isfinite(v) for v in joint.s)
    assert joint.energy_injected < joint_energy_bound(joint, 1e-11)


def random_hardware_run(params: JointParams, depth: float) -> BilateralJoint:
    joint = BilateralJoint(params, x_link=0.0)
    g = joint.x_carrier
    joint.set_target(g)
    lo, hi = g + params.lower_face, g + params.upper_face
    drive(joint, presses(lo, hi, depth), 0.25)
    return joint


@pytest.mark.parametrize("params", [PRISMATIC, REVOLUTE], ids=["prismatic", "revolute"])
def test_the_energy_bounds_catch_a_step_matrix_off_by_1e_9(params: JointParams) -> None:
    """The bounds above (the sum, the worst piece, and the random hardware's
    one-sided bound on a stiff, lightly damped example), with every step matrix
    scaled by 1 + 1e-9: each fails by orders of magnitude (measured, clean /
    perturbed, in units of the bound: the sum 0.012 / 6,500 prismatic, 0.012 /
    5,100 revolute; the worst piece 0.07 / 3,400 and 0.03 / 5,300; the stiff
    hardware 5e-4 / 5,200)."""
    with perturbed_steps(1e-9):
        joint = pressed_both_ways(params)
        stiff = random_hardware_run(
            prismatic_params(
                hand_stiffness=100.0, hand_damping=0.0, contact_stiffness=3e5, contact_damping=0.0
            ),
            0.3,
        )
    assert abs(joint.energy_injected) > 10.0 * joint_energy_bound(joint, 1e-12)
    worst = energy_bound(1e-13, joint.work_exchanged, 1, joint.balance_magnitude_j)
    assert joint.energy_worst_piece > 10.0 * worst
    assert stiff.energy_injected > 10.0 * joint_energy_bound(stiff, 1e-11)


def test_bad_parameters_and_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="contact_stiffness"):
        prismatic_params(contact_stiffness=-1.0)
    with pytest.raises(ValueError, match="D_x > 2 d"):
        prismatic_params(0.02, 0.03)
    with pytest.raises(ValueError, match="theta > 2 delta"):
        revolute_params(math.radians(25.0), math.radians(40.0))
    joint = BilateralJoint(PRISMATIC)
    with pytest.raises(ValueError, match="hand intent"):
        joint.set_hand(math.nan)
    with pytest.raises(ValueError, match="carrier target"):
        joint.set_target(math.inf)
