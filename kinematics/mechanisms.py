"""The four DECAFF mechanisms' geometry: tip position and Jacobian from the
joint coordinates (the display's view of the device; pure, floats).

* :class:`PrismaticGeometry` -- one prismatic joint (m) along an axis
  through ``origin_m`` (FIG. 5.3);
* :class:`RevoluteGeometry` -- one revolute joint (rad) about the z axis
  through ``origin_m``, the tip ``lever_m`` out (FIG. 5.4);
* :class:`ThreePGeometry` -- three prismatic joints on x, y, z (m): the tip
  is the joint vector (plus ``origin_m``);
* :class:`RRRGeometry` -- the RRR arm (rad, :mod:`kinematics.rrr`).

Every one answers ``n_joints``, ``unit`` ("m" or "rad" per joint), ``tip(q)``
(m) and ``jacobian(q)`` (3 rows x ``n_joints`` columns: m per joint unit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from .rrr import RRRArm, forward, jacobian

__all__ = [
    "MechanismGeometry",
    "PrismaticGeometry",
    "RRRGeometry",
    "RevoluteGeometry",
    "ThreePGeometry",
]

Vec3 = tuple[float, float, float]


def _q(q: Sequence[float], n: int) -> tuple[float, ...]:
    vals = tuple(float(v) for v in q)
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"q must be {n} finite joint coordinates, got {q!r}")
    return vals


@dataclass(frozen=True, slots=True)
class PrismaticGeometry:
    origin_m: Vec3 = (0.0, 0.0, 0.0)
    axis: int = 0
    n_joints: int = 1
    unit: str = "m"

    def tip(self, q: Sequence[float]) -> Vec3:
        (x,) = _q(q, 1)
        p = list(self.origin_m)
        p[self.axis] += x
        return (p[0], p[1], p[2])

    def jacobian(self, q: Sequence[float]) -> tuple[tuple[float, ...], ...]:
        _q(q, 1)
        return tuple((1.0,) if i == self.axis else (0.0,) for i in range(3))


@dataclass(frozen=True, slots=True)
class RevoluteGeometry:
    lever_m: float = 0.08
    origin_m: Vec3 = (0.0, 0.0, 0.0)
    n_joints: int = 1
    unit: str = "rad"

    def tip(self, q: Sequence[float]) -> Vec3:
        (a,) = _q(q, 1)
        o = self.origin_m
        return (o[0] + self.lever_m * math.cos(a), o[1] + self.lever_m * math.sin(a), o[2])

    def jacobian(self, q: Sequence[float]) -> tuple[tuple[float, ...], ...]:
        (a,) = _q(q, 1)
        return ((-self.lever_m * math.sin(a),), (self.lever_m * math.cos(a),), (0.0,))


@dataclass(frozen=True, slots=True)
class ThreePGeometry:
    origin_m: Vec3 = (0.0, 0.0, 0.0)
    n_joints: int = 3
    unit: str = "m"

    def tip(self, q: Sequence[float]) -> Vec3:
        x = _q(q, 3)
        o = self.origin_m
        return (o[0] + x[0], o[1] + x[1], o[2] + x[2])

    def jacobian(self, q: Sequence[float]) -> tuple[tuple[float, ...], ...]:
        _q(q, 3)
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


@dataclass(frozen=True, slots=True)
class RRRGeometry:
    arm: RRRArm = field(default_factory=RRRArm)
    n_joints: int = 3
    unit: str = "rad"

    def tip(self, q: Sequence[float]) -> Vec3:
        return forward(self.arm, _q(q, 3))  # type: ignore[arg-type]

    def jacobian(self, q: Sequence[float]) -> tuple[tuple[float, ...], ...]:
        return jacobian(self.arm, _q(q, 3))  # type: ignore[arg-type]


MechanismGeometry = PrismaticGeometry | RevoluteGeometry | ThreePGeometry | RRRGeometry
