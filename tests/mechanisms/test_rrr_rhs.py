"""The RRR arm's scalar right-hand side equals eq. 2.19 in matrix form (mass_matrix)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.rrr import forward, jacobian
from simulation.mechanisms.rrr import RRRArmDynamics, RRRDynamicsParams, mass_matrix

angle = st.floats(-3.1, 3.1)
rate = st.floats(-20.0, 20.0)


def matrix_rhs(arm: RRRArmDynamics, t: float, y: np.ndarray) -> np.ndarray:
    """M q'' = J^T f_hand - b q' + tau_motor + stops - gravity - (M' q' - 1/2 d(q'Mq')/dq)."""
    p = arm.params
    q, qd = y[:3], y[3:6]
    m, dm = mass_matrix(p, q)
    mdot = dm[0] * qd[0] + dm[1] * qd[1] + dm[2] * qd[2]
    h = mdot @ qd - 0.5 * np.array([qd @ dm[k] @ qd for k in range(3)])
    qt = (float(q[0]), float(q[1]), float(q[2]))
    j = np.array(jacobian(p.arm, qt))
    v = j @ qd
    ph, vh = arm._intent(t)
    f = p.hand_stiffness_n_per_m * (np.asarray(ph) - np.array(forward(p.arm, qt)))
    f = f + p.hand_damping_n_s_per_m * (np.asarray(vh) - v)
    b = np.asarray(p.joint_damping_n_m_s_per_rad)
    tau = j.T @ f - b * qd + arm.motor_torque
    diss = float(b @ (qd * qd))
    pen = np.where(arm.contact < 0, arm.lower - q, np.where(arm.contact > 0, q - arm.upper, 0.0))
    pen_d = np.where(arm.contact < 0, -qd, np.where(arm.contact > 0, qd, 0.0))
    f_stop = arm.stop_k * pen + p.stop_damping_n_m_s_per_rad * pen_d
    tau = tau + np.where(arm.contact < 0, f_stop, np.where(arm.contact > 0, -f_stop, 0.0))
    diss += p.stop_damping_n_m_s_per_rad * float(pen_d @ pen_d)
    r1, r2 = p.arm.upper_m, p.arm.fore_m
    g, m1, m2, mt = p.gravity_m_s2, p.upper_mass_kg, p.fore_mass_kg, p.tip_mass_kg
    tau = tau - g * np.array(
        [r1 * math.cos(q[0]) * (m1 / 2 + m2 + mt), r2 * math.cos(q[1]) * (m2 / 2 + mt), 0.0]
    )
    out = np.empty(9)
    out[:3], out[3:6] = qd, np.linalg.solve(m, tau - h)
    out[6], out[7], out[8] = float(f @ v), diss, float(arm.motor_torque @ qd)
    return out


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(angle, angle, angle),
    st.tuples(rate, rate, rate),
    st.tuples(*[st.floats(-0.3, 0.3)] * 3),
    st.tuples(*[st.floats(-0.5, 0.5)] * 3),
    st.tuples(*[st.floats(-0.3, 0.3)] * 3),
    st.sampled_from([0.0, 9.81]),
)
def test_the_scalar_rhs_is_the_matrix_form(q, qd, target, torque, stop_offset, gravity) -> None:
    p = RRRDynamicsParams(gravity_m_s2=gravity)
    arm = RRRArmDynamics(p, q)
    arm.set_intent(lambda t: (target, (0.1, -0.2, 0.3)))
    arm.set_motor_torque(torque)
    lower = tuple(a + o for a, o in zip(q, stop_offset, strict=True))  # some inside, some not
    arm.set_stops(lower, tuple(x + 0.2 for x in lower))
    arm.set_stop_stiffness((300.0, 640.0, 1280.0))
    y = np.array([*q, *qd, 0.0, 0.0, 0.0])
    want, got = matrix_rhs(arm, 0.01, y), arm._rhs(0.01, y)
    assert np.all(np.isfinite(got))
    assert np.allclose(got, want, rtol=1e-11, atol=1e-11 * max(1.0, float(np.abs(want).max())))
