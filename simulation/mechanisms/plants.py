"""The four mechanisms behind one joint-level interface, for closed loops.

Rules of this module: adapters only (no control law, no geometry beyond the
hand's projection): each plant takes the operator's intended tip path
``path(t) -> (p_m, v_m_s)``, per-joint carrier targets, brakes and direct link
forces, and advances its mechanism (:class:`~.joint.BilateralJoint`,
:class:`~.threep.ThreePrismatic`, :class:`~.rrr.RRRArmDynamics`) to a time.
Joint coordinates are the mechanism's own (m or rad); ``faces`` are each
joint's ``(lower_face, upper_face)``: the stops sit at ``carrier + face``.

* :class:`PrismaticPlant`, :class:`RevolutePlant`: one bilateral joint; the
  hand's intent projected onto the joint (the tip's x offset; the angle of
  the tip about the revolute axis, the velocity's tangential part over the
  lever), held for each control cycle.
* :class:`ThreePPlant`: three axes; the intent per axis.
* ``stops=False`` (the traditional baseline's hardware: a motor on the link,
  no DECAFF stops): the joints' faces are put ``NO_STOP`` units either side
  of the carrier, which :meth:`park` keeps on the link, so no stop is ever
  reached.
* :class:`RRRPlant`: the arm, the hand on the tip path itself (smooth in
  time). Its contact discs are not bodies: each disc sits at its target (a
  quasi-static servo), the stops' stiffness is the contact's in series with
  the disc's servo (7142 N/m on a 0.08 m lever: 45.7 N m/rad) or, braked,
  with the brake (2e5 N/m on the lever: 1280 N m/rad). A stop torque above the
  servo's 0.8 N m (unbraked) or the brake's 4 N m holding torque (braked:
  the brake slips and opens) is counted per cycle (``overloads``,
  ``brake_slips``): the quasi-static disc is only valid below them. The
  energy exchanged is the sum of ``abs(work)`` of the hand, the motors and
  the stops per control cycle (the joint plants sum it per exact piece).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from kinematics.rrr import RRRArm

from .bilateral import LEVER_M, prismatic_params, revolute_params
from .joint import BilateralJoint, JointParams
from .rrr import RRRArmDynamics, RRRDynamicsParams
from .threep import ThreePrismatic

__all__ = ["Path", "PrismaticPlant", "RRRPlant", "RevolutePlant", "ThreePPlant"]

Vec3 = tuple[float, float, float]
Path = Callable[[float], tuple[Vec3, Vec3]]
#: the faces of a joint without stops (m or rad either side of the carrier).
NO_STOP = 10.0


def _hardware(params: JointParams, stops: bool) -> JointParams:
    return params if stops else dataclasses.replace(params, lower_face=-NO_STOP, upper_face=NO_STOP)


def _joint_energy(joints: Sequence[BilateralJoint]) -> tuple[float, float]:
    return sum(j.energy_injected for j in joints), sum(j.work_exchanged for j in joints)


class _JointsPlant:
    """Shared by the plants made of bilateral joints."""

    joints: tuple[BilateralJoint, ...]
    path: Path

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def faces(self) -> tuple[tuple[float, float], ...]:
        return tuple((j.params.lower_face, j.params.upper_face) for j in self.joints)

    @property
    def t_s(self) -> float:
        return self.joints[0].t_s

    def q(self) -> tuple[float, ...]:
        return tuple(j.x_link for j in self.joints)

    def carriers(self) -> tuple[float, ...]:
        return tuple(j.x_carrier for j in self.joints)

    def set_targets(self, g: Sequence[float]) -> None:
        for j, v in zip(self.joints, g, strict=True):
            j.set_target(v)

    def set_brakes(self, engaged: Sequence[bool]) -> None:
        for j, e in zip(self.joints, engaged, strict=True):
            j.set_brake(bool(e))

    def set_link_forces(self, f: Sequence[float]) -> None:
        for j, v in zip(self.joints, f, strict=True):
            j.set_link_force(v)

    def park(self) -> None:
        """Stops out of the way: each carrier centred on its link (traditional)."""
        self.set_targets(
            [j.x_link - 0.5 * (j.params.lower_face + j.params.upper_face) for j in self.joints]
        )

    def _hand(self, t: float) -> list[tuple[float, float]]:
        raise NotImplementedError

    def advance(self, t_end_s: float) -> None:
        for j, (x, v) in zip(self.joints, self._hand(self.t_s), strict=True):
            j.set_hand(x, v)
        for j in self.joints:
            j.advance(t_end_s)

    def stop_contacts(self) -> int:
        return sum(j.contacts_lower + j.contacts_upper for j in self.joints)

    @property
    def energy(self) -> tuple[float, float]:
        """(energy the integrator added, energy exchanged) in J."""
        return _joint_energy(self.joints)

    @property
    def n_events(self) -> int:
        return sum(j.n_events for j in self.joints)

    @property
    def sticks(self) -> int:
        return sum(j.sticks for j in self.joints)

    @property
    def brake_slips(self) -> int:
        return sum(j.brake_slips for j in self.joints)

    overloads = 0

    def finite(self) -> bool:
        return all(math.isfinite(v) for j in self.joints for v in j.s)


class PrismaticPlant(_JointsPlant):
    def __init__(
        self,
        path: Path,
        params: JointParams | None = None,
        x0_m: float = 0.0,
        axis: int = 0,
        stops: bool = True,
    ) -> None:
        self.path, self.axis = path, axis
        hw = _hardware(params or prismatic_params(), stops)
        self.joints = (BilateralJoint(hw, x_link=x0_m),)

    def _hand(self, t: float) -> list[tuple[float, float]]:
        p, v = self.path(t)
        return [(p[self.axis], v[self.axis])]


class RevolutePlant(_JointsPlant):
    def __init__(
        self,
        path: Path,
        params: JointParams | None = None,
        angle0_rad: float = 0.0,
        lever_m: float = LEVER_M,
        stops: bool = True,
    ) -> None:
        self.path, self.lever_m = path, lever_m
        hw = _hardware(params or revolute_params(lever_m=lever_m), stops)
        self.joints = (BilateralJoint(hw, angle0_rad),)

    def _hand(self, t: float) -> list[tuple[float, float]]:
        p, v = self.path(t)
        a = math.atan2(p[1], p[0])
        x = self.joints[0].x_link  # the branch of atan2 nearest the link
        a += 2.0 * math.pi * round((x - a) / (2.0 * math.pi))
        r2 = p[0] * p[0] + p[1] * p[1]
        w = (p[0] * v[1] - p[1] * v[0]) / r2 if r2 > 0.0 else 0.0
        return [(a, w)]


class ThreePPlant(_JointsPlant):
    def __init__(
        self,
        path: Path,
        params: JointParams | None = None,
        tip0_m: Vec3 = (0.0, 0.0, 0.0),
        stops: bool = True,
    ) -> None:
        self.path = path
        self.device = ThreePrismatic(_hardware(params or prismatic_params(), stops), tip_m=tip0_m)
        self.joints = self.device.axes

    def _hand(self, t: float) -> list[tuple[float, float]]:
        p, v = self.path(t)
        return [(p[i], v[i]) for i in range(3)]


#: the RRR discs: the prismatic joint's hardware on the revolute lever.
_R2 = LEVER_M * LEVER_M
RRR_SERVO_K = 7142.0 * _R2  # N m/rad
RRR_BRAKE_K = 2e5 * _R2  # N m/rad
RRR_SERVO_MAX_NM = 10.0 * LEVER_M
RRR_BRAKE_HOLD_NM = 50.0 * LEVER_M


class RRRPlant:
    """The RRR arm with quasi-static contact discs (see the module docstring)."""

    n_joints = 3

    def __init__(
        self,
        path: Path,
        q0_rad: Vec3,
        params: RRRDynamicsParams | None = None,
        delta_rad: float = math.radians(5.0),
        theta_rad: float = math.radians(40.0),
    ) -> None:
        self.params = params or RRRDynamicsParams(arm=RRRArm())
        self.arm = RRRArmDynamics(self.params, q0_rad)
        self.path = path
        self.arm.set_intent(path)
        self.faces = ((delta_rad, theta_rad - delta_rad),) * 3
        mid = 0.5 * theta_rad
        self._carrier = np.array(q0_rad, dtype=float) - mid
        self._braked = np.zeros(3, dtype=bool)
        k_c = self.params.stop_stiffness_n_m_per_rad
        self.k_free = k_c * RRR_SERVO_K / (k_c + RRR_SERVO_K)
        self.k_braked = k_c * RRR_BRAKE_K / (k_c + RRR_BRAKE_K)
        self._parked = False
        self.overloads = 0
        self.brake_slips = 0
        self._exchanged = 0.0
        self._place()

    @property
    def t_s(self) -> float:
        return self.arm.t_s

    def q(self) -> tuple[float, ...]:
        return self.arm.q

    def carriers(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self._carrier)

    def _apply(self) -> None:
        """Set the arm's stops and their stiffness (a stop moved, or stiffened,
        under contact moves stored energy: the stops' work, counted exchanged)."""
        w0 = self.arm.work_stops
        self._place()
        self._exchanged += abs(self.arm.work_stops - w0)

    def _place(self) -> None:
        k = np.where(self._braked, self.k_braked, self.k_free)
        self.arm.set_stop_stiffness(tuple(k))
        if self._parked:
            self.arm.set_stops((-math.inf,) * 3, (math.inf,) * 3)
            return
        lo = tuple(self._carrier[i] + self.faces[i][0] for i in range(3))
        hi = tuple(self._carrier[i] + self.faces[i][1] for i in range(3))
        self.arm.set_stops(lo, hi)

    def set_targets(self, g: Sequence[float]) -> None:
        vals = np.array([float(v) for v in g])
        if vals.shape != (3,) or not np.all(np.isfinite(vals)):
            raise ValueError(f"carrier targets: three finite angles, got {g!r}")
        # a braked disc does not follow its target
        self._carrier = np.where(self._braked, self._carrier, vals)
        self._parked = False
        self._apply()

    def set_brakes(self, engaged: Sequence[bool]) -> None:
        self._braked = np.array([bool(e) for e in engaged])
        self._apply()

    def set_link_forces(self, f: Sequence[float]) -> None:
        self.arm.set_motor_torque(tuple(float(v) for v in f))  # type: ignore[arg-type]

    def park(self) -> None:
        self._parked = True
        self._apply()

    def _work(self) -> float:
        a = self.arm
        return a.work_hand + a.work_motor + a.work_stops

    def advance(self, t_end_s: float) -> None:
        w0 = self._work()
        self.arm.advance(t_end_s)
        self._exchanged += abs(self._work() - w0)
        torque = np.abs(self.arm.stop_torque())
        slipped = self._braked & (torque > RRR_BRAKE_HOLD_NM)
        if slipped.any():
            self.brake_slips += int(slipped.sum())
            self._braked = self._braked & ~slipped
            self._apply()
        self.overloads += int(np.sum(~self._braked & (torque > RRR_SERVO_MAX_NM)))

    def stop_contacts(self) -> int:
        return sum(1 for _, _, tag in self.arm.contact_log if tag != "loss")

    @property
    def energy(self) -> tuple[float, float]:
        return self.arm.energy_imbalance(), self._exchanged

    @property
    def n_events(self) -> int:
        return self.arm.n_events

    @property
    def sticks(self) -> int:
        return self.arm.sticks

    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.arm.y)))
