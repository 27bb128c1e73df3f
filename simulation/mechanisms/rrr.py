"""Joint-space dynamics of the RRR (Phantom-like) arm: the vector form of
eq. 2.19, ``F = M(q) q'' + B(q, q') q' + P(q)``.

Rules of this module: the physics of the arm, one ODE integrated with a
stated, verified error bound. The inertia depends on the configuration, so
the dynamics are not linear and the matrix exponential does not apply;
between events the right-hand side is smooth and scipy's DOP853 (order 8,
error-controlled) integrates it; contact onset and loss at the joint stops
are located by its event search (dense output) and integration restarts
there with the new contact set.

Model (SI, radians; joint angles as in :mod:`kinematics.rrr`, ``beta2``
absolute):

* links as uniform thin rods (``upper_mass_kg``, ``fore_mass_kg``), a point
  mass at the tip (thimble and replicated finger, ``tip_mass_kg``), the base's
  own inertia about the vertical axis (``base_inertia_kg_m2``): ``M(q)`` from
  the kinetic energy, ``M11 = m1 r1^2 / 3 + (m2 + mt) r1^2``, ``M22 = m2
  r2^2 / 3 + mt r2^2``, ``M12 = (m2 / 2 + mt) r1 r2 cos(beta1 - beta2)``,
  ``M33 = I0 + m1 r1^2 c1^2 / 3 + m2 ((r1 c1 + r2 c2 / 2)^2 + r2^2 c2^2 / 12)
  + mt rho^2``; the velocity terms ``M' q' - (1/2) d(q'^T M q')/dq``
  (Coriolis and centrifugal) and viscous joint damping make ``B(q, q')
  q'``; gravity ``P(q)`` (0 by default: a counterbalanced arm, as the
  Phantom is);
* the operator's hand: a spring-damper at the tip, ``hand_stiffness``,
  ``hand_damping`` toward an intended tip path ``p_h(t), v_h(t)`` (a smooth
  function of time), applied through ``J^T``;
* per joint, two one-sided contact stops (``stop_stiffness``,
  ``stop_damping``) at angles set by the owner (``+-inf``: none) -- the
  contact discs of eqs. 5.12, 5.13 held where a controller put them; the
  owner may change a joint's stop stiffness (``set_stop_stiffness``: the
  disc's servo in series with the contact, or the brake), the stored
  energy that changes counted as the stops' work;
* motor torques on the joints (``set_motor_torque``, held): the traditional
  baseline's actuators, their work integrated alongside.

Error bound (stated, and verified by ``tests/mechanisms/test_rrr_dynamics.py``):
with the defaults ``rtol = 1e-10``, ``atol = 1e-12``, over a 0.4 s trial with
repeated stop impacts, the joint angles agree with a run at ``rtol = 1e-13``
to 1e-10 rad (the tip to 1e-11 m; measured 6e-14 rad, 8e-15 m over 1 s),
with the same contact events, and the energy balance -- arm energy change
minus the hand's work plus the dissipated energy, the last two integrated
alongside the motion -- closes to 1e-10 of the work exchanged (measured
6e-12). At ``rtol = 1e-8`` the angles are off by 9e-9 rad. Contact switches
with a 1e-12 rad hysteresis (see :data:`CONTACT_HYSTERESIS_RAD`). Cost:
about 0.24 s of CPU per simulated second in 1 ms steps (16,200 right-hand-side
evaluations a second, in scalars, each call's first step the whole span; the
matrix form took 4 s).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from kinematics.rrr import RRRArm, forward

__all__ = ["RRRArmDynamics", "RRRDynamicsParams"]

Vec3 = tuple[float, float, float]
#: contact begins at a penetration of +1e-12 rad and ends at -1e-12 rad
#: (1e-13 m at the tip; the stored-energy step, 3e-22 J, is far below the
#: error bound).
CONTACT_HYSTERESIS_RAD = 1e-12
Intent = Callable[[float], tuple[Vec3, Vec3]]
#: zero-length restarts in a row before the stops' events are held off for
#: the rest of the segment (at most ``max_step_s``; a grazing contact;
#: counted in ``sticks``).
MAX_ZERO_LENGTH_EVENTS = 4


@dataclass(frozen=True, slots=True)
class RRRDynamicsParams:
    """The arm's inertia, damping, hand and stops (SI; our choices: a
    desktop haptic arm of 0.14 m links)."""

    arm: RRRArm = field(default_factory=RRRArm)
    upper_mass_kg: float = 0.06
    fore_mass_kg: float = 0.04
    tip_mass_kg: float = 0.025
    base_inertia_kg_m2: float = 2e-4
    joint_damping_n_m_s_per_rad: Vec3 = (2e-3, 2e-3, 2e-3)
    gravity_m_s2: float = 0.0
    hand_stiffness_n_per_m: float = 100.0
    hand_damping_n_s_per_m: float = 2.0
    #: the finger's contact (1e5 N/m, 20 N s/m) on a 0.08 m lever.
    stop_stiffness_n_m_per_rad: float = 640.0
    stop_damping_n_m_s_per_rad: float = 0.128

    def __post_init__(self) -> None:
        for name in (
            "upper_mass_kg",
            "fore_mass_kg",
            "base_inertia_kg_m2",
            "hand_stiffness_n_per_m",
            "stop_stiffness_n_m_per_rad",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"RRRDynamicsParams.{name} must be positive, got {v!r}")
        for name in ("tip_mass_kg", "hand_damping_n_s_per_m", "stop_damping_n_m_s_per_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"RRRDynamicsParams.{name} must be >= 0, got {v!r}")
        if len(self.joint_damping_n_m_s_per_rad) != 3 or not all(
            math.isfinite(v) and v >= 0.0 for v in self.joint_damping_n_m_s_per_rad
        ):
            raise ValueError("RRRDynamicsParams.joint_damping_n_m_s_per_rad: three values >= 0")
        if not math.isfinite(self.gravity_m_s2):
            raise ValueError("RRRDynamicsParams.gravity_m_s2 must be finite")


def mass_matrix(p: RRRDynamicsParams, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(M(q), dM)`` with ``dM[k] = dM/dq_k`` (kg m^2 per rad)."""
    r1, r2 = p.arm.upper_m, p.arm.fore_m
    m1, m2, mt = p.upper_mass_kg, p.fore_mass_kg, p.tip_mass_kg
    c1, s1, c2, s2 = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    mu = (0.5 * m2 + mt) * r1 * r2
    cd, sd = math.cos(q[0] - q[1]), math.sin(q[0] - q[1])
    rho2 = r1 * c1 + 0.5 * r2 * c2
    rho = r1 * c1 + r2 * c2
    m = np.zeros((3, 3))
    m[0, 0] = m1 * r1 * r1 / 3.0 + (m2 + mt) * r1 * r1
    m[1, 1] = m2 * r2 * r2 / 3.0 + mt * r2 * r2
    m[0, 1] = m[1, 0] = mu * cd
    m[2, 2] = (
        p.base_inertia_kg_m2
        + m1 * r1 * r1 * c1 * c1 / 3.0
        + m2 * (rho2 * rho2 + r2 * r2 * c2 * c2 / 12.0)
        + mt * rho * rho
    )
    dm = np.zeros((3, 3, 3))
    dm[0, 0, 1] = dm[0, 1, 0] = -mu * sd
    dm[1, 0, 1] = dm[1, 1, 0] = mu * sd
    dm[0, 2, 2] = (
        -(2.0 / 3.0) * m1 * r1 * r1 * c1 * s1
        - 2.0 * m2 * rho2 * r1 * s1
        - (2.0 * mt * rho * r1 * s1)
    )
    dm[1, 2, 2] = -m2 * rho2 * r2 * s2 - m2 * r2 * r2 * c2 * s2 / 6.0 - 2.0 * mt * rho * r2 * s2
    return m, dm


def potential_j(p: RRRDynamicsParams, q: np.ndarray) -> float:
    """Gravitational potential energy (J), zero with the links horizontal."""
    r1, r2 = p.arm.upper_m, p.arm.fore_m
    m1, m2, mt = p.upper_mass_kg, p.fore_mass_kg, p.tip_mass_kg
    s1, s2 = math.sin(q[0]), math.sin(q[1])
    return p.gravity_m_s2 * (
        m1 * r1 * s1 / 2.0 + m2 * (r1 * s1 + r2 * s2 / 2.0) + mt * (r1 * s1 + r2 * s2)
    )


class RRRArmDynamics:
    """The arm advanced to any time with DOP853 at ``rtol``/``atol``.

    ``set_intent(fn)`` (``fn(t) -> (p_h, v_h)``, m and m/s, smooth in t) and
    ``set_stops(lower, upper)`` (rad per joint; ``-inf``/``inf`` for none)
    hold until changed. Bookkeeping (J): ``work_hand`` (the hand force's
    work on the tip), ``work_stops`` (stored energy a stop moved onto the
    link added), ``dissipated`` (joint and stop dampers);
    :meth:`energy_imbalance` is what the integrator added.
    """

    def __init__(
        self,
        params: RRRDynamicsParams,
        q0: Vec3,
        qd0: Vec3 = (0.0, 0.0, 0.0),
        rtol: float = 1e-10,
        atol: float = 1e-12,
        max_step_s: float = 1e-3,
    ) -> None:
        y = [float(v) for v in (*q0, *qd0)]
        if len(y) != 6 or not all(math.isfinite(v) for v in y):
            raise ValueError(f"q0 and qd0 must be three finite numbers each, got {q0!r}, {qd0!r}")
        if not (rtol > 0.0 and atol > 0.0):
            raise ValueError("rtol and atol must be positive")
        self.params = params
        self.rtol, self.atol = rtol, atol
        if not (math.isfinite(max_step_s) and max_step_s > 0.0):
            raise ValueError(f"max_step_s must be positive and finite, got {max_step_s!r}")
        #: segment length (s): bounds how long a grazing contact's sticking
        #: rule holds (the finger world's rule: more than four zero-length
        #: switches in a row hold the mode for the rest of the segment).
        self.max_step_s = max_step_s
        self.t_s = 0.0
        self.y = np.array(y + [0.0, 0.0, 0.0])  # q, q', hand work, dissipated, motor work
        self.motor_torque = np.zeros(3)
        self.stop_k = np.full(3, params.stop_stiffness_n_m_per_rad)
        tip = forward(params.arm, tuple(y[:3]))
        self._intent: Intent = lambda t, tip=tip: (tip, (0.0, 0.0, 0.0))
        self.lower = np.full(3, -np.inf)
        self.upper = np.full(3, np.inf)
        self.contact = np.zeros(3, dtype=int)
        self.work_stops = 0.0
        self.n_events = 0
        self.sticks = 0
        #: contact states corrected from the state at a segment start.
        self.resyncs = 0
        self.n_rhs = 0
        self.contact_log: list[tuple[float, int, str]] = []
        self._e0 = self.arm_energy()

    # ------------------------------------------------------------ inputs
    def set_intent(self, fn: Intent) -> None:
        self._intent = fn

    def set_motor_torque(self, tau: Vec3) -> None:
        """Joint torques from motors acting on the joints (N m, held)."""
        t = np.array([float(v) for v in tau])
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            raise ValueError(f"motor torque: three finite values (N m), got {tau!r}")
        self.motor_torque = t

    def set_stop_stiffness(self, k: Vec3) -> None:
        """Each joint's stop stiffness (N m/rad, > 0); a change under contact
        moves stored energy, counted in ``work_stops``."""
        kk = np.array([float(v) for v in k])
        if kk.shape != (3,) or not np.all(np.isfinite(kk)) or np.any(kk <= 0.0):
            raise ValueError(f"stop stiffness: three positive values (N m/rad), got {k!r}")
        if np.array_equal(kk, self.stop_k):
            return  # unchanged (the owner sets it every control cycle): no energy moves
        before = self._stop_energy()
        self.stop_k = kk
        self.work_stops += self._stop_energy() - before

    def stop_torque(self) -> np.ndarray:
        """The stops' spring torque on each joint (N m; + toward higher angles)."""
        q = self.y[:3]
        lo = np.where(np.isfinite(self.lower), np.maximum(0.0, self.lower - q), 0.0)
        hi = np.where(np.isfinite(self.upper), np.maximum(0.0, q - self.upper), 0.0)
        return self.stop_k * (lo - hi)

    def set_stops(self, lower: Vec3, upper: Vec3) -> None:
        lo = np.array([float(v) for v in lower])
        hi = np.array([float(v) for v in upper])
        if lo.shape != (3,) or hi.shape != (3,) or np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
            raise ValueError("stops: three angles each (rad, +-inf for none), no NaN")
        if np.any(lo >= hi):
            raise ValueError(f"stops: each lower stop must be below its upper one, {lo}, {hi}")
        if np.array_equal(lo, self.lower) and np.array_equal(hi, self.upper):
            return  # unchanged: the contact set stays the event-located one
        before = self._stop_energy()
        self.lower, self.upper = lo, hi
        q = self.y[:3]
        self.contact = np.where(q < lo, -1, np.where(q > hi, 1, 0))
        self.work_stops += self._stop_energy() - before

    # ------------------------------------------------------------ state
    @property
    def q(self) -> Vec3:
        return (float(self.y[0]), float(self.y[1]), float(self.y[2]))

    @property
    def qd(self) -> Vec3:
        return (float(self.y[3]), float(self.y[4]), float(self.y[5]))

    def tip(self) -> Vec3:
        return forward(self.params.arm, self.q)

    def _penetration(self, q: np.ndarray) -> np.ndarray:
        pen = np.zeros(3)
        pen = np.where(self.contact < 0, self.lower - q, pen)
        return np.where(self.contact > 0, q - self.upper, pen)

    def _stop_energy(self) -> float:
        q = self.y[:3]
        pen = np.maximum(0.0, np.maximum(self.lower - q, q - self.upper))
        pen = np.where(np.isfinite(pen), pen, 0.0)
        return 0.5 * float(self.stop_k @ (pen * pen))

    def arm_energy(self) -> float:
        """Kinetic + gravitational + stop spring energy (J)."""
        q, qd = self.y[:3], self.y[3:6]
        m, _ = mass_matrix(self.params, q)
        return 0.5 * float(qd @ m @ qd) + potential_j(self.params, q) + self._stop_energy()

    def energy_imbalance(self) -> float:
        """Energy the integrator added (J): arm energy change - hand work -
        motor work - stop work + dissipated."""
        return self.arm_energy() - self._e0 - self.y[6] - self.y[8] - self.work_stops + self.y[7]

    @property
    def work_motor(self) -> float:
        return float(self.y[8])

    @property
    def work_hand(self) -> float:
        return float(self.y[6])

    @property
    def dissipated(self) -> float:
        return float(self.y[7])

    # ------------------------------------------------------------ dynamics
    def _rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """The state's rate: eq. 2.19 solved for q'' (plus the three work integrals).

        Written out in scalars (the arm's M is block diagonal: beta1 and beta2
        couple, the base turn has its own inertia), because this is the whole
        cost of simulating the arm: numpy's small-array calls cost 5x the
        arithmetic. :func:`mass_matrix` is the same M in matrix form, and a test
        keeps the two equal."""
        self.n_rhs += 1
        p = self.params
        q0, q1, q2, v0, v1, v2 = (
            float(y[0]),
            float(y[1]),
            float(y[2]),
            float(y[3]),
            float(y[4]),
            float(y[5]),
        )
        r1, r2 = p.arm.upper_m, p.arm.fore_m
        m1, m2, mt = p.upper_mass_kg, p.fore_mass_kg, p.tip_mass_kg
        c1, s1, c2, s2 = math.cos(q0), math.sin(q0), math.cos(q1), math.sin(q1)
        c3, s3 = math.cos(q2), math.sin(q2)
        mu = (0.5 * m2 + mt) * r1 * r2
        cd, sd = math.cos(q0 - q1), math.sin(q0 - q1)
        rho2 = r1 * c1 + 0.5 * r2 * c2
        rho = r1 * c1 + r2 * c2
        a = m1 * r1 * r1 / 3.0 + (m2 + mt) * r1 * r1
        d = m2 * r2 * r2 / 3.0 + mt * r2 * r2
        b = mu * cd
        e = (
            p.base_inertia_kg_m2
            + m1 * r1 * r1 * c1 * c1 / 3.0
            + m2 * (rho2 * rho2 + r2 * r2 * c2 * c2 / 12.0)
            + mt * rho * rho
        )
        de0 = (
            -(2.0 / 3.0) * m1 * r1 * r1 * c1 * s1
            - 2.0 * m2 * rho2 * r1 * s1
            - (2.0 * mt * rho * r1 * s1)
        )
        de1 = -m2 * rho2 * r2 * s2 - m2 * r2 * r2 * c2 * s2 / 6.0 - 2.0 * mt * rho * r2 * s2
        # velocity terms h = M' q' - (1/2) d(q'^T M q')/dq
        w = mu * sd * (v1 - v0)
        z = de0 * v0 + de1 * v1
        musd = mu * sd
        h0 = w * v1 - 0.5 * (-2.0 * musd * v0 * v1 + de0 * v2 * v2)
        h1 = w * v0 - 0.5 * (2.0 * musd * v0 * v1 + de1 * v2 * v2)
        h2 = z * v2
        # the tip, its Jacobian (kinematics.rrr's) and the hand's force
        tx, ty, tz = rho * c3, rho * s3, r1 * s1 + r2 * s2
        j00, j01, j02 = -r1 * s1 * c3, -r2 * s2 * c3, -rho * s3
        j10, j11, j12 = -r1 * s1 * s3, -r2 * s2 * s3, rho * c3
        j20, j21 = r1 * c1, r2 * c2
        vx = j00 * v0 + j01 * v1 + j02 * v2
        vy = j10 * v0 + j11 * v1 + j12 * v2
        vz = j20 * v0 + j21 * v1
        ph, vh = self._intent(t)
        k_h, b_h = p.hand_stiffness_n_per_m, p.hand_damping_n_s_per_m
        fx = k_h * (ph[0] - tx) + b_h * (vh[0] - vx)
        fy = k_h * (ph[1] - ty) + b_h * (vh[1] - vy)
        fz = k_h * (ph[2] - tz) + b_h * (vh[2] - vz)
        bd0, bd1, bd2 = p.joint_damping_n_m_s_per_rad
        mot = self.motor_torque.tolist()
        tau0 = j00 * fx + j10 * fy + j20 * fz - bd0 * v0 + mot[0]
        tau1 = j01 * fx + j11 * fy + j21 * fz - bd1 * v1 + mot[1]
        tau2 = j02 * fx + j12 * fy - bd2 * v2 + mot[2]
        diss = bd0 * v0 * v0 + bd1 * v1 * v1 + bd2 * v2 * v2
        contact = self.contact.tolist()
        if contact[0] or contact[1] or contact[2]:
            c_stop = p.stop_damping_n_m_s_per_rad
            lower, upper, stop_k = self.lower.tolist(), self.upper.tolist(), self.stop_k.tolist()
            taus = [tau0, tau1, tau2]
            qs, vs = (q0, q1, q2), (v0, v1, v2)
            for i in range(3):
                ci = contact[i]
                if ci < 0:
                    pen, pen_d = lower[i] - qs[i], -vs[i]
                    taus[i] += stop_k[i] * pen + c_stop * pen_d
                elif ci > 0:
                    pen, pen_d = qs[i] - upper[i], vs[i]
                    taus[i] -= stop_k[i] * pen + c_stop * pen_d
                else:
                    continue
                diss += c_stop * pen_d * pen_d
            tau0, tau1, tau2 = taus
        if p.gravity_m_s2:
            g = p.gravity_m_s2
            tau0 -= g * r1 * c1 * (m1 / 2 + m2 + mt)
            tau1 -= g * r2 * c2 * (m2 / 2 + mt)
        # M q'' = tau - h: the 2x2 block of beta1, beta2, and the base's own
        rhs0, rhs1 = tau0 - h0, tau1 - h1
        det = a * d - b * b
        out = np.empty(9)
        out[0], out[1], out[2] = v0, v1, v2
        out[3] = (d * rhs0 - b * rhs1) / det
        out[4] = (a * rhs1 - b * rhs0) / det
        out[5] = (tau2 - h2) / e
        out[6] = fx * vx + fy * vy + fz * vz
        out[7] = diss
        out[8] = mot[0] * v0 + mot[1] * v1 + mot[2] * v2
        return out

    def _events(self) -> list:
        # onset at a penetration of +eps, loss at -eps: a restart never
        # begins on its own event's boundary (scipy fires an event whose
        # function is exactly 0 at the start when it then rises).
        eps = CONTACT_HYSTERESIS_RAD
        evs = []
        for i in range(3):
            if self.contact[i] == 0:
                for tag, sign, level in (
                    ("lower", -1.0, self.lower[i]),
                    ("upper", 1.0, self.upper[i]),
                ):
                    if math.isfinite(level):

                        def ev(t, y, i=i, sign=sign, level=level):
                            return sign * (y[i] - level) - eps

                        ev.terminal, ev.direction = True, 1.0
                        ev.info = (i, tag)
                        evs.append(ev)
            else:
                sign = -1.0 if self.contact[i] < 0 else 1.0
                level = self.lower[i] if self.contact[i] < 0 else self.upper[i]

                def ev(t, y, i=i, sign=sign, level=level):
                    return sign * (y[i] - level) + eps

                ev.terminal, ev.direction = True, -1.0
                ev.info = (i, "loss")
                evs.append(ev)
        return evs

    def _resync_contacts(self) -> None:
        """Contact follows from the state beyond the hysteresis band (after a
        held-off graze the mode may lag the state, for one segment at most)."""
        eps = CONTACT_HYSTERESIS_RAD
        q = self.y[:3]
        for i in range(3):
            pen_lo, pen_hi = self.lower[i] - q[i], q[i] - self.upper[i]
            want = int(self.contact[i])
            if pen_lo > eps:
                want = -1
            elif pen_hi > eps:
                want = 1
            elif (want < 0 and pen_lo < -eps) or (want > 0 and pen_hi < -eps):
                want = 0
            if want != self.contact[i]:
                self.resyncs += 1
                self.contact[i] = want

    def advance(self, t_end_s: float) -> None:
        """Integrate to ``t_end_s`` in segments of at most ``max_step_s``
        (restarting at every stop event within one)."""
        if not math.isfinite(t_end_s):
            raise ValueError(f"t_end_s must be finite, got {t_end_s!r}")
        while self.t_s < t_end_s:
            self._segment(min(t_end_s, self.t_s + self.max_step_s))

    def _segment(self, t_end_s: float) -> None:
        self._resync_contacts()
        zero_run = 0
        held_off = False
        while self.t_s < t_end_s:
            evs = [] if held_off else self._events()
            sol = solve_ivp(
                self._rhs,
                (self.t_s, t_end_s),
                self.y,
                method="DOP853",
                rtol=self.rtol,
                atol=self.atol,
                events=evs or None,
                # the whole span first (at most max_step_s, a control cycle): the error
                # control shrinks it when it must; scipy's initial-step search would cost
                # two right-hand sides and most of a call's overhead at one call a cycle
                first_step=t_end_s - self.t_s,
            )
            if not sol.success:
                raise RuntimeError(f"RRR integration failed at t = {self.t_s}: {sol.message}")
            hit = None
            if evs:
                for k, te in enumerate(sol.t_events):
                    if len(te) and (hit is None or te[0] < hit[0]):
                        hit = (te[0], k, sol.y_events[k][0])
            if hit is None:
                self.y = sol.y[:, -1].copy()
                self.t_s = t_end_s
                break
            t_ev, k, y_ev = hit
            zero_run = zero_run + 1 if t_ev <= self.t_s else 0
            self.y = np.asarray(y_ev, float).copy()
            self.t_s = float(t_ev)
            self.n_events += 1
            i, tag = evs[k].info
            if zero_run > MAX_ZERO_LENGTH_EVENTS:
                held_off = True
                self.sticks += 1
                continue
            self.contact[i] = 0 if tag == "loss" else (-1 if tag == "lower" else 1)
            self.contact_log.append((self.t_s, i, tag))
