"""Effects a scene calls for, by name; only those named are built into the step.

Rules of this module:

* Each effect is a small class with its parameters and their neutral
  values. An effect at its neutral setting contributes nothing, so the run
  is bit-identical to leaving it out (tested).
* Each effect draws from its own random stream, seeded by the scene seed and
  the effect's name, so adding one never changes another's noise.
* Effects are applied in registry order, whatever order the scene lists them
  in; an unknown name or parameter is an :class:`EffectError` that lists the
  known ones.
* An effect only adds hooks to a :class:`WorldBuild` (sensor hooks for the
  device, intent/wall/drum hooks and actuator settings for the world): cost
  grows only with the effects present.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from protocol import round_half_up
from shared.ranges import Range

from .params import deg_to_m, m_to_deg

__all__ = [
    "EFFECTS",
    "Effect",
    "EffectError",
    "WorldBuild",
    "build_effects",
    "effect_rng",
    "inert_effects",
]


class EffectError(ValueError):
    """A scene named an effect or parameter that does not exist, or a bad value."""


@dataclass
class WorldBuild:
    """What the effects contribute to a world and its device."""

    radius_m: float
    intent_hooks: list[Callable] = field(default_factory=list)
    wall_measure_hooks: list[Callable[[float], float]] = field(default_factory=list)
    wall_extra_delay_s: float = 0.0
    command_delay_s: float = 0.0
    slew_limit_m_per_s: float = math.inf
    actuator_lag_s: float = 0.0
    drum_force_hooks: list[Callable] = field(default_factory=list)
    track_energy: bool = False
    sensor_hooks: list[Callable[[float, int, float], float]] = field(default_factory=list)
    names: list[str] = field(default_factory=list)

    def world_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for :class:`simulation.world.World`."""
        return {
            "intent_hooks": tuple(self.intent_hooks),
            "wall_measure_hooks": tuple(self.wall_measure_hooks),
            "wall_extra_delay_s": self.wall_extra_delay_s,
            "command_delay_s": self.command_delay_s,
            "slew_limit_m_per_s": self.slew_limit_m_per_s,
            "actuator_lag_s": self.actuator_lag_s,
            "drum_force_hooks": tuple(self.drum_force_hooks),
            "track_energy": self.track_energy,
        }


def effect_rng(seed: int, name: str) -> np.random.Generator:
    """The effect's own stream: seeded by (scene seed, crc32 of its name)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))


class Effect:
    """Base class. ``params`` holds defaults; ``neutral`` the no-op values."""

    name: ClassVar[str] = ""
    params: ClassVar[dict[str, Any]] = {}
    neutral: ClassVar[dict[str, Any]] = {}
    #: the stated range of every numeric parameter (inf is allowed only as its neutral value)
    ranges: ClassVar[dict[str, Range]] = {}
    doc: ClassVar[str] = ""
    #: what the effect acts on: "" (always something: sensors, the operator's
    #: intent, the observer), "servo drum" (the drum's actuator and its
    #: commands) or "sampled wall" (the traditional wall's samples and force).
    acts_on: ClassVar[str] = ""

    def __init__(self, values: Mapping[str, Any], rng: np.random.Generator) -> None:
        self.values = {**self.params, **values}
        self.rng = rng

    def is_neutral(self) -> bool:
        return all(self.values[k] == v for k, v in self.neutral.items())

    def apply(self, build: WorldBuild) -> None:
        raise NotImplementedError


class ActuatorLag(Effect):
    acts_on = "servo drum"
    name = "actuator_lag"
    params = {"tau_s": 0.005}
    ranges = {"tau_s": Range(0.0, 1.0, "s")}
    neutral = {"tau_s": 0.0}
    doc = "first-order lag of the drum's reference and PWM force, per command"

    def apply(self, build: WorldBuild) -> None:
        build.actuator_lag_s = float(self.values["tau_s"])


class SlewLimit(Effect):
    acts_on = "servo drum"
    name = "slew_limit"
    params = {"max_deg_per_s": 600.0}
    ranges = {"max_deg_per_s": Range(0.0, 1e6, "deg/s")}
    neutral = {"max_deg_per_s": math.inf}
    doc = "rate limit on the drum servo's reference"

    def apply(self, build: WorldBuild) -> None:
        build.slew_limit_m_per_s = deg_to_m(float(self.values["max_deg_per_s"]), build.radius_m)


class PwmRipple(Effect):
    acts_on = "servo drum"
    name = "pwm_ripple"
    params = {"relay_delay_s": 75e-6}
    ranges = {"relay_delay_s": Range(0.0, 0.1, "s")}
    neutral = {"relay_delay_s": 0.0}
    doc = "solid-state relay switching time: each on/off takes effect after it"

    def apply(self, build: WorldBuild) -> None:
        build.command_delay_s += float(self.values["relay_delay_s"])


class AdcQuantization(Effect):
    name = "adc_quantization"
    params = {"bits": 12, "range_v": 5.0}
    ranges = {"bits": Range(0, 32, whole=True), "range_v": Range(0.0, 100.0, "V", lo_open=True)}
    neutral = {"bits": 0}
    doc = "ADC codes of range_v / 2**bits (bits = 0: an ideal converter)"

    def apply(self, build: WorldBuild) -> None:
        bits = int(self.values["bits"])
        rng_v = float(self.values["range_v"])
        top = 2**bits - 1
        lsb = rng_v / 2**bits

        floor = math.floor

        def quantize(v: float, _channel: int, _t: float) -> float:
            code = floor(v / lsb)
            if code < 0:
                code = 0
            elif code > top:
                code = top
            return (code + 0.5) * lsb

        build.sensor_hooks.append(quantize)


class SensorNoise(Effect):
    name = "sensor_noise"
    params = {"std_v": 0.002}
    ranges = {"std_v": Range(0.0, 5.0, "V")}
    neutral = {"std_v": 0.0}
    doc = "white Gaussian noise on both pot voltages"

    def apply(self, build: WorldBuild) -> None:
        std = float(self.values["std_v"])
        rng = self.rng
        block: list[float] = []

        def noise(v: float, _channel: int, _t: float) -> float:
            # draws come in blocks of 4096 from the effect's own stream (the
            # same sequence as one at a time, at a tenth of the cost)
            if not block:
                block.extend(rng.standard_normal(4096)[::-1].tolist())
            return v + std * block.pop()

        build.sensor_hooks.insert(0, noise)  # noise comes before the ADC


class CableFriction(Effect):
    acts_on = "servo drum"
    name = "cable_friction"
    params = {"coefficient": 0.2, "stick_speed_m_per_s": 1e-3}
    ranges = {
        "coefficient": Range(0.0, 10.0),
        "stick_speed_m_per_s": Range(0.0, 10.0, "m/s", lo_open=True),
    }
    neutral = {"coefficient": 0.0}
    doc = (
        "Coulomb friction on the drum, proportional to the cable tension (the motor "
        "force), with stick below a speed; held on the operator grid"
    )

    def apply(self, build: WorldBuild) -> None:
        mu = float(self.values["coefficient"])
        v_stick = float(self.values["stick_speed_m_per_s"])

        def friction(world) -> float:
            limit = mu * abs(world.drum_motor_force_n())
            v = world.s[5]
            if abs(v) >= v_stick:
                return -math.copysign(limit, v)
            # sticking: cancel the rest of the drum's net force up to the limit
            net = world.drum_motor_force_n() + world.contact_force_n()
            return -min(max(net, -limit), limit)

        build.drum_force_hooks.append(friction)


class WireTime(Effect):
    acts_on = "sampled wall"
    name = "wire_time"
    params = {"baud": 9600.0, "bytes_per_exchange": 2, "bits_per_byte": 10}
    ranges = {
        "baud": Range(50.0, 4e6, "baud"),
        "bytes_per_exchange": Range(1, 1000, whole=True),
        "bits_per_byte": Range(1, 64, whole=True),
    }
    neutral = {"baud": math.inf}
    doc = "serial wire time of an exchange added to the wall's transport delay"

    def apply(self, build: WorldBuild) -> None:
        v = self.values
        build.wall_extra_delay_s += v["bytes_per_exchange"] * v["bits_per_byte"] / v["baud"]


class TransportDelay(Effect):
    acts_on = "sampled wall"
    name = "transport_delay"
    params = {"delay_s": 0.01}
    ranges = {"delay_s": Range(0.0, 10.0, "s")}
    neutral = {"delay_s": 0.0}
    doc = "extra transport delay on the wall's force"

    def apply(self, build: WorldBuild) -> None:
        build.wall_extra_delay_s += float(self.values["delay_s"])


class ProtocolQuantization(Effect):
    acts_on = "sampled wall"
    name = "protocol_quantization"
    params = {"step_deg": 1.0}
    ranges = {"step_deg": Range(0.0, 180.0, "deg")}
    neutral = {"step_deg": 0.0}
    doc = "the byte protocol's whole-degree beta, as the wall sees it"

    def apply(self, build: WorldBuild) -> None:
        step = float(self.values["step_deg"])
        r = build.radius_m

        def whole_degrees(x_m: float) -> float:
            return deg_to_m(round_half_up(m_to_deg(x_m, r) / step) * step, r)

        build.wall_measure_hooks.append(whole_degrees)


class OperatorReaction(Effect):
    name = "operator_reaction"
    params = {"gain_deg_per_n": 1.0}
    ranges = {"gain_deg_per_n": Range(0.0, 1000.0, "deg/N")}
    neutral = {"gain_deg_per_n": 0.0}
    doc = (
        "the source's instability model (fig. 2.9): the intent is moved back by a "
        "constant times the force of the previous operator tick"
    )

    def apply(self, build: WorldBuild) -> None:
        gain_m = deg_to_m(float(self.values["gain_deg_per_n"]), build.radius_m)
        last = [0.0]

        def react(_t: float, x: float, v: float, world) -> tuple[float, float]:
            f_prev = last[0]
            last[0] = world.finger_force_n()
            return x - gain_m * f_prev, v

        build.intent_hooks.append(react)


class EnergyObserver(Effect):
    name = "energy_observer"
    params = {"enabled": True}
    neutral = {"enabled": False}
    doc = "per-piece energy balance (stored, external work, dissipation)"

    def apply(self, build: WorldBuild) -> None:
        build.track_energy = True


EFFECTS: dict[str, type[Effect]] = {
    cls.name: cls
    for cls in (
        ActuatorLag,
        SlewLimit,
        PwmRipple,
        AdcQuantization,
        SensorNoise,
        CableFriction,
        WireTime,
        TransportDelay,
        ProtocolQuantization,
        OperatorReaction,
        EnergyObserver,
    )
}


def _check_value(effect: type[Effect], key: str, value: Any) -> Any:
    where = f"effects.{effect.name}.{key}"
    if isinstance(effect.params[key], bool):
        if not isinstance(value, bool):
            raise EffectError(f"{where} = {value!r}: expected true or false")
        return value
    rng = effect.ranges[key]
    neutral = effect.neutral.get(key)
    off = " (or inf: off)" if neutral == math.inf else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise EffectError(f"{where} = {value!r}: expected a number, {rng.describe()}{off}")
    if math.isinf(value) and value == neutral:
        return value
    what, x = rng.problem(value)
    if what is not None:
        raise EffectError(f"{where} = {value!r} {what}: expected {rng.describe()}{off}")
    return x


def inert_effects(
    spec: Mapping[str, Any], *, servo_drum: bool, sampled_wall: bool
) -> list[tuple[str, str]]:
    """``(name, what it acts on)`` for each declared, non-neutral effect that has
    nothing to act on in a world with (or without) a servo drum and a sampled wall."""
    present = {"servo drum": servo_drum, "sampled wall": sampled_wall}
    out = []
    for name, cls in EFFECTS.items():
        if name not in spec or not cls.acts_on or present[cls.acts_on]:
            continue
        values = spec[name]
        values = {} if values is True else dict(values) if isinstance(values, Mapping) else {}
        if all(values.get(k, cls.params[k]) == v for k, v in cls.neutral.items()):
            continue  # declared at its neutral setting: off, nothing to refuse
        out.append((name, cls.acts_on))
    return out


def build_effects(
    spec: Mapping[str, Mapping[str, Any] | bool], seed: int, radius_m: float
) -> WorldBuild:
    """Build the named effects (``{name: {param: value}}``; ``true`` = defaults)."""
    build = WorldBuild(radius_m=radius_m)
    for name in spec:
        if name not in EFFECTS:
            raise EffectError(f"unknown effect {name!r}; known effects: {', '.join(EFFECTS)}")
    for name, cls in EFFECTS.items():
        if name not in spec:
            continue
        values = spec[name]
        if values is True:
            values = {}
        if not isinstance(values, Mapping):
            raise EffectError(f"effects.{name} = {values!r}: expected a table of parameters")
        checked = {}
        for key, value in values.items():
            if key not in cls.params:
                raise EffectError(
                    f"effects.{name}: unknown parameter {key!r}; known: {', '.join(cls.params)}"
                )
            checked[key] = _check_value(cls, key, value)
        effect = cls(checked, effect_rng(seed, name))
        if effect.is_neutral():
            continue
        effect.apply(build)
        build.names.append(name)
    return build
