"""3-D pre-contact geometry: rigid planes and boxes, the analog (dx, dy, dz)
pre-contact and DECAFF-B's bounding cube and sphere (the source's 3P case).

Rules of this module: pure geometry in plain floats (metres), no I/O, no
numpy, importable by the display and the device side alike. Shapes are
frozen dataclasses; every query is finite for finite input and raises
``ValueError`` naming the argument for a non-finite point.

Sign conventions (one for every shape):

* ``signed_distance_m(p)``: > 0 outside the solid (free space), < 0 inside,
  0 on the surface;
* ``displacement_m(p)``: the vector from ``p`` to the nearest surface point
  (the analog pre-contact ``(dx, dy, dz)``): its length is
  ``abs(signed_distance_m(p))``; outside it points into the solid, inside out
  of it;
* ``ray_distance_m(p, axis, sign)``: how far ``p`` may move along ``sign *
  e_axis`` before touching the solid (``inf``: never; 0 when already inside):
  the per-axis pre-contact distance of a prismatic joint, ``dx_A`` (sign +1)
  or ``dx_B`` (sign -1) of eqs. 5.10, 5.11;
* ``intersects_aabb(lo, hi)``: the solid meets the axis-aligned box
  ``lo..hi`` (closed sets: touching counts).

DECAFF-B's zones about the tip ``p``: the bounding cube of dimensions
``(2dx, 2dy, 2dz)`` (:func:`cube_zone_hit`) and the bounding sphere of
radius ``r = (dx^2 + dy^2 + dz^2)^0.5`` (:func:`sphere_zone_hit`). The cube
with half-sides ``r`` contains the sphere of radius ``r``, so a sphere hit
implies that cube's hit. Per joint, :func:`cube_zone_flags` splits the cube
into the half on each side of each axis (``x >= p_x`` and ``x <= p_x``,
full width on the other axes): the flag a bilateral DECAFF-B joint needs in
each direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

__all__ = [
    "Box",
    "Plane",
    "Shape",
    "axis_precontact_m",
    "cube_zone_flags",
    "cube_zone_hit",
    "nearest",
    "sphere_zone_hit",
]

Vec3 = tuple[float, float, float]


def _vec(name: str, v: object) -> Vec3:
    try:
        x, y, z = (float(c) for c in v)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be three numbers, got {v!r}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name} must be finite, got {(x, y, z)!r}")
    return (x, y, z)


def _axis(axis: int, sign: int) -> None:
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis!r}")
    if sign not in (1, -1):
        raise ValueError(f"sign must be +1 or -1, got {sign!r}")


class Shape(Protocol):
    """What every rigid 3-D shape answers (see the module's sign conventions)."""

    def signed_distance_m(self, p: Vec3) -> float: ...
    def displacement_m(self, p: Vec3) -> Vec3: ...
    def ray_distance_m(self, p: Vec3, axis: int, sign: int) -> float: ...
    def intersects_aabb(self, lo: Vec3, hi: Vec3) -> bool: ...


@dataclass(frozen=True, slots=True)
class Plane:
    """A rigid half-space: solid where ``(p - point_m) . normal < 0``;
    ``normal`` (any length, stored unit) points into free space."""

    point_m: Vec3
    normal: Vec3

    def __post_init__(self) -> None:
        point = _vec("Plane.point_m", self.point_m)
        n = _vec("Plane.normal", self.normal)
        length = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        if not (length > 1e-12 and math.isfinite(length)):
            raise ValueError(f"Plane.normal must be a non-zero vector, got {self.normal!r}")
        object.__setattr__(self, "point_m", point)
        object.__setattr__(self, "normal", (n[0] / length, n[1] / length, n[2] / length))

    def signed_distance_m(self, p: Vec3) -> float:
        x = _vec("p", p)
        n, c = self.normal, self.point_m
        return (x[0] - c[0]) * n[0] + (x[1] - c[1]) * n[1] + (x[2] - c[2]) * n[2]

    def displacement_m(self, p: Vec3) -> Vec3:
        s = self.signed_distance_m(p)
        n = self.normal
        return (-s * n[0], -s * n[1], -s * n[2])

    def ray_distance_m(self, p: Vec3, axis: int, sign: int) -> float:
        _axis(axis, sign)
        s = self.signed_distance_m(p)
        if s <= 0.0:
            return 0.0
        closing = -sign * self.normal[axis]  # rate the distance falls per metre moved
        return s / closing if closing > 0.0 else math.inf

    def intersects_aabb(self, lo: Vec3, hi: Vec3) -> bool:
        lo, hi = _vec("lo", lo), _vec("hi", hi)
        n = self.normal
        # the box's corner deepest along -normal (the support point)
        corner = tuple(lo[i] if n[i] > 0.0 else hi[i] for i in range(3))
        return self.signed_distance_m(corner) <= 0.0  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True)
class Box:
    """A rigid axis-aligned box, centre ``center_m``, half-sides ``half_m`` (> 0)."""

    center_m: Vec3
    half_m: Vec3

    def __post_init__(self) -> None:
        c = _vec("Box.center_m", self.center_m)
        h = _vec("Box.half_m", self.half_m)
        if min(h) <= 0.0:
            raise ValueError(f"Box.half_m must be positive on every axis, got {h!r}")
        object.__setattr__(self, "center_m", c)
        object.__setattr__(self, "half_m", h)

    @property
    def lo(self) -> Vec3:
        return tuple(self.center_m[i] - self.half_m[i] for i in range(3))  # type: ignore[return-value]

    @property
    def hi(self) -> Vec3:
        return tuple(self.center_m[i] + self.half_m[i] for i in range(3))  # type: ignore[return-value]

    def _q(self, p: Vec3) -> Vec3:
        x = _vec("p", p)
        return tuple(abs(x[i] - self.center_m[i]) - self.half_m[i] for i in range(3))  # type: ignore[return-value]

    def signed_distance_m(self, p: Vec3) -> float:
        q = self._q(p)
        outside = math.sqrt(sum(max(v, 0.0) ** 2 for v in q))
        return outside + min(max(q), 0.0)

    def displacement_m(self, p: Vec3) -> Vec3:
        x = _vec("p", p)
        lo, hi = self.lo, self.hi
        q = self._q(x)
        if max(q) > 0.0:  # outside: clamp onto the box
            return tuple(min(max(x[i], lo[i]), hi[i]) - x[i] for i in range(3))  # type: ignore[return-value]
        # inside: out through the nearest face (the largest q, the smallest depth)
        i = max(range(3), key=lambda k: q[k])
        out = [0.0, 0.0, 0.0]
        out[i] = (hi[i] - x[i]) if x[i] >= self.center_m[i] else (lo[i] - x[i])
        return (out[0], out[1], out[2])

    def ray_distance_m(self, p: Vec3, axis: int, sign: int) -> float:
        _axis(axis, sign)
        x = _vec("p", p)
        if self.signed_distance_m(x) <= 0.0:
            return 0.0
        lo, hi = self.lo, self.hi
        for k in range(3):  # the ray keeps the other coordinates: they must lie in the slab
            if k != axis and not lo[k] <= x[k] <= hi[k]:
                return math.inf
        face = lo[axis] if sign > 0 else hi[axis]
        gap = sign * (face - x[axis])
        return gap if gap >= 0.0 else math.inf

    def intersects_aabb(self, lo: Vec3, hi: Vec3) -> bool:
        lo, hi = _vec("lo", lo), _vec("hi", hi)
        blo, bhi = self.lo, self.hi
        return all(lo[i] <= bhi[i] and blo[i] <= hi[i] for i in range(3))


def nearest(shapes: tuple[Shape, ...] | list[Shape], p: Vec3) -> Shape | None:
    """The shape with the smallest signed distance from ``p`` (None for none)."""
    best: Shape | None = None
    best_d = math.inf
    for s in shapes:
        d = s.signed_distance_m(p)
        if best is None or d < best_d:
            best, best_d = s, d
    return best


def axis_precontact_m(shapes: tuple[Shape, ...] | list[Shape], p: Vec3) -> tuple[Vec3, Vec3]:
    """Per axis, the analog pre-contact distances ``(upper, lower)``: how far
    ``p`` may move along ``+e_i`` and ``-e_i`` before meeting any shape
    (``inf``: nothing that way; 0 inside). Returns ``(upper_xyz, lower_xyz)``."""
    up = [math.inf] * 3
    down = [math.inf] * 3
    for s in shapes:
        for i in range(3):
            up[i] = min(up[i], s.ray_distance_m(p, i, 1))
            down[i] = min(down[i], s.ray_distance_m(p, i, -1))
    return (up[0], up[1], up[2]), (down[0], down[1], down[2])


def _zone_sides(name: str, half_m: Vec3) -> Vec3:
    h = _vec(name, half_m)
    if min(h) < 0.0:
        raise ValueError(f"{name} must be >= 0 on every axis, got {h!r}")
    return h


def cube_zone_hit(shapes: tuple[Shape, ...] | list[Shape], p: Vec3, half_m: Vec3) -> bool:
    """DECAFF-B's bounding cube: any shape meets the box ``p +- half_m``
    (dimensions ``(2dx, 2dy, 2dz)``)."""
    x = _vec("p", p)
    h = _zone_sides("half_m", half_m)
    lo = (x[0] - h[0], x[1] - h[1], x[2] - h[2])
    hi = (x[0] + h[0], x[1] + h[1], x[2] + h[2])
    return any(s.intersects_aabb(lo, hi) for s in shapes)


def sphere_zone_hit(shapes: tuple[Shape, ...] | list[Shape], p: Vec3, radius_m: float) -> bool:
    """DECAFF-B's bounding sphere: any shape within ``radius_m`` of ``p``."""
    if not (math.isfinite(radius_m) and radius_m >= 0.0):
        raise ValueError(f"radius_m must be finite and >= 0, got {radius_m!r}")
    return any(s.signed_distance_m(p) <= radius_m for s in shapes)


def cube_zone_flags(
    shapes: tuple[Shape, ...] | list[Shape], p: Vec3, half_m: Vec3
) -> tuple[tuple[bool, bool], tuple[bool, bool], tuple[bool, bool]]:
    """Per axis ``(upper, lower)``: any shape meets the half of the bounding
    cube on that side (``x_i`` from ``p_i`` to ``p_i +- half_i``, the full
    cube's width on the other two axes): DECAFF-B's flag per direction."""
    x = _vec("p", p)
    h = _zone_sides("half_m", half_m)
    lo = [x[k] - h[k] for k in range(3)]
    hi = [x[k] + h[k] for k in range(3)]
    flags = []
    for i in range(3):
        up_lo, dn_hi = list(lo), list(hi)
        up_lo[i] = x[i]
        dn_hi[i] = x[i]
        upper = any(s.intersects_aabb(tuple(up_lo), tuple(hi)) for s in shapes)  # type: ignore[arg-type]
        lower = any(s.intersects_aabb(tuple(lo), tuple(dn_hi)) for s in shapes)  # type: ignore[arg-type]
        flags.append((upper, lower))
    return (flags[0], flags[1], flags[2])
