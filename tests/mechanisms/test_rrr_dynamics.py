"""RRR joint-space dynamics (eq. 2.19 vector form): the mass matrix against
an independent kinetic energy, energy conservation through the velocity
terms, and the stated error bound verified by refinement."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import forward
from simulation.mechanisms.rrr import RRRArmDynamics, RRRDynamicsParams, mass_matrix
from tests.rounding import arm_energy_bound


def _off_by(relative: float):
    """The arm's right-hand side with the state's rate (q', q'') scaled by
    ``1 + relative``: a wrong integrator (DOP853 has no step matrix to perturb)."""
    exact = RRRArmDynamics._rhs

    def wrong(self, t, y):
        out = exact(self, t, y)
        out[:6] *= 1.0 + relative
        return out

    return wrong

P = RRRDynamicsParams()
Q0 = (math.radians(30.0), math.radians(-30.0), 0.0)


def points(p: RRRDynamicsParams, q: np.ndarray, n: int) -> list[tuple[float, np.ndarray]]:
    """Mass points (kg, position) of the two rods (midpoint rule) and the tip."""
    r1, r2 = p.arm.upper_m, p.arm.fore_m
    c3, s3 = math.cos(q[2]), math.sin(q[2])
    out = []
    for k in range(n):
        f = (k + 0.5) / n
        rho, z = f * r1 * math.cos(q[0]), f * r1 * math.sin(q[0])
        out.append((p.upper_mass_kg / n, np.array([rho * c3, rho * s3, z])))
        rho = r1 * math.cos(q[0]) + f * r2 * math.cos(q[1])
        z = r1 * math.sin(q[0]) + f * r2 * math.sin(q[1])
        out.append((p.fore_mass_kg / n, np.array([rho * c3, rho * s3, z])))
    out.append((p.tip_mass_kg, np.array(forward(p.arm, tuple(q)))))
    return out


angles = st.floats(-math.pi, math.pi)
rates = st.floats(-5.0, 5.0)


@given(angles, angles, angles, rates, rates, rates)
@settings(max_examples=40, deadline=None)
def test_mass_matrix_is_the_kinetic_energy_of_rods_and_tip(b1, b2, b3, w1, w2, w3) -> None:
    """1/2 q'^T M q' equals the kinetic energy summed over 2 x 400 mass points
    and the tip (velocities by central differences), plus the base's own."""
    q, qd = np.array([b1, b2, b3]), np.array([w1, w2, w3])
    m, _ = mass_matrix(P, q)
    assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0.0)
    h = 1e-6
    ke = 0.5 * P.base_inertia_kg_m2 * w3 * w3
    for (mass, xp), (_, xm) in zip(
        points(P, q + h * qd, 400), points(P, q - h * qd, 400), strict=True
    ):
        v = (xp - xm) / (2 * h)
        ke += 0.5 * mass * float(v @ v)
    assert 0.5 * float(qd @ m @ qd) == pytest.approx(ke, rel=2e-5, abs=1e-12)


@given(angles, angles, angles)
@settings(max_examples=40, deadline=None)
def test_mass_matrix_derivative_matches_differences(b1, b2, b3) -> None:
    q = np.array([b1, b2, b3])
    _, dm = mass_matrix(P, q)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        num = (mass_matrix(P, q + e)[0] - mass_matrix(P, q - e)[0]) / (2 * h)
        assert np.allclose(dm[k], num, atol=1e-9)


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_free_swing_conserves_energy_through_the_velocity_terms(gravity: float) -> None:
    """No damping anywhere, the hand a pure spring to a fixed point, the arm
    thrown with all three joints moving: arm energy change equals the hand's
    work (wrong Coriolis terms would break it)."""
    p = RRRDynamicsParams(
        joint_damping_n_m_s_per_rad=(0.0, 0.0, 0.0),
        hand_damping_n_s_per_m=0.0,
        gravity_m_s2=gravity,
    )
    arm = RRRArmDynamics(p, Q0, qd0=(4.0, -6.0, 3.0))
    arm.advance(0.3)
    assert arm.dissipated == 0.0
    assert abs(arm.work_hand) > 1e-3  # energy really moved between arm and hand spring
    assert abs(arm.energy_imbalance()) < arm_energy_bound(arm, 1e-10, arm.work_hand)


def trial(rtol: float, atol: float, seconds: float = 0.4) -> RRRArmDynamics:
    """The hand pulls the tip along a raised-cosine path into two joint
    stops (beta1 <= 36 deg, beta3 >= -8 deg): repeated impacts and bounces."""
    p0 = np.array(forward(P.arm, Q0))
    a = np.array([0.0, -0.06, 0.06])
    w = 2.0 * math.pi * 2.0

    def intent(t: float):
        return tuple(p0 + a * (1 - math.cos(w * t)) / 2), tuple(a * w * math.sin(w * t) / 2)

    arm = RRRArmDynamics(P, Q0, rtol=rtol, atol=atol)
    arm.set_intent(intent)
    arm.set_stops(
        (-math.inf, -math.inf, math.radians(-8.0)), (math.radians(36.0), math.inf, math.inf)
    )
    arm.advance(seconds)
    return arm


def test_stated_error_bound_verified_by_refinement() -> None:
    """The module's stated bound: at rtol 1e-10 the joint angles are within
    1e-10 rad and the tip within 1e-11 m of a run at rtol 1e-13, with the
    same contact events, and the energy balance closes to 1e-10 of the work
    exchanged."""
    run = trial(1e-10, 1e-12)
    ref = trial(1e-13, 1e-15)
    assert len(run.contact_log) >= 6
    assert [e[1:] for e in run.contact_log] == [e[1:] for e in ref.contact_log]
    for a, b in zip(run.contact_log, ref.contact_log, strict=True):
        assert a[0] == pytest.approx(b[0], abs=1e-9)
    assert np.max(np.abs(np.subtract(run.q, ref.q))) < 1e-10
    assert math.dist(run.tip(), ref.tip()) < 1e-11
    exchanged = abs(run.work_hand) + run.dissipated
    assert abs(run.energy_imbalance()) < arm_energy_bound(run, 1e-10, exchanged)
    assert run.sticks == 0 and run.resyncs == 0


def test_stops_hold_the_joint_against_the_hand() -> None:
    """The tip pulled hard upward past a beta1 stop at 36 deg: beta1 stays
    within the stop's static give (the hand's torque over 640 N m/rad)."""
    run = trial(1e-10, 1e-12, seconds=0.3)
    assert any(e[1] == 0 and e[2] == "upper" for e in run.contact_log)
    # peak hand force about 100 N/m * 0.085 m = 8.5 N on a 0.14 m link: < 1.2 N m
    assert run.q[0] < math.radians(36.0) + 1.2 / P.stop_stiffness_n_m_per_rad + 1e-3


def test_bad_parameters_and_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="upper_mass_kg"):
        RRRDynamicsParams(upper_mass_kg=0.0)
    with pytest.raises(ValueError, match="joint_damping"):
        RRRDynamicsParams(joint_damping_n_m_s_per_rad=(0.0, -1.0, 0.0))
    with pytest.raises(ValueError, match="q0 and qd0"):
        RRRArmDynamics(P, (0.0, math.nan, 0.0))
    arm = RRRArmDynamics(P, Q0)
    with pytest.raises(ValueError, match="lower stop must be below"):
        arm.set_stops((0.5, -1.0, -1.0), (0.4, 1.0, 1.0))
    with pytest.raises(ValueError, match="no NaN"):
        arm.set_stops((math.nan, -1.0, -1.0), (0.4, 1.0, 1.0))


def test_the_energy_bounds_catch_a_rate_off_by_1e_9(monkeypatch: pytest.MonkeyPatch) -> None:
    """The free swing's and the refinement run's energy bounds above, with the
    arm's rate scaled by 1 + 1e-9: each fails (measured, clean / perturbed, in
    units of the bound: the swing 1.6e-5 / 8.4, the contacts 0.34 / 3.2: the
    second bound is DOP853's tolerance, not rounding)."""
    p = RRRDynamicsParams(
        joint_damping_n_m_s_per_rad=(0.0, 0.0, 0.0), hand_damping_n_s_per_m=0.0, gravity_m_s2=9.81
    )
    monkeypatch.setattr(RRRArmDynamics, "_rhs", _off_by(1e-9))
    arm = RRRArmDynamics(p, Q0, qd0=(4.0, -6.0, 3.0))
    arm.advance(0.3)
    run = trial(1e-10, 1e-12)
    assert abs(arm.energy_imbalance()) > arm_energy_bound(arm, 1e-10, arm.work_hand)
    exchanged = abs(run.work_hand) + run.dissipated
    assert abs(run.energy_imbalance()) > arm_energy_bound(run, 1e-10, exchanged)

