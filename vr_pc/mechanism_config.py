"""What the display takes from a multi-DOF scene file (``scenes/multidof_*.toml``).

Rules of this module: reads the file and checks it, nothing more (no port,
no pyglet). The whole scene is the experiments' and haptic_pc's too; the
display reads its own part and leaves the device's keys alone:

``[scene]``   ``name`` and ``mechanism`` (required); ``controller``
              (``decaff-a``, ``decaff-b``, ``traditional``; default
              ``decaff-a``): the coding answered until haptic_pc announces
              its own (it always does; a controller that uses force codes
              only, the traditional one, announces "either");
``[start]``   the joint coordinates the shapes are placed from
              (:func:`kinematics.scene_shapes.parse_start`);
``[[shape]]`` the rigid planes and boxes (:func:`kinematics.scene_shapes.parse_shapes`);
``[control]`` ``zone_mm`` (DECAFF-B's zone at the tip, default 10 mm),
              ``zone_kind`` (``cube`` or ``sphere``, default cube),
              ``wall_stiffness_n_per_m`` and ``wall_damping_n_s_per_m`` (the
              traditional surface's K and B, default 2000 N/m and 5 N s/m),
              ``motor_force_max`` (the joint motor's limit, 100 % of a force
              code: default 10 N for a prismatic joint, 0.8 N m for a
              revolute one, the simulated device's). Other ``[control]`` keys
              are the device's.

A bad file is one :class:`MechanismSceneError` line naming the file, the key,
the value and what was expected (exit code 2 from ``vr-pc``).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from kinematics import scene_shapes
from kinematics.mechanisms import MechanismGeometry
from kinematics.scene_shapes import CONTROL_KEYS, MECHANISMS, ShapeError, check_number, expected
from kinematics.zones import Shape

__all__ = [
    "CONTROLLERS",
    "DEFAULT_DAMPING_N_S_PER_M",
    "DEFAULT_STIFFNESS_N_PER_M",
    "DEFAULT_ZONE_M",
    "MOTOR_FORCE_MAX",
    "MechanismConfig",
    "MechanismSceneError",
    "default_scene_name",
    "is_mechanism_scene",
    "load_mechanism_scene",
    "parse_mechanism_scene",
    "read_table",
]

CONTROLLERS = ("decaff-a", "decaff-b", "traditional")
#: DECAFF-B's zone at the tip without ``zone_mm``, m.
DEFAULT_ZONE_M = 0.010
#: The traditional surface without ``wall_*`` keys (the experiments' defaults).
DEFAULT_STIFFNESS_N_PER_M = 2000.0
DEFAULT_DAMPING_N_S_PER_M = 5.0
#: The joint motor's limit per mechanism (N, or N m: 10 N at the 0.08 m lever).
MOTOR_FORCE_MAX = {
    "prismatic": 10.0,
    "3p": 10.0,
    "revolute": 10.0 * scene_shapes.REVOLUTE_LEVER_M,
    "rrr": 10.0 * scene_shapes.REVOLUTE_LEVER_M,
}


class MechanismSceneError(ValueError):
    """The scene file is unreadable or invalid; the message names the file and the key."""


@dataclass(frozen=True, slots=True)
class MechanismConfig:
    """The display's scene: the mechanism, its start pose (SI), the shapes (absolute, m),
    the coding to answer with until haptic_pc announces one, the zone and the surface law."""

    name: str
    mechanism: str
    q0: tuple[float, ...]
    shapes: tuple[Shape, ...]
    controller: str = "decaff-a"
    zone_m: float = DEFAULT_ZONE_M
    zone_kind: str = "cube"
    stiffness_n_per_m: float = DEFAULT_STIFFNESS_N_PER_M
    damping_n_s_per_m: float = DEFAULT_DAMPING_N_S_PER_M
    motor_force_max: float = 10.0

    def __post_init__(self) -> None:
        if self.mechanism not in MECHANISMS:
            raise ValueError(f"mechanism must be one of {', '.join(MECHANISMS)}")
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}")
        if self.zone_kind not in ("cube", "sphere"):
            raise ValueError("zone_kind must be cube or sphere")
        for name in ("zone_m", "motor_force_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        for name in ("stiffness_n_per_m", "damping_n_s_per_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if not self.shapes:
            raise ValueError("a mechanism scene needs at least one shape")

    @property
    def geometry(self) -> MechanismGeometry:
        return scene_shapes.geometry(self.mechanism)

    def tip_start_m(self) -> tuple[float, float, float]:
        return self.geometry.tip(self.q0)


def default_scene_name(mechanism: str) -> str:
    """The bundled scene ``--mechanism M`` alone runs: ``multidof_M_wall``."""
    return f"multidof_{mechanism}_wall"


def read_table(path: str | Path) -> dict:
    """The file's raw TOML table, or a one-line :class:`MechanismSceneError` saying why not."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise MechanismSceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise MechanismSceneError(f"{path}: not a UTF-8 text file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MechanismSceneError(f"{path}: not valid TOML: {exc}") from None


def is_mechanism_scene(path: str | Path) -> bool:
    """True when the file reads as TOML and its ``[scene]`` names a ``mechanism``."""
    try:
        raw = read_table(path)
    except MechanismSceneError:
        return False
    sc = raw.get("scene")
    return isinstance(sc, Mapping) and "mechanism" in sc


def _choice(where: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise expected(where, value, "one of " + ", ".join(repr(c) for c in choices))
    return value


def _parse(raw: Mapping[str, Any]) -> MechanismConfig:
    sc = raw.get("scene")
    if not isinstance(sc, Mapping):
        raise ShapeError("[scene]: missing; a multi-DOF scene names its mechanism there")
    for key in ("name", "mechanism"):
        if key not in sc:
            raise ShapeError(f"scene.{key}: missing key; a multi-DOF scene states it")
    name = sc["name"]
    if not isinstance(name, str):
        raise expected("scene.name", name, "a string")
    mech = _choice("scene.mechanism", sc["mechanism"], MECHANISMS)
    controller = _choice("scene.controller", sc.get("controller", "decaff-a"), CONTROLLERS)
    q0 = scene_shapes.parse_start(raw, mech)
    origin = scene_shapes.geometry(mech).tip(q0)
    shapes = scene_shapes.parse_shapes(raw, origin)
    ctl = raw.get("control", {})
    if not isinstance(ctl, Mapping):
        raise expected("control", ctl, "a table")
    vals: dict[str, Any] = {}
    for key, kind in CONTROL_KEYS.items():
        if key not in ctl:
            continue
        where = f"control.{key}"
        vals[key] = (
            _choice(where, ctl[key], kind)
            if isinstance(kind, tuple)
            else check_number(where, ctl[key], kind)
        )
    return MechanismConfig(
        name=name,
        mechanism=mech,
        q0=q0,
        shapes=shapes,
        controller=controller,
        zone_m=1e-3 * vals.get("zone_mm", 1e3 * DEFAULT_ZONE_M),
        zone_kind=vals.get("zone_kind", "cube"),
        stiffness_n_per_m=vals.get("wall_stiffness_n_per_m", DEFAULT_STIFFNESS_N_PER_M),
        damping_n_s_per_m=vals.get("wall_damping_n_s_per_m", DEFAULT_DAMPING_N_S_PER_M),
        motor_force_max=vals.get("motor_force_max", MOTOR_FORCE_MAX[mech]),
    )


def parse_mechanism_scene(raw: Mapping[str, Any], source: str = "scene") -> MechanismConfig:
    """The display's part of a scene's raw TOML table (module docstring)."""
    try:
        return _parse(raw)
    except ShapeError as exc:
        raise MechanismSceneError(f"{source}: {exc}") from None


def load_mechanism_scene(path: str | Path) -> MechanismConfig:
    """The display's part of the scene file ``path``; one-line :class:`MechanismSceneError`."""
    return parse_mechanism_scene(read_table(path), str(path))
