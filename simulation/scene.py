"""Scene files (TOML): what world, operator and effects a run uses.

Rules of this module: a scene is validated completely on load; every error
names the key, the value and what was expected (:class:`SceneError`).
``--set KEY=VALUE`` overrides are applied to the raw table first (dotted
keys, values parsed as TOML, falling back to a plain string), so a sweep
needs no new files. Tables:

``[scene]``     name, description, duration_s, seed, controller, record_rate_hz
``[world]``     drum ("servo" | "fixed" | "none"), coupled, initial_deg,
                fixed_drum_deg, initial_drum_deg, drum_target_deg,
                max_step_s, operator_rate_hz
``[finger]``    :class:`~simulation.params.FingerParams` fields
``[drum]``      :class:`~simulation.params.DrumParams` fields
``[wall]``      :class:`~simulation.params.WallParams` fields (a sampled wall)
``[operator]``  script = one of :data:`simulation.operator.SCRIPTS`, its
                parameters, and optional subject_seed (a randomised subject)
``[effects.NAME]`` one table per effect (:data:`simulation.effects.EFFECTS`)
``[foot_switch]`` released = [[t0, t1], ...] intervals with the pedal up
``[kill]``      active = [[t0, t1], ...] intervals with the emergency stop on
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from .device import SimulatedDevice
from .effects import EFFECTS, EffectError, WorldBuild, build_effects
from .operator import SCRIPTS, OperatorScript, make_script, random_subject
from .params import DrumParams, FingerParams, WallParams, WorldParams, deg_to_m
from .world import World

__all__ = ["Scene", "SceneError", "apply_overrides", "load_scene", "parse_scene"]


class SceneError(ValueError):
    """The scene file (or an override) is invalid; the message says where."""


SCENE_KEYS = {
    "name": str,
    "description": str,
    "duration_s": "pos",
    "seed": "uint",
    "controller": str,
    "record_rate_hz": "pos",
}
WORLD_KEYS = {
    "drum": ("servo", "fixed", "none"),
    "coupled": bool,
    "initial_deg": "angle",
    "fixed_drum_deg": "angle",
    "initial_drum_deg": "angle",
    "drum_target_deg": "angle",
    "max_step_s": "pos",
    "operator_rate_hz": "pos",
}
TOP_KEYS = (
    "scene",
    "world",
    "finger",
    "drum",
    "wall",
    "operator",
    "effects",
    "foot_switch",
    "kill",
)
#: controllers ``experiments run`` knows; haptic_pc adds its own later.
KNOWN_CONTROLLERS = ["none"]


def _expect(where: str, value: Any, what: str) -> SceneError:
    return SceneError(f"{where} = {value!r}: expected {what}")


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _expect(where, value, "a number")
    if math.isnan(value):
        raise _expect(where, value, "a number (not nan)")
    return float(value)


def _check(where: str, value: Any, kind: Any) -> Any:
    if kind is str:
        if not isinstance(value, str):
            raise _expect(where, value, "a string")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise _expect(where, value, "true or false")
        return value
    if isinstance(kind, tuple):
        if value not in kind:
            raise _expect(where, value, "one of " + ", ".join(repr(k) for k in kind))
        return value
    if kind == "uint":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise _expect(where, value, "a whole number >= 0")
        return value
    x = _number(where, value)
    if kind == "pos" and not (x > 0 and math.isfinite(x)):
        raise _expect(where, value, "a finite number > 0")
    if kind == "nonneg" and not x >= 0:
        raise _expect(where, value, "a number >= 0")
    if kind == "angle" and not (-10.0 <= x <= 190.0):
        raise _expect(where, value, "an angle in degrees, -10..190")
    return x


def _dataclass_section(where: str, table: Any, cls: type, positive: Sequence[str]) -> Any:
    if not isinstance(table, Mapping):
        raise _expect(where, table, "a table")
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, value in table.items():
        if key not in known:
            raise SceneError(f"{where}.{key}: unknown key; known: {', '.join(known)}")
        default = known[key].default
        k = f"{where}.{key}"
        if isinstance(default, bool):
            values[key] = _check(k, value, bool)
        elif key in positive:
            values[key] = _check(k, value, "pos")
        elif key.endswith("_deg"):
            values[key] = _check(k, value, "angle")
        else:
            values[key] = _check(k, value, "nonneg")
    return cls(**values)


@dataclass(frozen=True)
class Scene:
    """A validated scene; :meth:`build_world` / :meth:`build_device` make it run."""

    name: str
    description: str
    duration_s: float
    seed: int
    controller: str
    record_rate_hz: float
    world_params: WorldParams
    script: OperatorScript
    effects: Mapping[str, Any]
    drum_target_deg: float | None
    foot_released: tuple[tuple[float, float], ...]
    raw: Mapping[str, Any]
    kill_active: tuple[tuple[float, float], ...] = ()

    @property
    def surface_deg(self) -> float:
        """Where the surface is: the wall's, the fixed drum's, or the drum target."""
        p = self.world_params
        if p.wall is not None:
            return p.wall.surface_deg
        if p.drum == "fixed":
            return p.fixed_drum_deg
        if self.drum_target_deg is not None:
            return self.drum_target_deg
        return p.initial_drum_deg

    def effect_build(self) -> WorldBuild:
        return build_effects(self.effects, self.seed, self.world_params.finger.radius_m)

    def build_world(self, build: WorldBuild | None = None, **extra: Any) -> World:
        """A fresh world for this scene (effects built in; ``extra`` -> World)."""
        build = build or self.effect_build()
        kwargs = build.world_kwargs()
        kwargs.update(extra)
        r = self.world_params.finger.radius_m
        world = World(self.world_params, self.script.intent_m(r), **kwargs)
        if self.world_params.drum == "servo" and self.drum_target_deg is not None:
            world.command_drum("position", deg_to_m(self.drum_target_deg, r))
        return world

    def build_device(self, **extra: Any) -> SimulatedDevice:
        """A :class:`SimulatedDevice` over a fresh world, with the sensor effects."""
        build = self.effect_build()
        world = self.build_world(build, **extra)
        released = self.foot_released
        script = self.script
        scripted = type(script).foot_switch is not OperatorScript.foot_switch

        kill_active = self.kill_active

        def foot(t: float) -> bool:
            return script.foot_switch(t) and not any(a <= t < b for a, b in released)

        def kill(t: float) -> bool:
            return any(a <= t < b for a, b in kill_active)

        return SimulatedDevice(
            world,
            sensor_hooks=build.sensor_hooks,
            foot_switch=foot if (released or scripted) else None,
            kill=kill if kill_active else None,
        )


def _set_dotted(raw: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = raw
    for p in parts[:-1]:
        child = node.setdefault(p, {})
        if not isinstance(child, dict):
            raise SceneError(f"--set {key}: {p!r} is not a table")
        node = child
    node[parts[-1]] = value


def apply_overrides(raw: Mapping[str, Any], overrides: Sequence[str]) -> dict:
    """A copy of ``raw`` with ``KEY=VALUE`` overrides (dotted keys, TOML values)."""
    out = _deep_copy(raw)
    for item in overrides:
        if "=" not in item:
            raise SceneError(f"--set {item!r}: expected KEY=VALUE")
        key, text = item.split("=", 1)
        key = key.strip()
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        _set_dotted(out, key, value)
    return out


def _deep_copy(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {k: _deep_copy(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_deep_copy(v) for v in obj]
    return obj


def parse_scene(raw: Mapping[str, Any], source: str = "scene") -> Scene:
    """Validate a raw scene table and build a :class:`Scene`."""
    try:
        return _parse(raw)
    except SceneError as exc:
        raise SceneError(f"{source}: {exc}") from None
    except EffectError as exc:
        raise SceneError(f"{source}: {exc}") from None


def _parse(raw: Mapping[str, Any]) -> Scene:
    for key in raw:
        if key not in TOP_KEYS:
            raise SceneError(f"{key}: unknown table; known: {', '.join(TOP_KEYS)}")
    sc = raw.get("scene", {})
    if not isinstance(sc, Mapping):
        raise _expect("scene", sc, "a table")
    for key, value in sc.items():
        if key not in SCENE_KEYS:
            raise SceneError(f"scene.{key}: unknown key; known: {', '.join(SCENE_KEYS)}")
        _check(f"scene.{key}", value, SCENE_KEYS[key])
    controller = sc.get("controller", "none")
    if controller not in KNOWN_CONTROLLERS:
        raise _expect("scene.controller", controller, "one of " + ", ".join(KNOWN_CONTROLLERS))
    wt = raw.get("world", {})
    if not isinstance(wt, Mapping):
        raise _expect("world", wt, "a table")
    for key, value in wt.items():
        if key not in WORLD_KEYS:
            raise SceneError(f"world.{key}: unknown key; known: {', '.join(WORLD_KEYS)}")
        _check(f"world.{key}", value, WORLD_KEYS[key])
    finger = _dataclass_section(
        "finger",
        raw.get("finger", {}),
        FingerParams,
        ("bone_mass_kg", "thimble_mass_kg", "radius_m"),
    )
    drum = _dataclass_section("drum", raw.get("drum", {}), DrumParams, ("mass_kg",))
    wall = None
    if "wall" in raw:
        wall = _dataclass_section("wall", raw["wall"], WallParams, ("sample_rate_hz",))
    world_vals = {k: v for k, v in wt.items() if k != "drum_target_deg"}
    try:
        params = WorldParams(finger=finger, drum_params=drum, wall=wall, **world_vals)
    except ValueError as exc:
        raise SceneError(f"world: {exc}") from None
    op = raw.get("operator", {"script": "slow_approach"})
    if not isinstance(op, Mapping):
        raise _expect("operator", op, "a table")
    op = dict(op)
    script_name = op.pop("script", None)
    if script_name not in SCRIPTS:
        raise _expect("operator.script", script_name, "one of " + ", ".join(SCRIPTS))
    subject_seed = op.pop("subject_seed", None)
    cls = SCRIPTS[script_name]
    allowed = {f.name: f for f in fields(cls)}
    for key, value in op.items():
        if key not in allowed:
            raise SceneError(
                f"operator.{key}: unknown parameter of {script_name!r}; known: "
                + ", ".join(allowed)
                + ", subject_seed"
            )
        kind = "uint" if isinstance(allowed[key].default, int) else "nonneg"
        if key.endswith("_deg"):
            kind = "angle"
        op[key] = _check(f"operator.{key}", value, kind)
    try:
        script = make_script(script_name, **op)
    except ValueError as exc:
        raise SceneError(f"operator: {exc}") from None
    if subject_seed is not None:
        seed = _check("operator.subject_seed", subject_seed, "uint")
        subject = random_subject(seed)
        finger = dataclasses.replace(
            finger,
            hand_stiffness_n_per_m=subject.hand_stiffness_n_per_m,
            hand_damping_n_s_per_m=subject.hand_damping_n_s_per_m,
        )
        params = dataclasses.replace(params, finger=finger)
        script = script.with_subject(subject)
    effects = raw.get("effects", {})
    if not isinstance(effects, Mapping):
        raise _expect("effects", effects, "a table of effect tables")
    for name in effects:
        if name not in EFFECTS:
            raise SceneError(f"effects.{name}: unknown effect; known effects: {', '.join(EFFECTS)}")
    released = _intervals(raw, "foot_switch", "released")
    kill_active = _intervals(raw, "kill", "active")
    duration = float(sc.get("duration_s", max(script.duration_s + 0.5, 1.0)))
    seed = int(sc.get("seed", 0))
    record = float(sc.get("record_rate_hz", wall.sample_rate_hz if wall else 1000.0))
    target = wt.get("drum_target_deg")
    scene = Scene(
        name=str(sc.get("name", "unnamed")),
        description=str(sc.get("description", "")),
        duration_s=duration,
        seed=seed,
        controller=controller,
        record_rate_hz=record,
        world_params=params,
        script=script,
        effects=effects,
        drum_target_deg=None if target is None else float(target),
        foot_released=tuple(released),
        raw=raw,
        kill_active=tuple(kill_active),
    )
    scene.effect_build()  # validate effect parameters now
    return scene


def _intervals(raw: Mapping[str, Any], table: str, key: str) -> list[tuple[float, float]]:
    """``[table] key = [[t0, t1], ...]`` as a list of (t0_s, t1_s)."""
    tab = raw.get(table, {})
    out: list[tuple[float, float]] = []
    if not tab:
        return out
    if not isinstance(tab, Mapping) or set(tab) - {key}:
        raise _expect(table, tab, f"a table with '{key}' = [[t0, t1], ...]")
    for i, pair in enumerate(tab.get(key, [])):
        where = f"{table}.{key}[{i}]"
        if not (isinstance(pair, list) and len(pair) == 2):
            raise _expect(where, pair, "[t0_s, t1_s]")
        a, b = (_check(where, v, "nonneg") for v in pair)
        out.append((a, b))
    return out


def load_scene(path: str | Path, overrides: Sequence[str] = ()) -> Scene:
    """Read, override and validate a scene file."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    return parse_scene(apply_overrides(raw, overrides), str(path))
