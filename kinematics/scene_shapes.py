"""A multi-DOF scene's mechanism, start pose and rigid shapes, read from its TOML tables.

Rules of this module: pure (no file I/O, no simulation, no device code), so
the display (:mod:`vr_pc`) and the experiments read the same tables the
same way. Every error is one :class:`ShapeError` line naming the key, the
value and what was expected; the experiments' scene loader turns it into
its own ``SceneError`` with the same text.

What it reads (lengths in millimetres, angles in degrees at this edge; SI
inside):

``[scene] mechanism``
    ``"prismatic"``, ``"revolute"``, ``"3p"`` or ``"rrr"``
    (:data:`MECHANISMS`);
``[start]``
    ``q_mm`` (prismatic: one value; 3p: three) or ``q_deg`` (revolute: one;
    rrr: three), each -1000..1000: the joint coordinates the shapes are
    placed from (:func:`parse_start`);
``[[shape]]``
    one or more: ``kind = "plane"`` with ``point_mm`` and ``normal`` (toward
    free space, non-zero), or ``kind = "box"`` with ``center_mm`` and
    ``half_mm`` (each > 0); every position relative to the start tip
    (:func:`parse_shapes`); the start tip must be in free space.

The display's surface and zone keys of ``[control]`` are stated here once
(:data:`CONTROL_KEYS`): ``zone_mm``, ``zone_kind``,
``wall_stiffness_n_per_m``, ``wall_damping_n_s_per_m``, ``motor_force_max``.

The revolute joint's lever (:data:`REVOLUTE_LEVER_M`, 0.08 m) is the
simulated device's; a test keeps the two equal.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from shared.ranges import Range

from .mechanisms import (
    MechanismGeometry,
    PrismaticGeometry,
    RevoluteGeometry,
    RRRGeometry,
    ThreePGeometry,
)
from .rrr import RRRArm
from .zones import Box, Plane, Shape

__all__ = [
    "ANGULAR",
    "CONTROL_KEYS",
    "MECHANISMS",
    "N_JOINTS",
    "POSITION_RANGE",
    "REVOLUTE_LEVER_M",
    "ShapeError",
    "check_number",
    "expected",
    "geometry",
    "parse_shapes",
    "parse_start",
    "vector",
]

MECHANISMS = ("prismatic", "revolute", "3p", "rrr")
ANGULAR = ("revolute", "rrr")
N_JOINTS = {"prismatic": 1, "revolute": 1, "3p": 3, "rrr": 3}
#: The revolute joint's lever, m (the simulated device's).
REVOLUTE_LEVER_M = 0.08
#: Every position in a shape, mm (relative to the start tip).
POSITION_RANGE = Range(-1000.0, 1000.0, "mm")
#: The [control] keys the display reads (surfaces and zone).
CONTROL_KEYS: dict[str, Any] = {
    "zone_mm": Range(0.0, 1000.0, "mm", lo_open=True),
    "zone_kind": ("cube", "sphere"),
    "wall_stiffness_n_per_m": Range(0.0, 1e8, "N/m"),
    "wall_damping_n_s_per_m": Range(0.0, 1e6, "N s/m"),
    "motor_force_max": Range(0.0, 1e4, "N or N m", lo_open=True),
}


class ShapeError(ValueError):
    """A scene's mechanism, start or shape is invalid; the message says where."""


def expected(where: str, value: Any, what: str) -> ShapeError:
    """The one-line error for a value of the wrong kind (``key = value: expected ...``)."""
    return ShapeError(f"{where} = {value!r}: expected {what}")


def check_number(where: str, value: Any, rng: Range) -> float:
    """``value`` as a number within ``rng``, or a :class:`ShapeError` naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise expected(where, value, f"a number, {rng.describe()}")
    what, x = rng.problem(value)
    if what is not None:
        raise ShapeError(f"{where} = {value!r} {what}: expected {rng.describe()}")
    return float(x)


def vector(where: str, value: Any, n: int, rng: Range) -> tuple[float, ...]:
    """``value`` as a list of ``n`` numbers, each within ``rng``."""
    if not isinstance(value, list) or len(value) != n:
        raise expected(where, value, f"a list of {n} numbers")
    return tuple(check_number(f"{where}[{i}]", v, rng) for i, v in enumerate(value))


def geometry(mechanism: str) -> MechanismGeometry:
    """The geometry of ``mechanism`` (one of :data:`MECHANISMS`) as the scenes place it."""
    if mechanism == "prismatic":
        return PrismaticGeometry()
    if mechanism == "revolute":
        return RevoluteGeometry(REVOLUTE_LEVER_M)
    if mechanism == "3p":
        return ThreePGeometry()
    if mechanism == "rrr":
        return RRRGeometry(RRRArm())
    raise ValueError(f"mechanism must be one of {', '.join(MECHANISMS)}, got {mechanism!r}")


def _table(raw: Mapping[str, Any], name: str, known: tuple[str, ...]) -> Mapping:
    t = raw.get(name, {})
    if not isinstance(t, Mapping):
        raise expected(name, t, "a table")
    for key in t:
        if key not in known:
            raise ShapeError(f"{name}.{key}: unknown key; known: {', '.join(known)}")
    return t


def parse_start(raw: Mapping[str, Any], mechanism: str) -> tuple[float, ...]:
    """The ``[start]`` joint coordinates of a ``mechanism`` scene, SI (m or rad)."""
    angular = mechanism in ANGULAR
    n = N_JOINTS[mechanism]
    unit = "deg" if angular else "mm"
    start = _table(raw, "start", (f"q_{unit}",))
    if f"q_{unit}" not in start:
        other = "q_mm" if angular else "q_deg"
        given = raw.get("start", {})
        hint = f" ({other} is for the other mechanisms)" if other in given else ""
        raise ShapeError(f"start.q_{unit}: missing key; a {mechanism} scene states it{hint}")
    q_edge = vector(f"start.q_{unit}", start[f"q_{unit}"], n, Range(-1000.0, 1000.0, unit))
    return tuple(math.radians(v) if angular else 1e-3 * v for v in q_edge)


def _shape(where: str, t: Any, origin: tuple[float, float, float]) -> Shape:
    if not isinstance(t, Mapping):
        raise expected(where, t, "a table")
    kind = t.get("kind")
    keys = {"plane": ("kind", "point_mm", "normal"), "box": ("kind", "center_mm", "half_mm")}
    if kind not in keys:
        raise expected(f"{where}.kind", kind, "one of 'plane', 'box'")
    for key in t:
        if key not in keys[kind]:
            raise ShapeError(f"{where}.{key}: unknown key; known: {', '.join(keys[kind])}")
    for key in keys[kind]:
        if key not in t:
            raise ShapeError(f"{where}.{key}: missing key; a {kind} states it")
    if kind == "plane":
        p = vector(f"{where}.point_mm", t["point_mm"], 3, POSITION_RANGE)
        n = vector(f"{where}.normal", t["normal"], 3, Range(-1e6, 1e6))
        if math.sqrt(sum(c * c for c in n)) < 1e-9:
            raise expected(f"{where}.normal", t["normal"], "a non-zero vector")
        return Plane(tuple(origin[i] + 1e-3 * p[i] for i in range(3)), n)  # type: ignore[arg-type]
    c = vector(f"{where}.center_mm", t["center_mm"], 3, POSITION_RANGE)
    h = vector(f"{where}.half_mm", t["half_mm"], 3, Range(0.0, 1000.0, "mm", lo_open=True))
    return Box(
        tuple(origin[i] + 1e-3 * c[i] for i in range(3)),  # type: ignore[arg-type]
        tuple(1e-3 * v for v in h),  # type: ignore[arg-type]
    )


def parse_shapes(raw: Mapping[str, Any], origin: tuple[float, float, float]) -> tuple[Shape, ...]:
    """The ``[[shape]]`` tables as absolute shapes (m), placed from the start tip
    ``origin`` (m), which must lie in free space."""
    shapes_raw = raw.get("shape")
    if shapes_raw is None or shapes_raw == []:
        raise ShapeError("[[shape]]: missing; a multi-DOF scene states at least one shape")
    if not isinstance(shapes_raw, list):
        raise expected("shape", shapes_raw, "[[shape]] tables")
    shapes = tuple(_shape(f"shape[{i}]", t, origin) for i, t in enumerate(shapes_raw))
    if min(s.signed_distance_m(origin) for s in shapes) <= 0.0:
        raise ShapeError("[[shape]]: the start tip is inside a shape; start it in free space")
    return shapes
