"""Multi-DOF scene files (``scenes/multidof_*.toml``): a mechanism, rigid 3-D
shapes, a controller and the operator's reach, run in a closed loop.

Rules of this module: a scene is validated completely on load; every error
names the key, the value and what was expected (:class:`SceneError`, the
finger scenes' error, exit code 2 from ``python -m experiments run``).
``--set KEY=VALUE`` overrides apply as for the finger scenes. A scene is a
multi-DOF scene when its ``[scene]`` table names a ``mechanism``.

Tables (angles in degrees and lengths in millimetres or metres at this
edge, as the key names say; SI inside):

``[scene]``   name, description, duration_s, mechanism ("prismatic",
              "revolute", "3p", "rrr"), controller ("decaff-a", "decaff-b",
              "traditional"), brake (true/false), exchange_rate_hz (the
              display's exchange rate S), control_rate_hz (default 1000),
              wire_delay_s (default 2 bytes at 9600 baud)
``[start]``   q_mm (prismatic, 3p: one or three values) or q_deg (revolute,
              rrr): the joint coordinates at t = 0
``[operator]`` goal_mm: the hand's intended tip displacement from the start
              tip (three values, mm), reached along a smooth (C1) path in
              approach_s seconds, then held
``[control]`` (optional) alpha_star, alpha_max, trailing_margin,
              brake_epsilon (``*_mm`` for prismatic and 3p joints, ``*_deg``
              for revolute and rrr joints), zone_mm (DECAFF-B's zone at the
              tip), zone_kind ("cube", "sphere"), wall_stiffness_n_per_m,
              wall_damping_n_s_per_m (traditional's surface), motor_force_max
              (N for prismatic joints, N m for revolute ones)
``[[shape]]`` one or more: kind = "plane" with point_mm and normal (toward
              free space), or kind = "box" with center_mm and half_mm; every
              position relative to the start tip

Who reads it: ``python -m experiments run`` (:mod:`experiments.multidof_loop`
runs the scene in simulated time) and ``haptic-pc --mechanism`` (the live
device side: its mechanism, ``[start]``, ``[operator]`` and ``[control]``;
:meth:`MultidofScene.build_plant` is the simulated device's plant).
:class:`LoopConfig` is the scene's controller and timing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from kinematics import scene_shapes
from kinematics.mechanisms import MechanismGeometry
from kinematics.scene_shapes import ANGULAR, CONTROL_KEYS, MECHANISMS, ShapeError
from kinematics.zones import Shape
from shared.ranges import Range

from ..scene import (
    SceneError,
    apply_overrides,
    check_value,
    expected,
    read_scene_table,
)
from .bilateral import LEVER_M
from .plants import PrismaticPlant, RevolutePlant, RRRPlant, ThreePPlant

__all__ = [
    "CONTROLLERS",
    "DEFAULT_WIRE_DELAY_S",
    "MECHANISMS",
    "LoopConfig",
    "MultidofScene",
    "is_multidof",
    "load_multidof",
    "mechanism_geometry",
    "parse_multidof",
]

CONTROLLERS = ("decaff-a", "decaff-b", "traditional")
#: the lockstep runner's default round trip: 2 bytes at 9600 baud.
DEFAULT_WIRE_DELAY_S = 2 * 10 / 9600


@dataclass(frozen=True, slots=True)
class LoopConfig:
    """One closed loop's controller and timing (joint units where per joint)."""

    controller: str
    exchange_rate_hz: float
    duration_s: float
    #: per-joint laws' geometry: alpha_star, alpha_max, trailing margin and
    #: brake epsilon in joint units (one value for every joint).
    alpha_star: float
    alpha_max: float
    trailing_margin: float
    brake_epsilon: float
    #: DECAFF-B's zone at the tip (m) and its shape for the RRR arm.
    zone_m: float
    zone_kind: str = "cube"
    brake: bool = False
    #: traditional: the display's surface spring and damper (N/m, N s/m)
    #: and the joint motor's limit (N or N m).
    wall_stiffness_n_per_m: float = 2000.0
    wall_damping_n_s_per_m: float = 5.0
    motor_force_max: float = 10.0
    control_rate_hz: float = 1000.0
    wire_delay_s: float = DEFAULT_WIRE_DELAY_S
    settle_window_s: float = 0.25

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}")
        for name in ("exchange_rate_hz", "duration_s", "control_rate_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if self.exchange_rate_hz > self.control_rate_hz:
            raise ValueError("exchange_rate_hz cannot exceed control_rate_hz")
        if not (math.isfinite(self.wire_delay_s) and self.wire_delay_s >= 0.0):
            raise ValueError(f"wire_delay_s must be >= 0, got {self.wire_delay_s!r}")


_POS = scene_shapes.POSITION_RANGE
_RATE = Range(0.0, 1e4, "Hz", lo_open=True)
SCENE_KEYS: dict[str, Any] = {
    "name": str,
    "description": str,
    "duration_s": Range(0.0, 600.0, "s", lo_open=True),
    "mechanism": MECHANISMS,
    "controller": CONTROLLERS,
    "brake": bool,
    "exchange_rate_hz": _RATE,
    "control_rate_hz": _RATE,
    "wire_delay_s": Range(0.0, 1.0, "s"),
}
REQUIRED_SCENE = ("name", "duration_s", "mechanism", "controller", "exchange_rate_hz")
OPERATOR_KEYS: dict[str, Any] = {
    "goal_mm": "vec3",
    "approach_s": Range(0.0, 600.0, "s", lo_open=True),
}
#: [control] keys in joint units at the edge: suffix _mm or _deg by mechanism
JOINT_KEYS = {
    "alpha_star": Range(0.0, 1000.0, "", lo_open=True),
    "alpha_max": Range(0.0, 1000.0, "", lo_open=True),
    "trailing_margin": Range(0.0, 1000.0, ""),
    "brake_epsilon": Range(0.0, 1000.0, "", lo_open=True),
}
#: defaults per mechanism (joint units at the edge: mm or deg)
DEFAULTS = {
    "prismatic": {"alpha_star": 10.0, "alpha_max": 50.0, "trailing_margin": 5.0,
                  "brake_epsilon": 0.01, "motor_force_max": 10.0},
    "3p": {"alpha_star": 10.0, "alpha_max": 50.0, "trailing_margin": 5.0,
           "brake_epsilon": 0.01, "motor_force_max": 10.0},
    "revolute": {"alpha_star": 7.0, "alpha_max": 50.0, "trailing_margin": 5.0,
                 "brake_epsilon": 0.01, "motor_force_max": 10.0 * LEVER_M},
    "rrr": {"alpha_star": 4.0, "alpha_max": 50.0, "trailing_margin": 5.0,
            "brake_epsilon": 0.01, "motor_force_max": 10.0 * LEVER_M},
}  # fmt: skip


_expect = expected


def _check(where: str, value: Any, kind: Any) -> Any:
    """The finger scenes' value check (:func:`simulation.scene.check_value`) plus ``"vec3"``."""
    if kind == "vec3":
        return _vec(where, value, 3, _POS)
    return check_value(where, value, kind)


def _vec(where: str, value: Any, n: int, rng: Range) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != n:
        raise _expect(where, value, f"a list of {n} numbers")
    return tuple(_check(f"{where}[{i}]", v, rng) for i, v in enumerate(value))


def _shapes_call(fn: Any, *args: Any) -> Any:
    """A :mod:`kinematics.scene_shapes` reader, its one-line error as a :class:`SceneError`."""
    try:
        return fn(*args)
    except ShapeError as exc:
        raise SceneError(str(exc)) from None


def _table(raw: Mapping[str, Any], name: str, known: Mapping[str, Any] | None) -> Mapping:
    t = raw.get(name, {})
    if not isinstance(t, Mapping):
        raise _expect(name, t, "a table")
    if known is not None:
        for key in t:
            if key not in known:
                raise SceneError(f"{name}.{key}: unknown key; known: {', '.join(known)}")
    return t


@dataclass(frozen=True)
class MultidofScene:
    name: str
    description: str
    mechanism: str
    q0: tuple[float, ...]  # SI joint coordinates (m or rad)
    goal_m: tuple[float, float, float]
    approach_s: float
    shapes: tuple[Shape, ...]  # absolute (m)
    loop: LoopConfig

    @property
    def geometry(self) -> MechanismGeometry:
        return mechanism_geometry(self.mechanism)

    def tip_start(self) -> tuple[float, float, float]:
        return self.geometry.tip(self.q0)

    def path(self):
        p0 = self.tip_start()
        p1 = tuple(p0[i] + self.goal_m[i] for i in range(3))
        big_t = self.approach_s

        def path(t: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
            f = min(1.0, max(0.0, t / big_t))
            s = f * f * (3.0 - 2.0 * f)
            ds = 6.0 * f * (1.0 - f) / big_t if t < big_t else 0.0
            return (
                tuple(p0[i] + (p1[i] - p0[i]) * s for i in range(3)),
                tuple((p1[i] - p0[i]) * ds for i in range(3)),
            )

        return path

    def build_plant(self) -> Any:
        path = self.path()
        stops = self.loop.controller != "traditional"  # its hardware: a motor on the link
        if self.mechanism == "prismatic":
            return PrismaticPlant(path, x0_m=self.q0[0], stops=stops)
        if self.mechanism == "revolute":
            return RevolutePlant(path, angle0_rad=self.q0[0], stops=stops)
        if self.mechanism == "3p":
            return ThreePPlant(path, tip0_m=self.q0, stops=stops)  # type: ignore[arg-type]
        return RRRPlant(path, self.q0)  # type: ignore[arg-type]


def mechanism_geometry(mechanism: str) -> MechanismGeometry:
    return scene_shapes.geometry(mechanism)


def parse_multidof(raw: Mapping[str, Any], source: str = "scene") -> MultidofScene:
    try:
        return _parse(raw)
    except SceneError as exc:
        raise SceneError(f"{source}: {exc}") from None


def _parse(raw: Mapping[str, Any]) -> MultidofScene:
    top = ("scene", "start", "operator", "control", "shape")
    for key in raw:
        if key not in top:
            raise SceneError(f"{key}: unknown table; known: {', '.join(top)}")
    sc = _table(raw, "scene", SCENE_KEYS)
    for key in REQUIRED_SCENE:
        if key not in sc:
            raise SceneError(f"scene.{key}: missing key; a multi-DOF scene states it")
    vals = {k: _check(f"scene.{k}", v, SCENE_KEYS[k]) for k, v in sc.items()}
    mech = vals["mechanism"]
    angular = mech in ANGULAR
    unit = "deg" if angular else "mm"
    q0 = _shapes_call(scene_shapes.parse_start, raw, mech)
    op = _table(raw, "operator", OPERATOR_KEYS)
    for key in OPERATOR_KEYS:
        if key not in op:
            raise SceneError(f"operator.{key}: missing key; a multi-DOF scene states it")
    goal = _check("operator.goal_mm", op["goal_mm"], "vec3")
    approach = _check("operator.approach_s", op["approach_s"], OPERATOR_KEYS["approach_s"])
    known = {f"{k}_{unit}": r for k, r in JOINT_KEYS.items()} | CONTROL_KEYS
    ctl_raw = _table(raw, "control", None)
    for key in ctl_raw:
        if key not in known:
            wrong = key.rsplit("_", 1)[0] in JOINT_KEYS
            why = f"; a {mech} joint takes {unit}" if wrong else ""
            raise SceneError(f"control.{key}: unknown key{why}; known: {', '.join(known)}")
    ctl = dict(DEFAULTS[mech])
    for key, value in ctl_raw.items():
        base = key[: -len(unit) - 1] if key.rsplit("_", 1)[0] in JOINT_KEYS else key
        ctl[base] = _check(f"control.{key}", value, known[key])
    to_si = math.radians if angular else (lambda v: 1e-3 * v)
    if not ctl["alpha_star"] < ctl["alpha_max"]:
        raise SceneError(
            f"control.alpha_star_{unit} = {ctl['alpha_star']!r}: expected below "
            f"alpha_max_{unit} ({ctl['alpha_max']!r})"
        )
    origin = mechanism_geometry(mech).tip(q0)
    shapes = _shapes_call(scene_shapes.parse_shapes, raw, origin)
    try:
        loop = LoopConfig(
            controller=vals["controller"],
            exchange_rate_hz=vals["exchange_rate_hz"],
            duration_s=vals["duration_s"],
            alpha_star=to_si(ctl["alpha_star"]),
            alpha_max=to_si(ctl["alpha_max"]),
            trailing_margin=to_si(ctl["trailing_margin"]),
            brake_epsilon=to_si(ctl["brake_epsilon"]),
            zone_m=1e-3 * ctl.get("zone_mm", 10.0),
            zone_kind=ctl.get("zone_kind", "cube"),
            brake=vals.get("brake", False),
            wall_stiffness_n_per_m=ctl.get("wall_stiffness_n_per_m", 2000.0),
            wall_damping_n_s_per_m=ctl.get("wall_damping_n_s_per_m", 5.0),
            motor_force_max=ctl["motor_force_max"],
            control_rate_hz=vals.get("control_rate_hz", 1000.0),
            wire_delay_s=vals.get("wire_delay_s", DEFAULT_WIRE_DELAY_S),
        )
    except ValueError as exc:
        raise SceneError(f"scene: {exc}") from None
    return MultidofScene(
        name=vals["name"],
        description=vals.get("description", ""),
        mechanism=mech,
        q0=q0,
        goal_m=tuple(1e-3 * v for v in goal),  # type: ignore[arg-type]
        approach_s=approach,
        shapes=shapes,
        loop=loop,
    )


def is_multidof(path: str | Path) -> bool:
    """True when the file's ``[scene]`` names a ``mechanism`` (False if unreadable:
    the finger loader then says why)."""
    try:
        raw = read_scene_table(path)
    except SceneError:
        return False
    sc = raw.get("scene")
    return isinstance(sc, Mapping) and "mechanism" in sc


def load_multidof(path: str | Path, overrides: Sequence[str] = ()) -> MultidofScene:
    raw = apply_overrides(read_scene_table(path), overrides)
    return parse_multidof(raw, str(path))
