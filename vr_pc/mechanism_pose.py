"""The four multi-DOF mechanisms as the display sees them: joint values to the
chain of joint points, and a default scene (a rigid wall and a box) for each.

Rules of this module: pure (no pyglet, no I/O), SI inside (metres, radians).
The chain is what the mechanism view draws, base to tip, in metres in the
device frame (x forward, y left, z up):

* ``prismatic``: one joint ``x`` (m), a pointer on a rail along x through the
  origin: the chain is the tip ``(x, 0, 0)`` alone;
* ``3p``: three prismatic joints ``x, y, z`` (m): the tip ``(x, y, z)`` alone;
* ``revolute``: one joint ``theta`` (rad) about the vertical axis, a lever of
  ``LEVER_M`` (the revolute joint's lever of the simulation): base and tip;
* ``rrr``: the Phantom-like arm, ``beta1`` (upper link's elevation),
  ``beta2`` (the forearm's absolute elevation), ``beta3`` (the base's turn
  about the vertical): shoulder, elbow and tip (:func:`kinematics.rrr.forward`).

The default scenes put the wall a little ahead of each mechanism's default
pose and the box on the other side (a bilateral joint meets it going the
other way), both inside the default view box.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from kinematics import zones
from kinematics.rrr import RRRArm, forward
from shared.ranges import Range

__all__ = [
    "LEVER_M",
    "MECHANISMS",
    "JointReading",
    "MechanismSpec",
    "chain_m",
    "default_spec",
    "joints_from_display",
    "precontact_m",
    "readings",
]

Vec3 = tuple[float, float, float]
Surface3 = zones.Plane | zones.Box

#: The revolute joint's lever (m): the simulation's default (simulation.mechanisms.bilateral;
#: not imported: the display does not load the simulation; a test keeps the two equal).
LEVER_M = 0.08
#: The RRR arm drawn: the kinematics' default links (0.14 m and 0.14 m).
ARM = RRRArm()

MECHANISMS = ("prismatic", "revolute", "3p", "rrr")


@dataclass(frozen=True, slots=True)
class JointReading:
    """One joint's value in SI: ``unit`` ``"m"`` (shown in mm) or ``"rad"`` (shown in deg)."""

    name: str
    value: float
    unit: str

    def __post_init__(self) -> None:
        if self.unit not in ("m", "rad"):
            raise ValueError(f"JointReading.unit must be 'm' or 'rad', got {self.unit!r}")
        if not (isinstance(self.value, int | float) and math.isfinite(self.value)):
            raise ValueError(f"joint {self.name} must be finite, got {self.value!r}")

    def label(self) -> str:
        """``x 12.0 mm`` or ``beta1 35.0 deg``."""
        if self.unit == "m":
            return f"{self.name} {self.value * 1e3:.1f} mm"
        return f"{self.name} {math.degrees(self.value):.1f} deg"


@dataclass(frozen=True, slots=True)
class MechanismSpec:
    """A mechanism's joints, the range each accepts at the edge (display units: mm or
    deg), its default pose and scene, and the view box the display shows (m)."""

    name: str
    joint_names: tuple[str, ...]
    units: tuple[str, ...]  # "m" or "rad" per joint
    edge_ranges: tuple[Range, ...]  # per joint, in mm or deg
    default_pose: tuple[float, ...]  # SI
    surfaces: tuple[Surface3, ...]
    view_lo_m: Vec3
    view_hi_m: Vec3


def _deg(*values: float) -> tuple[float, ...]:
    return tuple(math.radians(v) for v in values)


_SPECS: dict[str, MechanismSpec] = {
    "prismatic": MechanismSpec(
        "prismatic", ("x",), ("m",), (Range(-60, 60, "mm"),), (0.02,),
        (
            zones.Plane((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0)),
            zones.Box((-0.045, 0.0, 0.0), (0.01, 0.02, 0.02)),
        ),
        (-0.07, -0.07, -0.07), (0.07, 0.07, 0.07),
    ),
    "revolute": MechanismSpec(
        "revolute", ("theta",), ("rad",), (Range(-180, 180, "deg"),), _deg(20.0),
        (
            zones.Plane((0.0, 0.06, 0.0), (0.0, -1.0, 0.0)),
            zones.Box((0.06, -0.05, 0.0), (0.015, 0.015, 0.02)),
        ),
        (-0.1, -0.1, -0.1), (0.1, 0.1, 0.1),
    ),
    "3p": MechanismSpec(
        "3p", ("x", "y", "z"), ("m", "m", "m"), (Range(-100, 100, "mm"),) * 3,
        (0.025, 0.005, 0.0),
        (
            zones.Plane((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0)),
            zones.Box((-0.02, 0.035, -0.01), (0.015, 0.012, 0.02)),
        ),
        (-0.07, -0.07, -0.07), (0.07, 0.07, 0.07),
    ),
    "rrr": MechanismSpec(
        "rrr", ("beta1", "beta2", "beta3"), ("rad", "rad", "rad"),
        (Range(-90, 90, "deg"), Range(-180, 180, "deg"), Range(-180, 180, "deg")),
        _deg(35.0, -25.0, 20.0),
        (
            zones.Plane((0.24, 0.0, 0.0), (-1.0, 0.0, 0.0)),
            zones.Box((0.17, -0.07, 0.0), (0.03, 0.03, 0.03)),
        ),
        (-0.02, -0.16, -0.12), (0.30, 0.16, 0.20),
    ),
}  # fmt: skip


def default_spec(mechanism: str) -> MechanismSpec:
    """The spec of ``mechanism`` (one of :data:`MECHANISMS`); ValueError otherwise."""
    try:
        return _SPECS[mechanism]
    except KeyError:
        raise ValueError(
            f"mechanism must be one of {', '.join(MECHANISMS)}, got {mechanism!r}"
        ) from None


def _joints(spec: MechanismSpec, joints: Sequence[float]) -> tuple[float, ...]:
    vals = tuple(joints)
    if len(vals) != len(spec.joint_names):
        raise ValueError(
            f"{spec.name} has {len(spec.joint_names)} joint(s) "
            f"({', '.join(spec.joint_names)}), got {len(vals)} value(s)"
        )
    out = []
    for name, v in zip(spec.joint_names, vals, strict=True):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ValueError(f"joint {name} must be a finite number, got {v!r}")
        out.append(float(v))
    return tuple(out)


def chain_m(mechanism: str, joints: Sequence[float]) -> tuple[Vec3, ...]:
    """The joint points base..tip (m) of ``mechanism`` at ``joints`` (SI)."""
    spec = default_spec(mechanism)
    q = _joints(spec, joints)
    if mechanism == "prismatic":
        return ((q[0], 0.0, 0.0),)
    if mechanism == "3p":
        return ((q[0], q[1], q[2]),)
    if mechanism == "revolute":
        return ((0.0, 0.0, 0.0), (LEVER_M * math.cos(q[0]), LEVER_M * math.sin(q[0]), 0.0))
    b1, _, b3 = q
    r1 = ARM.upper_m
    elbow = (r1 * math.cos(b1) * math.cos(b3), r1 * math.cos(b1) * math.sin(b3), r1 * math.sin(b1))
    return ((0.0, 0.0, 0.0), elbow, forward(ARM, (q[0], q[1], q[2])))


def readings(mechanism: str, joints: Sequence[float]) -> tuple[JointReading, ...]:
    """The joints as :class:`JointReading` (for the HUD)."""
    spec = default_spec(mechanism)
    q = _joints(spec, joints)
    return tuple(
        JointReading(n, v, u) for n, v, u in zip(spec.joint_names, q, spec.units, strict=True)
    )


def joints_from_display(
    mechanism: str, values: Sequence[object], flag: str = "--pose"
) -> tuple[float, ...]:
    """Joint values typed at the edge (mm for positions, deg for angles), checked against
    each joint's range, to SI. ValueError naming ``flag`` and the joint."""
    spec = default_spec(mechanism)
    vals = list(values)
    if len(vals) != len(spec.joint_names):
        raise ValueError(
            f"{flag}: {spec.name} takes {len(spec.joint_names)} value(s) "
            f"({', '.join(spec.joint_names)}), got {len(vals)}"
        )
    out = []
    for name, unit, rng, v in zip(
        spec.joint_names, spec.units, spec.edge_ranges, vals, strict=True
    ):
        if isinstance(v, str) and not v.strip():
            raise ValueError(f"{flag} {name} is empty; expected {rng.describe()}")
        x = rng.check(f"{flag} {name}", v)
        out.append(x * 1e-3 if unit == "m" else math.radians(x))
    return tuple(out)


def precontact_m(surfaces: Sequence[Surface3], tip_m: Vec3) -> Vec3:
    """The analog pre-contact ``(dx, dy, dz)`` (m): from the tip to the nearest point of the
    nearest surface (:func:`kinematics.zones.nearest`); zero with no surfaces."""
    near = zones.nearest(tuple(surfaces), tip_m)
    if near is None:
        return (0.0, 0.0, 0.0)
    return near.displacement_m(tip_m)
