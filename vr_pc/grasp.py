"""The grasp scene: one object (a cylinder or a sphere) that sets each finger's surface angle.

Rules of this module: pure math (no pyglet, no port), SI inside (metres),
millimetres and degrees only at the edges (``--object`` text, messages).

The hand layout
---------------

Every finger bends in its own plane, all planes parallel (x forward from
the knuckles, y up, z across the hand; metres). Finger i's knuckle is at
``base_m`` = (x, y, z) and its knuckle-to-fingertip length is ``length_m``;
its three phalanges follow :mod:`vr_pc.finger_geometry` (each joint bends
beta/3, lengths 0.5 : 0.3 : 0.2 of ``length_m``), extended along +x at
beta = 0 and curling toward -y as beta grows. The thumb (finger 5) is
mirrored: it lies below the palm and curls toward +y, so it closes on the
object from the other side::

        y                index, middle, ring, little: knuckles on y = 0
        ^    knuckle o======o=====o===o tip   (beta = 0: straight out along +x)
        |             \\
        |              \\  beta    .---.
        |               o        /       \\     object: centre (X, Y), radius R
        +---> x          \\      |    +    |    (a cylinder along z, or a sphere)
                          o      \\       /
                                  '---'
              thumb o=====o====o==o           knuckle at (-30, -75) mm, curls up

A finger touches the object when its pad, a band of ``pad_m`` (8 mm, the
finger's half-thickness) around its three phalanges, first meets the
object's outline in the finger's plane: for a cylinder (axis along z) the
circle of radius R about (X, Y) in every plane; for a sphere centred at
(X, Y, 0) the circle of radius sqrt(R**2 - z**2) in the plane of a finger at
lateral offset z (a finger beside the sphere, |z| >= R, never touches it).
The surface angle of finger i is the smallest beta in 0..180 deg at which
it touches: found on a 0.5 deg scan and refined by bisection to 1e-6 deg.
A larger object (same centre) contains the smaller one, so it is touched
first: the angle never increases with R.

An object the extended finger already touches (beta 0), or one a finger
cannot reach by 180 deg, is an error naming the finger (:class:`GraspError`).

The contact law itself is unchanged: each finger's surface is a
:class:`~vr_pc.contact_model.Surface` at that angle, with the contact model's
single-radius penetration ``x = r * radians(beta - s)`` (the device's r).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from protocol import MAX_FINGERS

from .finger_geometry import finger_points, phalanx_lengths_m

__all__ = [
    "DEFAULT_CENTRE_MM",
    "HAND",
    "FingerLayout",
    "GraspError",
    "GraspObject",
    "finger_frame_circle",
    "parse_object",
    "surface_angle_deg",
    "surface_angles_deg",
]

Point = tuple[float, float]


class GraspError(ValueError):
    """The object cannot be grasped as placed (the message names the finger).

    ``kind`` says why: ``"overlap"`` (the straight finger already touches it),
    ``"unreachable"`` (the fully bent finger stays outside) or ``"beside"``
    (the finger's plane misses the sphere).
    """

    def __init__(self, message: str, kind: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True, slots=True)
class FingerLayout:
    """One finger of the hand layout (see the module docstring).

    Attributes:
        name: "index", ... (for messages and the HUD).
        base_m: the knuckle (x, y, z), m.
        length_m: knuckle-to-fingertip length, m.
        mirrored: curls toward +y (the thumb) instead of -y.
        pad_m: the pad's thickness around the phalanges, m.
    """

    name: str
    base_m: tuple[float, float, float]
    length_m: float
    mirrored: bool = False
    pad_m: float = 0.008


#: The hand, finger 1 first: four fingers side by side on the knuckle line, and the
#: thumb below the palm, opposed. An N-finger hand uses the first N.
HAND: tuple[FingerLayout, ...] = (
    FingerLayout("index", (0.000, 0.0, 0.025), 0.080),
    FingerLayout("middle", (0.004, 0.0, 0.008), 0.088),
    FingerLayout("ring", (0.000, 0.0, -0.010), 0.082),
    FingerLayout("little", (-0.008, 0.0, -0.027), 0.066),
    FingerLayout("thumb", (-0.030, -0.110, 0.0), 0.075, mirrored=True),
)
assert len(HAND) == MAX_FINGERS

#: Where the object sits when ``--object`` names no centre: in front of the palm,
#: between the fingers and the thumb, mm.
DEFAULT_CENTRE_MM = (30.0, -50.0)
#: Radius limits, mm: from a pencil-thin rod to a ball the hand cannot close on.
RADIUS_MIN_MM, RADIUS_MAX_MM = 1.0, 300.0
#: Centre coordinate limits, mm.
CENTRE_MAX_MM = 500.0
#: The scan step and the bisection's tolerance, deg.
SCAN_STEP_DEG = 0.5
TOLERANCE_DEG = 1e-6

SHAPES = ("cylinder", "sphere")


@dataclass(frozen=True, slots=True)
class GraspObject:
    """A cylinder (axis along z) or a sphere, centre (x, y) in the finger plane, m."""

    shape: str
    radius_m: float
    centre_m: Point

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"object shape must be one of {', '.join(SHAPES)}, got {self.shape!r}")
        r_mm = self.radius_m * 1e3
        if not (math.isfinite(r_mm) and RADIUS_MIN_MM <= r_mm <= RADIUS_MAX_MM):
            raise ValueError(
                f"object radius must be {RADIUS_MIN_MM:g}..{RADIUS_MAX_MM:g} mm, got {r_mm!r} mm"
            )
        for name, v in zip("XY", self.centre_m, strict=True):
            mm = v * 1e3
            if not (math.isfinite(mm) and abs(mm) <= CENTRE_MAX_MM):
                raise ValueError(
                    f"object centre {name} must be within ±{CENTRE_MAX_MM:g} mm, got {mm!r} mm"
                )

    def describe(self) -> str:
        x, y = (v * 1e3 for v in self.centre_m)
        return f"{self.shape}:{self.radius_m * 1e3:g}@{x:g},{y:g}"


_OBJECT = re.compile(r"^\s*(?P<shape>[a-z]+)\s*:\s*(?P<r>[^@]+?)\s*(?:@(?P<xy>.*))?$")


def parse_object(text: str) -> GraspObject:
    """``cylinder:R_MM[@X,Y]`` or ``sphere:R_MM[@X,Y]`` (mm) -> the object.

    Raises ValueError with one line naming ``--object`` and what is wrong.
    """
    m = _OBJECT.match(text.lower())
    if m is None:
        raise ValueError(
            f"--object {text!r} is not SHAPE:R_MM[@X,Y] (e.g. cylinder:30 or sphere:35@45,-40)"
        )
    if m["shape"] not in SHAPES:
        raise ValueError(f"--object: shape {m['shape']!r} is not one of {', '.join(SHAPES)}")

    def number(what: str, raw: str) -> float:
        try:
            x = float(raw)
        except ValueError:
            raise ValueError(f"--object: {what} {raw.strip()!r} is not a number") from None
        if not math.isfinite(x):
            raise ValueError(f"--object: {what} {raw.strip()!r} is not a finite number")
        return x

    r_mm = number("radius", m["r"])
    if not RADIUS_MIN_MM <= r_mm <= RADIUS_MAX_MM:
        raise ValueError(
            f"--object: radius {r_mm:g} mm is out of range {RADIUS_MIN_MM:g}..{RADIUS_MAX_MM:g} mm"
        )
    cx, cy = DEFAULT_CENTRE_MM
    if m["xy"] is not None:
        parts = m["xy"].split(",")
        if len(parts) != 2:
            raise ValueError(f"--object: centre {m['xy']!r} is not X,Y (mm)")
        cx, cy = number("centre X", parts[0]), number("centre Y", parts[1])
        for name, v in (("X", cx), ("Y", cy)):
            if abs(v) > CENTRE_MAX_MM:
                raise ValueError(
                    f"--object: centre {name} {v:g} mm is out of range ±{CENTRE_MAX_MM:g} mm"
                )
    return GraspObject(m["shape"], r_mm * 1e-3, (cx * 1e-3, cy * 1e-3))


# -- geometry ---------------------------------------------------------------------------


def finger_frame_circle(obj: GraspObject, finger: FingerLayout) -> tuple[Point, float] | None:
    """The object's outline in ``finger``'s own frame (knuckle at the origin, curling
    toward -y): (centre, radius) in m, or None when the finger's plane misses it."""
    bx, by, bz = finger.base_m
    if obj.shape == "cylinder":
        radius = obj.radius_m
    else:
        if abs(bz) >= obj.radius_m:
            return None
        radius = math.sqrt(obj.radius_m**2 - bz**2)
    dx, dy = obj.centre_m[0] - bx, obj.centre_m[1] - by
    return ((dx, -dy if finger.mirrored else dy), radius)


def _segment_distance(p: Point, a: Point, b: Point) -> float:
    ax, ay = a
    vx, vy = b[0] - ax, b[1] - ay
    wx, wy = p[0] - ax, p[1] - ay
    vv = vx * vx + vy * vy
    t = 0.0 if vv == 0 else min(max((wx * vx + wy * vy) / vv, 0.0), 1.0)
    return math.hypot(wx - t * vx, wy - t * vy)


def _gap_m(beta_deg: float, centre: Point, radius: float, finger: FingerLayout) -> float:
    """Distance from the finger's pad to the outline (m, <= 0: touching or inside)."""
    pts = finger_points(beta_deg, phalanx_lengths_m(finger.length_m))
    d = min(_segment_distance(centre, pts[k], pts[k + 1]) for k in range(3))
    return d - finger.pad_m - radius


def surface_angle_deg(obj: GraspObject, finger: FingerLayout, number: int = 0) -> float:
    """The smallest beta (deg, 0..180) at which ``finger`` touches ``obj``.

    ``number`` (1-based) names the finger in errors. Raises :class:`GraspError`.
    """
    who = f"finger {number} ({finger.name})" if number else f"the {finger.name} finger"
    circle = finger_frame_circle(obj, finger)
    if circle is None:
        raise GraspError(
            f"{who} is beside the object {obj.describe()} (its plane, "
            f"{finger.base_m[2] * 1e3:g} mm from the centre, misses the sphere): make the "
            "sphere larger",
            "beside",
        )
    centre, radius = circle
    steps = round(180.0 / SCAN_STEP_DEG)
    gaps = [_gap_m(k * SCAN_STEP_DEG, centre, radius, finger) for k in range(steps + 1)]
    if gaps[0] <= 0:
        raise GraspError(
            f"the object {obj.describe()} overlaps {who} when it is straight (beta 0): "
            "move the object away from the hand or make it smaller",
            "overlap",
        )
    hit = next((k for k, g in enumerate(gaps) if g <= 0), None)
    if hit is None:
        raise GraspError(
            f"{who} cannot reach the object {obj.describe()}: fully bent it stays "
            f"{min(gaps) * 1e3:.1f} mm away; move the object closer or make it larger",
            "unreachable",
        )
    lo, hi = (hit - 1) * SCAN_STEP_DEG, hit * SCAN_STEP_DEG
    while hi - lo > TOLERANCE_DEG:
        mid = 0.5 * (lo + hi)
        if _gap_m(mid, centre, radius, finger) <= 0:
            hi = mid
        else:
            lo = mid
    return hi


def surface_angles_deg(
    obj: GraspObject, fingers: int, hand: Sequence[FingerLayout] = HAND
) -> tuple[float, ...]:
    """Each of the first ``fingers`` fingers' surface angle (deg), finger 1 first."""
    if not 1 <= fingers <= len(hand):
        raise ValueError(f"a hand has 1..{len(hand)} fingers, got {fingers}")
    return tuple(surface_angle_deg(obj, hand[i], i + 1) for i in range(fingers))
