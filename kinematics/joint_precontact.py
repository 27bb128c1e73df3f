"""Per-joint pre-contact from 3-D shapes: what the display sends each joint
(eqs. 5.10-5.13 per joint), for the four mechanisms of
:mod:`kinematics.mechanisms`.

Rules of this module: pure (floats, no I/O); the display's computation,
importable by either side. Every distance is in the joint's own unit (m or
rad), each measured in its own direction: ``upper[i]`` how far joint ``i``
may move toward higher coordinates before the tip meets a shape, ``lower[i]``
toward lower ones; ``inf``: nothing that way.

**Analog (DECAFF-A).** With the tip outside every shape:

* the prismatic joint: the exact ray distance along its axis
  (:meth:`kinematics.zones.Plane.ray_distance_m`);
* the 3P device: the components of the displacement ``(dx, dy, dz)`` from
  the tip to the nearest surface point, one per axis (the source's
  ``(dx_A, dy_A, dz_A)``, whose length is its bounding sphere's radius):
  each axis stops where the nearest point is, so a slanted wall is met at
  that point (per-axis ray distances would let each axis run to its own
  ray's end and the tip through the wall);
* the revolute joint: the arc the tip sweeps before it meets a shape,
  marched in ``ARC_STEP_RAD`` steps out to ``arc_max_rad`` and bisected to
  1e-12 rad (a shape thinner than the lever times the step can be missed);
* the RRR arm: the nearest surface point's displacement ``(dx, dy, dz)``
  solved for the joint angles (eqs. 5.24-5.30, here the exact solver:
  :class:`kinematics.precontact.ExactSolver`).

For the 3P and RRR, ``alpha_i > 0`` is joint ``i``'s upper distance, ``< 0``
its lower one; a joint whose share of the displacement, ``abs(alpha_i)
|J_i|``, is under ``RELEVANT_SHARE`` of its length is not stopped (``inf``
both ways: it moves the tip along the surface, and a numerically tiny alpha
would freeze it); for the RRR, a target out of reach means nothing to stop.

With the tip inside (or on) a shape, the nearest shape's outward normal
``n`` decides: a joint whose motion ``J_i . n`` drives the tip deeper gets 0
that way and ``inf`` the other.

**Binary (DECAFF-B).** A zone of ``zone_m`` at the tip: for the one-joint
mechanisms the analog distance (times the lever for the revolute joint)
within ``zone_m`` (the source's bounding box along the path); for the 3P
device and the RRR arm the bounding cube (``2 zone_m`` a side) or sphere
(radius ``zone_m``) hit (:func:`~kinematics.zones.cube_zone_hit`,
:func:`~kinematics.zones.sphere_zone_hit`), flagged on the side of each
joint whose motion ``J_i`` brings the tip toward the nearest point (a joint
moving the tip along the surface, under ``RELEVANT_SHARE`` of its speed
toward it, is not flagged: the cube's half on each side of an axis also
holds objects that axis can never reach). Inside a shape, the side that
drives the tip deeper is flagged, as for the analog distances.

**Traditional.** The tip's penetration ``pen`` past the nearest surface and
that joint's share ``c_i = J_i . n``: a depth ``abs(c_i) pen`` on the side
the solid lies (the per-joint spring ``K abs(c_i) pen`` is the joint torque
``J^T F`` of the tip force ``F = K pen n``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .mechanisms import MechanismGeometry, PrismaticGeometry, RevoluteGeometry, ThreePGeometry
from .precontact import ExactSolver, Status
from .zones import Shape, cube_zone_hit, sphere_zone_hit

__all__ = [
    "ARC_STEP_RAD",
    "RELEVANT_SHARE",
    "JointDistances",
    "analog_precontact",
    "nearest_surface",
    "traditional_depths",
    "zone_flags",
]

Vec3 = tuple[float, float, float]
#: the revolute arc search's step (rad): 0.25 deg.
ARC_STEP_RAD = math.radians(0.25)
#: an RRR joint moving the tip less than this share of the displacement is
#: not stopped.
RELEVANT_SHARE = 0.05
INF = math.inf


@dataclass(frozen=True, slots=True)
class JointDistances:
    """Per joint ``(upper, lower)`` distances (joint units, >= 0 or inf)."""

    upper: tuple[float, ...]
    lower: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class NearestSurface:
    """The nearest shape's signed distance (m, > 0 outside), outward normal and
    the displacement from the tip to its surface (m)."""

    signed_distance_m: float
    normal: Vec3
    displacement_m: Vec3


def nearest_surface(shapes: Sequence[Shape], tip: Vec3) -> NearestSurface | None:
    best = None
    for s in shapes:
        d = s.signed_distance_m(tip)
        if best is None or d < best[0]:
            best = (d, s)
    if best is None:
        return None
    d, s = best
    return NearestSurface(d, s.outward_normal(tip), s.displacement_m(tip))


def _columns(geom: MechanismGeometry, q: Sequence[float]) -> list[Vec3]:
    j = geom.jacobian(q)
    return [(j[0][i], j[1][i], j[2][i]) for i in range(geom.n_joints)]


def _dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _inside(geom: MechanismGeometry, q: Sequence[float], n: Vec3) -> JointDistances:
    up, down = [], []
    for col in _columns(geom, q):
        c = _dot(col, n)
        up.append(0.0 if c < -1e-12 else INF)  # moving up drives the tip deeper
        down.append(0.0 if c > 1e-12 else INF)
    return JointDistances(tuple(up), tuple(down))


def _arc(
    shapes: Sequence[Shape], geom: RevoluteGeometry, a0: float, sign: int, arc_max: float
) -> float:
    def sd(phi: float) -> float:
        tip = geom.tip((a0 + sign * phi,))
        return min(s.signed_distance_m(tip) for s in shapes)

    prev = 0.0
    n = max(1, math.ceil(arc_max / ARC_STEP_RAD))
    for k in range(1, n + 1):
        phi = min(arc_max, k * ARC_STEP_RAD)
        if sd(phi) <= 0.0:
            lo, hi = prev, phi
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if sd(mid) <= 0.0:
                    hi = mid
                else:
                    lo = mid
                if hi - lo < 1e-12:
                    break
            return hi
        prev = phi
    return INF


def analog_precontact(
    geom: MechanismGeometry,
    shapes: Sequence[Shape],
    q: Sequence[float],
    *,
    arc_max_rad: float = math.radians(60.0),
    solver: ExactSolver | None = None,
) -> JointDistances:
    """DECAFF-A's per-joint distances (see the module docstring)."""
    n_j = geom.n_joints
    tip = geom.tip(q)
    near = nearest_surface(shapes, tip)
    if near is None:
        return JointDistances((INF,) * n_j, (INF,) * n_j)
    if near.signed_distance_m <= 0.0:
        return _inside(geom, q, near.normal)
    if isinstance(geom, PrismaticGeometry):
        up = min(s.ray_distance_m(tip, geom.axis, 1) for s in shapes)
        down = min(s.ray_distance_m(tip, geom.axis, -1) for s in shapes)
        return JointDistances((up,), (down,))
    if isinstance(geom, ThreePGeometry):
        return _split(near.displacement_m, near.displacement_m, _columns(geom, q))
    if isinstance(geom, RevoluteGeometry):
        (a0,) = q
        return JointDistances(
            (_arc(shapes, geom, a0, 1, arc_max_rad),), (_arc(shapes, geom, a0, -1, arc_max_rad),)
        )
    solver = solver or ExactSolver(geom.arm)
    sol = solver.solve(q, near.displacement_m)
    if sol.status in (Status.UNREACHABLE, Status.INVALID):
        return JointDistances((INF,) * 3, (INF,) * 3)
    return _split(sol.alpha_rad, near.displacement_m, _columns(geom, q))


def _split(alpha: Sequence[float], d: Vec3, columns: list[Vec3]) -> JointDistances:
    """Per joint: ``alpha_i > 0`` up, ``< 0`` down, ``inf`` the other way and
    for a joint whose share ``abs(alpha_i) |J_i|`` of the displacement ``d``
    is under :data:`RELEVANT_SHARE`."""
    length = math.sqrt(_dot(d, d))
    up, down = [], []
    for a, col in zip(alpha, columns, strict=True):
        share = abs(a) * math.sqrt(_dot(col, col))
        if share < RELEVANT_SHARE * length:
            up.append(INF)
            down.append(INF)
        else:
            up.append(a if a > 0.0 else INF)
            down.append(-a if a < 0.0 else INF)
    return JointDistances(tuple(up), tuple(down))


def zone_flags(
    geom: MechanismGeometry,
    shapes: Sequence[Shape],
    q: Sequence[float],
    zone_m: float,
    *,
    kind: str = "cube",
) -> tuple[tuple[bool, ...], tuple[bool, ...]]:
    """DECAFF-B's per-joint ``(upper, lower)`` zone flags (see the module
    docstring); ``kind`` "cube" or "sphere" for the RRR arm."""
    if not (math.isfinite(zone_m) and zone_m > 0.0):
        raise ValueError(f"zone_m must be positive and finite, got {zone_m!r}")
    if kind not in ("cube", "sphere"):
        raise ValueError(f"kind must be 'cube' or 'sphere', got {kind!r}")
    tip = geom.tip(q)
    near = nearest_surface(shapes, tip)
    if near is not None and near.signed_distance_m <= 0.0:
        inside = _inside(geom, q, near.normal)
        return tuple(v == 0.0 for v in inside.upper), tuple(v == 0.0 for v in inside.lower)
    if isinstance(geom, PrismaticGeometry | RevoluteGeometry):
        d = analog_precontact(geom, shapes, q)
        scale = geom.lever_m if isinstance(geom, RevoluteGeometry) else 1.0
        return (d.upper[0] * scale <= zone_m,), (d.lower[0] * scale <= zone_m,)
    hit = (
        cube_zone_hit(list(shapes), tip, (zone_m,) * 3)
        if kind == "cube"
        else sphere_zone_hit(list(shapes), tip, zone_m)
    )
    if not hit or near is None:
        return (False,) * 3, (False,) * 3
    toward = (-near.normal[0], -near.normal[1], -near.normal[2])  # into the solid
    up, down = [], []
    for col in _columns(geom, q):
        c = _dot(col, toward)
        relevant = abs(c) >= RELEVANT_SHARE * math.sqrt(_dot(col, col))
        up.append(relevant and c > 0.0)
        down.append(relevant and c < 0.0)
    return tuple(up), tuple(down)


def traditional_depths(
    geom: MechanismGeometry, shapes: Sequence[Shape], q: Sequence[float]
) -> tuple[tuple[float, ...], tuple[float, ...], float]:
    """Per joint ``(depth_upper, depth_lower)`` for the traditional law, and
    the tip's penetration (m, >= 0); a depth of -1 means no surface that way."""
    n_j = geom.n_joints
    near = nearest_surface(shapes, geom.tip(q))
    if near is None or near.signed_distance_m >= 0.0:
        return (-1.0,) * n_j, (-1.0,) * n_j, 0.0
    pen = -near.signed_distance_m
    up, down = [], []
    for col in _columns(geom, q):
        c = _dot(col, near.normal)
        up.append(-c * pen if c < 0.0 else -1.0)  # the solid lies up: push down
        down.append(c * pen if c > 0.0 else -1.0)
    return tuple(up), tuple(down), pen
