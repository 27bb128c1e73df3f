"""The 3P device (three exact prismatic axes) and the joint's brake: the stop
ahead on each axis touches exactly the pre-contact distance away, no energy
added by the integrator, results unchanged under step refinement; the brake
holds past the motor's force up to its holding force, then slips."""

from __future__ import annotations

import math

import pytest

from simulation.mechanisms import BilateralJoint, ThreePrismatic, prismatic_params
from tests.rounding import joint_energy_bound, perturbed_steps

P = prismatic_params()
MID = -0.5 * (P.lower_face + P.upper_face)


def press_xyz(t: float, depth: tuple[float, float, float]):
    """Alternating presses along each axis, out of phase (0.4 s period)."""
    w = 2.0 * math.pi / 0.4
    x = tuple(d * math.sin(w * t + k) for k, d in enumerate(depth))
    v = tuple(d * w * math.cos(w * t + k) for k, d in enumerate(depth))
    return x, v


def drive(dev: ThreePrismatic, seconds: float, depth, rate_hz: float = 1000.0) -> None:
    for k in range(round(seconds * rate_hz)):
        dev.set_hand(*press_xyz(k / rate_hz, depth))
        dev.advance((k + 1) / rate_hz)


def test_each_axis_stops_at_its_precontact_distance() -> None:
    """Carrier targets by eq. 5.11 (x, z moving up) and eq. 5.10 (y moving down)
    put each axis's stop its own distance ahead: the tip touches there."""
    d, span = P.lower_face, P.upper_face + P.lower_face
    lead = (0.012, 0.007, 0.003)
    dev = ThreePrismatic(P, tip_m=(0.0, 0.0, 0.0))
    dev.set_targets((lead[0] + d - span, -lead[1] - d, lead[2] + d - span))
    dev.advance(0.05)  # carriers settle onto their targets
    speed = (0.2, -0.2, 0.2)
    for k in range(200):
        t = k * 1e-3
        dev.set_hand(tuple(s * t for s in speed), speed)
        dev.advance(0.05 + (k + 1) * 1e-3)
    hits = [a.first_contact for a in dev.axes]
    assert [h[2] for h in hits] == ["upper", "lower", "upper"]
    for h, a, s in zip(hits, lead, speed, strict=True):
        assert h[1] == pytest.approx(math.copysign(a, s), abs=2e-4)  # servo settled to 0.2 mm


def test_no_energy_added_and_refinement_unchanged() -> None:
    depth = (0.03, 0.025, 0.15)  # z presses 15 N past the 10 N servo: saturation
    runs = []
    for step in (1e-3, 2.5e-4):
        dev = ThreePrismatic(P, max_step_s=step)
        dev.set_targets((MID, MID, MID))
        drive(dev, 0.8, depth)
        runs.append(dev)
    first = runs[0]
    assert all(a.contacts_lower >= 1 and a.contacts_upper >= 1 for a in first.axes)
    assert first.work_exchanged > 1e-3
    assert abs(first.energy_injected) < joint_energy_bound(first, 1e-12)
    assert first.n_events == runs[1].n_events
    for a, b in zip(first.tip(), runs[1].tip(), strict=True):
        assert a == pytest.approx(b, abs=1e-11)


def test_the_axes_are_independent() -> None:
    """The 3P tip's x axis moves exactly as one prismatic joint alone."""
    dev = ThreePrismatic(P)
    dev.set_targets((MID, MID, MID))
    one = BilateralJoint(P, x_link=0.0)
    one.set_target(MID)
    for k in range(300):
        x, v = press_xyz(k * 1e-3, (0.03, 0.01, 0.02))
        dev.set_hand(x, v)
        one.set_hand(x[0], v[0])
        dev.advance((k + 1) * 1e-3)
        one.advance((k + 1) * 1e-3)
    assert dev.tip()[0] == one.x_link
    assert dev.axes[0].s == one.s


def test_bad_input_is_refused() -> None:
    dev = ThreePrismatic()
    with pytest.raises(ValueError, match="hand position"):
        dev.set_hand((0.0, math.nan, 0.0))
    with pytest.raises(ValueError, match="carrier targets"):
        dev.set_targets((0.0, 0.0))
    with pytest.raises(ValueError, match="prismatic"):
        from simulation.mechanisms import revolute_params

        ThreePrismatic(revolute_params())


# ------------------------------------------------------------ the brake
def pressed_joint(force_n: float, brake: bool) -> BilateralJoint:
    """The link pressed into stop A by the hand with ``force_n`` (N), the hand
    ramped over 0.5 s (a press, not a blow: an impact's spike would count),
    the carrier's servo holding at its target, the brake closed or not."""
    joint = BilateralJoint(P, x_link=0.0)
    g = joint.x_carrier
    joint.set_target(g)
    joint.advance(0.01)
    joint.set_brake(brake)
    goal = g + P.upper_face + force_n / P.hand_stiffness
    for k in range(500):
        joint.set_hand(goal * (k + 1) / 500, goal / 0.5)
        joint.advance(0.01 + (k + 1) * 1e-3)
    joint.set_hand(goal, 0.0)
    joint.advance(1.5)
    return joint


def test_brake_holds_past_the_motor_force() -> None:
    """30 N: the 10 N servo yields (the carrier is pushed back by centimetres);
    the 50 N brake holds (its spring gives 30 N / 2e5 N/m = 0.15 mm)."""
    g = MID
    free = pressed_joint(30.0, brake=False)
    held = pressed_joint(30.0, brake=True)
    assert free.x_carrier - g > 0.05
    assert held.braked and held.brake_slips == 0
    assert held.x_carrier - g == pytest.approx(30.0 / P.brake_stiffness, rel=0.02)
    assert held.brake_force() == pytest.approx(-30.0, rel=0.02)
    assert -held.contact_force() == pytest.approx(30.0, rel=0.02)
    assert abs(held.energy_injected) < joint_energy_bound(held, 1e-12)


def test_brake_slips_past_its_holding_force_and_the_servo_takes_over() -> None:
    joint = pressed_joint(80.0, brake=True)
    assert joint.brake_slips == 1 and not joint.braked
    assert joint.x_carrier - MID > 0.05  # the servo alone cannot hold 80 N
    assert abs(joint.energy_injected) < joint_energy_bound(joint, 1e-12)


def test_brake_opens_on_command_and_the_servo_resumes() -> None:
    joint = pressed_joint(5.0, brake=True)
    assert joint.braked
    joint.set_brake(False)
    joint.set_hand(0.0, 0.0)
    joint.advance(2.0)
    assert not joint.braked and joint.brake_force() == 0.0
    assert joint.x_carrier == pytest.approx(joint.target, abs=1e-6)


def test_brake_parameters_are_validated() -> None:
    with pytest.raises(ValueError, match="brake_hold_force"):
        prismatic_params(brake_hold_force=0.0)
    with pytest.raises(ValueError, match="brake_damping"):
        prismatic_params(brake_damping=-1.0)


def _three_axes() -> ThreePrismatic:
    dev = ThreePrismatic(P)
    dev.set_targets((MID, MID, MID))
    drive(dev, 0.8, (0.03, 0.025, 0.15))
    return dev


@pytest.mark.parametrize(
    "run",
    [_three_axes, lambda: pressed_joint(30.0, brake=True), lambda: pressed_joint(80.0, brake=True)],
    ids=["3p", "brake-holds-30N", "brake-slips-80N"],
)
def test_the_energy_bounds_catch_a_step_matrix_off_by_1e_9(run) -> None:
    """The energy bounds above, with every step matrix scaled by 1 + 1e-9
    fails by orders of magnitude (measured, clean / perturbed, in units of the
    bound: 3P 0.003 / 1,900; the brake holding 30 N 7e-4 / 174; slipping at
    80 N 0.15 / 19,000)."""
    with perturbed_steps(1e-9):
        dev = run()
    assert abs(dev.energy_injected) > 10.0 * joint_energy_bound(dev, 1e-12)
