"""The Firmata board's wiring: which pin is which, and whether it fits the board.

Rules of this module: pure data and checks, no I/O beyond reading the TOML
file, no Firmata client. The same :class:`PinMap` is read by the backend
(:mod:`haptic_pc.firmata_backend`) and by the board emulator
(:mod:`firmata_emulator`), so both ends agree on the wiring.

The file (TOML; every key optional, the defaults are an Arduino Uno wired as
in docs/hardware.md's wiring section)::

    [pins]
    finger_pot = 0        # analog channel (A0): finger bend potentiometer wiper
    drum_pot = 1          # analog channel (A1): contact-drum potentiometer wiper
    servo = 9             # digital pin: the drum servo amplifier's set-point (RC pulse)
    relay = 7             # digital output: motor relay (HIGH = motor powered)
    force_select = 6      # digital output: HIGH = force drive (full push), LOW = position servo
    foot_switch = 2       # digital input with pull-up: pedal to ground (LOW = pressed)

    [servo]
    min_pulse_us = 544    # pulse width at the drum pot's servo_min_v
    max_pulse_us = 2400   # pulse width at servo_max_v
    min_v = 0.0           # drum-pot voltage range the servo spans, V
    max_v = 5.0

    [board]
    baud = 115200         # serial rate (StandardFirmata ships with 57600)
    sampling_interval_ms = 1
    vref_v = 5.0          # ADC reference: the 10-bit count 1023 is vref_v
    silence_timeout_s = 0.15  # no analog sample for this long: the board is silent (fault)
    reset_wait_s = 2.0    # wait after opening the port (an Uno resets when DTR rises)
    answer_timeout_s = 2.0    # how long to wait for the capability and firmware answers

Errors: :class:`PinMapError` (a ``ValueError``) names the key and the
problem, in one line.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path

__all__ = [
    "MODE_ANALOG",
    "MODE_INPUT",
    "MODE_OUTPUT",
    "MODE_PULLUP",
    "MODE_SERVO",
    "BoardCapabilities",
    "PinMap",
    "PinMapError",
    "load_pin_map",
]

#: Firmata pin modes (the numbers of the capability response and SET_PIN_MODE).
MODE_INPUT = 0
MODE_OUTPUT = 1
MODE_ANALOG = 2
MODE_PWM = 3
MODE_SERVO = 4
MODE_I2C = 6
MODE_PULLUP = 11

MODE_NAMES = {
    MODE_INPUT: "input",
    MODE_OUTPUT: "output",
    MODE_ANALOG: "analog",
    MODE_PWM: "pwm",
    MODE_SERVO: "servo",
    MODE_I2C: "i2c",
    MODE_PULLUP: "input-pullup",
}


class PinMapError(ValueError):
    """The pin map file is malformed or does not fit the board."""


@dataclass(frozen=True, slots=True)
class PinMap:
    """The wiring of one finger to a Firmata board, plus the link settings.

    Pins: ``finger_pot`` and ``drum_pot`` are *analog channel* numbers (A0 = 0);
    the others are digital pin numbers. Servo: the drum-pot voltage range
    ``min_v..max_v`` maps linearly onto the RC pulse ``min_pulse_us..max_pulse_us``
    (the servo amplifier closes its loop on the drum pot). Board: see the module
    docstring.
    """

    finger_pot: int = 0
    drum_pot: int = 1
    servo: int = 9
    relay: int = 7
    force_select: int = 6
    foot_switch: int = 2
    min_pulse_us: int = 544
    max_pulse_us: int = 2400
    min_v: float = 0.0
    max_v: float = 5.0
    baud: int = 115200
    sampling_interval_ms: int = 1
    vref_v: float = 5.0
    silence_timeout_s: float = 0.15
    reset_wait_s: float = 2.0
    answer_timeout_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("finger_pot", "drum_pot", "servo", "relay", "force_select", "foot_switch"):
            _int_in(name, getattr(self, name), 0, 127)
        if self.finger_pot == self.drum_pot:
            raise PinMapError(
                f"pins.finger_pot and pins.drum_pot are both analog channel {self.finger_pot}"
            )
        digital = {n: getattr(self, n) for n in ("servo", "relay", "force_select", "foot_switch")}
        seen: dict[int, str] = {}
        for name, pin in digital.items():
            if pin in seen:
                raise PinMapError(f"pins.{name} and pins.{seen[pin]} are both digital pin {pin}")
            seen[pin] = name
        _int_in("servo.min_pulse_us", self.min_pulse_us, 544, 2400)
        _int_in("servo.max_pulse_us", self.max_pulse_us, 544, 2400)
        if self.max_pulse_us <= self.min_pulse_us:
            raise PinMapError("servo.max_pulse_us must be greater than servo.min_pulse_us")
        _finite("servo.min_v", self.min_v)
        _finite("servo.max_v", self.max_v)
        if not self.min_v < self.max_v:
            raise PinMapError("servo.max_v must be greater than servo.min_v")
        if self.baud not in (9600, 19200, 38400, 57600, 115200, 230400, 250000, 500000, 1000000):
            raise PinMapError(f"board.baud: {self.baud} is not a standard Arduino rate")
        _int_in("board.sampling_interval_ms", self.sampling_interval_ms, 1, 16383)
        _finite("board.vref_v", self.vref_v, positive=True)
        _finite("board.silence_timeout_s", self.silence_timeout_s, positive=True)
        _finite("board.reset_wait_s", self.reset_wait_s, non_negative=True)
        _finite("board.answer_timeout_s", self.answer_timeout_s, positive=True)
        if self.silence_timeout_s < 3e-3 * self.sampling_interval_ms:
            raise PinMapError(
                "board.silence_timeout_s must cover at least three sampling intervals "
                f"({3 * self.sampling_interval_ms} ms)"
            )

    # ---------------------------------------------------------------- servo map
    def volts_to_pulse_us(self, volts: float) -> int:
        """Drum-pot set-point (V) -> RC pulse width (µs), clamped to the servo's range."""
        frac = (volts - self.min_v) / (self.max_v - self.min_v)
        frac = min(max(frac, 0.0), 1.0)
        return int(round(self.min_pulse_us + frac * (self.max_pulse_us - self.min_pulse_us)))

    def pulse_us_to_volts(self, pulse_us: float) -> float:
        """RC pulse width (µs) -> drum-pot set-point (V), clamped."""
        frac = (pulse_us - self.min_pulse_us) / (self.max_pulse_us - self.min_pulse_us)
        frac = min(max(frac, 0.0), 1.0)
        return self.min_v + frac * (self.max_v - self.min_v)

    def check_fits(self, caps: BoardCapabilities) -> None:
        """Raise :class:`PinMapError` unless every assignment is possible on ``caps``."""
        for name in ("finger_pot", "drum_pot"):
            ch = getattr(self, name)
            if ch >= len(caps.analog_pins):
                raise PinMapError(
                    f"pins.{name} = {ch}: the board has {len(caps.analog_pins)} analog "
                    f"channels (A0..A{len(caps.analog_pins) - 1})"
                )
        analog_pins = {caps.analog_pins[self.finger_pot], caps.analog_pins[self.drum_pot]}
        needs = (
            ("servo", MODE_SERVO),
            ("relay", MODE_OUTPUT),
            ("force_select", MODE_OUTPUT),
            ("foot_switch", MODE_PULLUP),
        )
        for name, mode in needs:
            pin = getattr(self, name)
            if pin >= len(caps.modes):
                raise PinMapError(
                    f"pins.{name} = {pin}: the board has pins 0..{len(caps.modes) - 1}"
                )
            if mode not in caps.modes[pin]:
                have = ", ".join(MODE_NAMES.get(m, str(m)) for m in sorted(caps.modes[pin]))
                raise PinMapError(
                    f"pins.{name} = {pin}: the pin cannot be {MODE_NAMES[mode]} "
                    f"(it supports: {have or 'nothing through Firmata'})"
                )
            if name == "servo" and pin > 15:
                raise PinMapError(
                    f"pins.servo = {pin}: a servo write (ANALOG_MESSAGE) addresses pins 0..15"
                )
            if pin in analog_pins:
                raise PinMapError(f"pins.{name} = {pin} is the pin of a potentiometer channel")


@dataclass(frozen=True, slots=True)
class BoardCapabilities:
    """What the board said in its capability response.

    ``modes[pin]`` maps each supported mode to its resolution (bits);
    ``analog_pins[channel]`` is the pin number of analog channel ``channel``
    (the analog-capable pins in pin order, as StandardFirmata numbers them).
    """

    modes: tuple[Mapping[int, int], ...]

    @property
    def analog_pins(self) -> tuple[int, ...]:
        return tuple(p for p, m in enumerate(self.modes) if MODE_ANALOG in m)

    @classmethod
    def from_response(cls, data: list[int] | bytes) -> BoardCapabilities:
        """Parse the body of a CAPABILITY_RESPONSE sysex (after 0x6C, before 0xF7)."""
        pins: list[dict[int, int]] = []
        cur: dict[int, int] = {}
        i = 0
        data = list(data)
        while i < len(data):
            b = data[i]
            if b == 0x7F:
                pins.append(cur)
                cur = {}
                i += 1
            elif i + 1 < len(data):
                cur[b] = data[i + 1]
                i += 2
            else:
                raise PinMapError("the board's capability response is truncated")
        return cls(tuple(pins))


_SECTIONS = {
    "pins": ("finger_pot", "drum_pot", "servo", "relay", "force_select", "foot_switch"),
    "servo": ("min_pulse_us", "max_pulse_us", "min_v", "max_v"),
    "board": (
        "baud",
        "sampling_interval_ms",
        "vref_v",
        "silence_timeout_s",
        "reset_wait_s",
        "answer_timeout_s",
    ),
}
_TYPES = {f.name: f.type for f in fields(PinMap)}


def load_pin_map(
    path: str | Path | None = None,
    *,
    defaults: Mapping[str, object] | None = None,
    **overrides: object,
) -> PinMap:
    """The pin map: :class:`PinMap`'s defaults, then ``defaults``, the TOML file ``path``
    (None: no file), then the ``overrides`` that are not None."""
    values: dict[str, object] = {}
    for key, value in (defaults or {}).items():
        values[key] = _typed(key, key, value)
    if path is not None:
        try:
            with open(path, "rb") as f:
                doc = tomllib.load(f)
        except OSError as exc:
            raise PinMapError(f"pin map {path}: {exc.strerror or exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise PinMapError(f"pin map {path}: not valid TOML ({exc})") from None
        for section, body in doc.items():
            if section not in _SECTIONS or not isinstance(body, dict):
                raise PinMapError(
                    f"pin map {path}: unknown section [{section}]; known: "
                    + ", ".join(f"[{s}]" for s in _SECTIONS)
                )
            for key, value in body.items():
                if key not in _SECTIONS[section]:
                    raise PinMapError(
                        f"pin map {path}: unknown key {section}.{key}; known: "
                        + ", ".join(_SECTIONS[section])
                    )
                values[key] = _typed(f"{section}.{key}", key, value)
    for key, value in overrides.items():
        if value is not None:
            values[key] = _typed(key, key, value)
    return replace(PinMap(), **values)  # type: ignore[arg-type]


def _typed(label: str, key: str, value: object) -> object:
    want = _TYPES[key]
    if want == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise PinMapError(f"{label} must be an integer, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PinMapError(f"{label} must be a number, got {value!r}")
    return float(value)


def _int_in(label: str, value: int, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise PinMapError(f"{_label(label)} must be an integer in {lo}..{hi}, got {value!r}")


def _finite(
    label: str, value: float, *, positive: bool = False, non_negative: bool = False
) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise PinMapError(f"{_label(label)} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise PinMapError(f"{_label(label)} must be > 0, got {value!r}")
    if non_negative and value < 0:
        raise PinMapError(f"{_label(label)} must be >= 0, got {value!r}")


def _label(name: str) -> str:
    if "." in name:
        return name
    for section, keys in _SECTIONS.items():
        if name in keys:
            return f"{section}.{name}"
    return name
