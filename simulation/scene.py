"""Scene files (TOML): what world, operator and effects a run uses.

Rules of this module: a scene is validated completely on load; every error
names the key, the value and what was expected (:class:`SceneError`).
``--set KEY=VALUE`` overrides are applied to the raw table first (dotted
keys, values parsed as TOML, falling back to a plain string), so a sweep
needs no new files. Tables:

``[scene]``     name, description, duration_s, seed, controller, record_rate_hz,
                peak (true: the run reports the located peak penetration, so
                the world tracks it; false: no peak tracking, nothing paid)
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
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from shared.ranges import Range
from shared.scene_schema import SIMULATION_TABLES, unknown_table

from .device import SimulatedDevice
from .effects import EFFECTS, EffectError, WorldBuild, build_effects, inert_effects
from .operator import SCRIPTS, OperatorScript, check_params, make_script, random_subject
from .params import DrumBody, DrumParams, FingerParams, WallParams, WorldParams, deg_to_m
from .world import World
from .world_state import DrumMode

__all__ = ["Scene", "SceneError", "apply_overrides", "load_scene", "parse_scene"]


class SceneError(ValueError):
    """The scene file (or an override) is invalid; the message says where."""


_ANGLE = Range(-10.0, 190.0, "deg")
_MASS = Range(1e-6, 10.0, "kg")
_STIFFNESS = Range(0.0, 1e8, "N/m")
_DAMPING = Range(0.0, 1e6, "N·s/m")
#: a finger force display: 10 times the source's 10 N motor
_FORCE = Range(0.0, 100.0, "N")
_RATE = Range(0.0, 1e6, "Hz", lo_open=True)
_TIME = Range(0.0, 1e6, "s")

SCENE_KEYS = {
    "name": str,
    "description": str,
    "duration_s": Range(0.0, 1e6, "s", lo_open=True),
    "seed": "uint",
    "controller": str,
    "record_rate_hz": _RATE,
    "peak": bool,
}
WORLD_KEYS = {
    "drum": ("servo", "fixed", "none"),
    "coupled": bool,
    "initial_deg": _ANGLE,
    "fixed_drum_deg": _ANGLE,
    "initial_drum_deg": _ANGLE,
    "drum_target_deg": _ANGLE,
    "max_step_s": Range(0.0, 1.0, "s", lo_open=True),
    "operator_rate_hz": _RATE,
}
#: The stated range of every numeric field of the parameter tables.
FINGER_KEYS = {
    "bone_mass_kg": _MASS,
    "pad_stiffness_n_per_m": _STIFFNESS,
    "pad_damping_n_s_per_m": _DAMPING,
    "thimble_mass_kg": _MASS,
    "thimble_damping_n_s_per_m": _DAMPING,
    "hand_stiffness_n_per_m": _STIFFNESS,
    "hand_damping_n_s_per_m": _DAMPING,
    "radius_m": Range(0.01, 0.5, "m"),
}
DRUM_KEYS = {
    "mass_kg": _MASS,
    "servo_stiffness_n_per_m": _STIFFNESS,
    "servo_damping_n_s_per_m": _DAMPING,
    "force_max_n": _FORCE,
    "friction_damping_n_s_per_m": _DAMPING,
    "contact_stiffness_n_per_m": _STIFFNESS,
    "contact_damping_n_s_per_m": _DAMPING,
    "coupled_inertia_kg": Range(0.0, 10.0, "kg"),
}
WALL_KEYS = {
    "surface_deg": _ANGLE,
    "stiffness_n_per_m": _STIFFNESS,
    "damping_n_s_per_m": _DAMPING,
    "sample_rate_hz": _RATE,
    "delay_s": Range(0.0, 10.0, "s"),
    "force_max_n": _FORCE,
}
#: Tables and keys a scene must state (everything else has a documented default).
REQUIRED = {"scene": ("name",), "world": (), "operator": ("script",)}
TOP_KEYS = SIMULATION_TABLES  # the names vr-pc checks too (shared.scene_schema)
#: controllers a scene file can name (``experiments run`` drives the world as it is).
KNOWN_CONTROLLERS = ("none",)


def expected(where: str, value: Any, what: str) -> SceneError:
    """The one-line error for a scene value of the wrong kind (``key = value: expected ...``)."""
    return SceneError(f"{where} = {value!r}: expected {what}")


def check_value(where: str, value: Any, kind: Any) -> Any:
    """``value`` checked against ``kind`` (str, bool, a tuple of choices, ``"uint"`` or a
    :class:`~shared.ranges.Range`), or a :class:`SceneError` naming ``where``."""
    if kind is str:
        if not isinstance(value, str):
            raise expected(where, value, "a string")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise expected(where, value, "true or false")
        return value
    if isinstance(kind, tuple):
        if value not in kind:
            raise expected(where, value, "one of " + ", ".join(repr(k) for k in kind))
        return value
    if kind == "uint":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise expected(where, value, "a whole number >= 0")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise expected(where, value, f"a number, {kind.describe()}")
    what, x = kind.problem(value)
    if what is not None:
        raise SceneError(f"{where} = {value!r} {what}: expected {kind.describe()}")
    return x


def _dataclass_section(where: str, table: Any, cls: type, ranges: Mapping[str, Range]) -> Any:
    if not isinstance(table, Mapping):
        raise expected(where, table, "a table")
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, value in table.items():
        if key not in known:
            raise SceneError(f"{where}.{key}: unknown key; known: {', '.join(known)}")
        kind = ranges.get(key, bool if isinstance(known[key].default, bool) else None)
        if kind is None:  # a new numeric field must state its range here first
            raise SceneError(f"{where}.{key}: no stated range (a bug: add it to {where} keys)")
        values[key] = check_value(f"{where}.{key}", value, kind)
    return cls(**values)


def _require(raw: Mapping[str, Any]) -> None:
    for table, keys in REQUIRED.items():
        if table not in raw:
            need = f" (with {', '.join(keys)})" if keys else ""
            raise SceneError(f"[{table}]: missing table{need}; a scene states it")
        for key in keys:
            if key not in raw[table]:
                raise SceneError(f"{table}.{key}: missing key; a scene states it")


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
    #: the scene's outputs ask for the located peak (``[scene] peak``, default true).
    wants_peak: bool = True

    @property
    def surface_deg(self) -> float:
        """Where the surface is: the wall's, the fixed drum's, or the drum target."""
        p = self.world_params
        if p.wall is not None:
            return p.wall.surface_deg
        if p.drum is DrumBody.FIXED:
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
        if self.world_params.drum is DrumBody.SERVO and self.drum_target_deg is not None:
            world.command_drum(DrumMode.POSITION, deg_to_m(self.drum_target_deg, r))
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
    bad = unknown_table(raw, TOP_KEYS)
    if bad:
        raise SceneError(bad)
    sc = raw.get("scene", {})
    if not isinstance(sc, Mapping):
        raise expected("scene", sc, "a table")
    for key, value in sc.items():
        if key not in SCENE_KEYS:
            raise SceneError(f"scene.{key}: unknown key; known: {', '.join(SCENE_KEYS)}")
        check_value(f"scene.{key}", value, SCENE_KEYS[key])
    controller = sc.get("controller", "none")
    if controller not in KNOWN_CONTROLLERS:
        raise expected("scene.controller", controller, "one of " + ", ".join(KNOWN_CONTROLLERS))
    wt = raw.get("world", {})
    if not isinstance(wt, Mapping):
        raise expected("world", wt, "a table")
    for key, value in wt.items():
        if key not in WORLD_KEYS:
            raise SceneError(f"world.{key}: unknown key; known: {', '.join(WORLD_KEYS)}")
        check_value(f"world.{key}", value, WORLD_KEYS[key])
    finger = _dataclass_section("finger", raw.get("finger", {}), FingerParams, FINGER_KEYS)
    drum = _dataclass_section("drum", raw.get("drum", {}), DrumParams, DRUM_KEYS)
    wall = None
    if "wall" in raw:
        wall = _dataclass_section("wall", raw["wall"], WallParams, WALL_KEYS)
    world_vals = {k: v for k, v in wt.items() if k != "drum_target_deg"}
    try:
        params = WorldParams(finger=finger, drum_params=drum, wall=wall, **world_vals)
    except ValueError as exc:
        raise SceneError(f"world: {exc}") from None
    _require(raw)  # after the values present are checked: a bad value is named first
    if not isinstance(raw["operator"], Mapping):
        raise expected("operator", raw["operator"], "a table")
    op = dict(raw["operator"])
    script_name = op.pop("script", None)
    if script_name not in SCRIPTS:
        raise expected("operator.script", script_name, "one of " + ", ".join(SCRIPTS))
    subject_seed = op.pop("subject_seed", None)
    allowed = [f.name for f in fields(SCRIPTS[script_name])]
    for key, value in op.items():
        if key not in allowed:
            raise SceneError(
                f"operator.{key}: unknown parameter of {script_name!r}; known: "
                + ", ".join(allowed)
                + ", subject_seed"
            )
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise expected(f"operator.{key}", value, "a number")
    try:
        script = make_script(script_name, **check_params(script_name, op, "operator."))
    except ValueError as exc:
        raise SceneError(str(exc)) from None
    if subject_seed is not None:
        seed = check_value("operator.subject_seed", subject_seed, "uint")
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
        raise expected("effects", effects, "a table of effect tables")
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
        wants_peak=bool(sc.get("peak", True)),
    )
    scene.effect_build()  # validate effect parameters now
    inert = inert_effects(
        effects, servo_drum=params.drum is DrumBody.SERVO, sampled_wall=wall is not None
    )
    if inert:
        name, needs = inert[0]
        has = f"world.drum = {params.drum.value!r}" if needs == "servo drum" else "no [wall]"
        raise SceneError(
            f"effects.{name}: acts on the {needs}, and this scene has none ({has}); "
            "remove it or give the scene one"
        )
    return scene


def _intervals(raw: Mapping[str, Any], table: str, key: str) -> list[tuple[float, float]]:
    """``[table] key = [[t0, t1], ...]`` as a list of (t0_s, t1_s)."""
    tab = raw.get(table, {})
    out: list[tuple[float, float]] = []
    if not tab:
        return out
    if not isinstance(tab, Mapping) or set(tab) - {key}:
        raise expected(table, tab, f"a table with '{key}' = [[t0, t1], ...]")
    for i, pair in enumerate(tab.get(key, [])):
        where = f"{table}.{key}[{i}]"
        if not (isinstance(pair, list) and len(pair) == 2):
            raise expected(where, pair, "[t0_s, t1_s]")
        a, b = (check_value(where, v, _TIME) for v in pair)
        out.append((a, b))
    return out


def read_scene_table(path: str | Path) -> dict:
    """A scene file's raw TOML table, or a one-line :class:`SceneError` saying why not."""
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except IsADirectoryError:
        raise SceneError(f"{path}: is a directory, not a scene file") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot read the scene file: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not valid TOML: not UTF-8 text (a binary file?)") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None


def load_scene(path: str | Path, overrides: Sequence[str] = ()) -> Scene:
    """Read, override and validate a scene file."""
    path = Path(path)
    raw = read_scene_table(path)
    if not raw:
        raise SceneError(f"{path}: empty scene file; a scene states [scene], [world], [operator]")
    return parse_scene(apply_overrides(raw, overrides), str(path))
