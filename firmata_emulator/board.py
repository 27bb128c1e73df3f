"""An Arduino Uno running StandardFirmata 2.5, as a pure state machine (no I/O, no clock).

Rules of this module: :meth:`EmulatedBoard.feed` takes the bytes the host sent
and returns the bytes the board answers; :meth:`EmulatedBoard.sample` is one
pass of the firmware's sampling branch (analog reports of the enabled
channels) and :meth:`EmulatedBoard.digital_report` the firmware's
check of its digital inputs (a port report when a reported port changed).
The input levels come from outside (the rig), the outputs (pin levels, servo
pulse) are read from the state. Times and pacing are the caller's.

What is answered, as StandardFirmata 2.5 does (Uno: 20 pins, D0/D1 are the
serial port, A0..A5 are pins 14..19, PWM on 3, 5, 6, 9, 10, 11, I2C on 18, 19):

* on start, unasked (StandardFirmata's ``setup()``): ``F9 02 05`` and the
  firmware report below (:func:`startup_messages`);
* 0xF9 REPORT_VERSION query -> ``F9 02 05``;
* sysex 0x79 REPORT_FIRMWARE -> version and "StandardFirmata.ino" (14-bit chars);
* sysex 0x6B CAPABILITY_QUERY -> 0x6C: per pin INPUT 1, PULLUP 1, OUTPUT 1,
  ANALOG 10, PWM 8, SERVO 14, I2C 1 as the pin allows, each pin ended by 0x7F;
* sysex 0x69 ANALOG_MAPPING_QUERY -> 0x6A: the channel of each pin, 127 = none;
* sysex 0x6D PIN_STATE_QUERY -> 0x6E: pin, mode, state;
* sysex 0x7A SAMPLING_INTERVAL (minimum 1 ms);
* 0xC0|ch REPORT_ANALOG (on: the value is sent at once), 0xD0|port
  REPORT_DIGITAL (on: the port is sent at once);
* 0xF4 SET_PIN_MODE (leaving SERVO detaches the servo; OUTPUT drives LOW;
  PULLUP and INPUT count as inputs of their port);
* 0x90|port DIGITAL_MESSAGE (writes OUTPUT pins only), 0xF5 SET_DIGITAL_PIN_VALUE;
* 0xE0|pin ANALOG_MESSAGE and sysex 0x6F EXTENDED_ANALOG: servo write (a value
  below 544 is an angle in degrees, otherwise a pulse in µs, clamped to the
  attached range), PWM duty;
* sysex 0x70 SERVO_CONFIG: (re)attach with the given pulse range;
* 0xFF SYSTEM_RESET: everything back to the power-on state.

The parser follows Firmata's: a command byte always starts a new message,
data bytes without a command are dropped, an unknown sysex is ignored.
Counters of what was dropped are kept (:attr:`EmulatedBoard.dropped`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["EmulatedBoard", "UNO_PINS", "two_bytes"]

# messages
DIGITAL_MESSAGE = 0x90
ANALOG_MESSAGE = 0xE0
REPORT_ANALOG = 0xC0
REPORT_DIGITAL = 0xD0
START_SYSEX = 0xF0
SET_PIN_MODE = 0xF4
SET_DIGITAL_PIN_VALUE = 0xF5
END_SYSEX = 0xF7
REPORT_VERSION = 0xF9
SYSTEM_RESET = 0xFF
# sysex
ANALOG_MAPPING_QUERY = 0x69
ANALOG_MAPPING_RESPONSE = 0x6A
CAPABILITY_QUERY = 0x6B
CAPABILITY_RESPONSE = 0x6C
PIN_STATE_QUERY = 0x6D
PIN_STATE_RESPONSE = 0x6E
EXTENDED_ANALOG = 0x6F
SERVO_CONFIG = 0x70
STRING_DATA = 0x71
REPORT_FIRMWARE = 0x79
SAMPLING_INTERVAL = 0x7A
# pin modes
INPUT, OUTPUT, ANALOG, PWM, SERVO, I2C, PULLUP = 0, 1, 2, 3, 4, 6, 11

PROTOCOL_VERSION = (2, 5)
FIRMWARE_VERSION = (2, 5)
FIRMWARE_NAME = "StandardFirmata.ino"
MIN_PULSE_US, MAX_PULSE_US = 544, 2400
MINIMUM_SAMPLING_INTERVAL_MS = 1
DEFAULT_SAMPLING_INTERVAL_MS = 19

UNO_PINS = 20
UNO_ANALOG_FIRST = 14
UNO_PWM = frozenset({3, 5, 6, 9, 10, 11})
UNO_I2C = frozenset({18, 19})

#: bytes each non-sysex command takes after its command byte
_DATA_BYTES = {
    DIGITAL_MESSAGE: 2,
    ANALOG_MESSAGE: 2,
    REPORT_ANALOG: 1,
    REPORT_DIGITAL: 1,
    SET_PIN_MODE: 2,
    SET_DIGITAL_PIN_VALUE: 2,
    REPORT_VERSION: 0,
    SYSTEM_RESET: 0,
}


def two_bytes(value: int) -> bytes:
    """``value`` (0..16383) as Firmata's 7-bit LSB, 7-bit MSB."""
    return bytes([value & 0x7F, (value >> 7) & 0x7F])


def version_report() -> bytes:
    """REPORT_VERSION: the protocol's major and minor version."""
    return bytes([REPORT_VERSION, *PROTOCOL_VERSION])


def firmware_report() -> bytes:
    """The REPORT_FIRMWARE sysex: the firmware's version and its name in 14-bit chars."""
    name = b"".join(two_bytes(ord(c)) for c in FIRMWARE_NAME)
    return bytes([START_SYSEX, REPORT_FIRMWARE, *FIRMWARE_VERSION]) + name + bytes([END_SYSEX])


def startup_messages() -> bytes:
    """What StandardFirmata sends unasked when it starts: its ``setup()`` calls
    ``Firmata.begin()``, which sends the protocol version, then the firmware
    report (an auto-reset board starts, and sends them, when its host opens the
    port)."""
    return version_report() + firmware_report()


def _is_digital(pin: int) -> bool:
    return 2 <= pin < UNO_PINS


def _analog_channel(pin: int) -> int | None:
    return pin - UNO_ANALOG_FIRST if UNO_ANALOG_FIRST <= pin < UNO_PINS else None


@dataclass
class Servo:
    """An attached servo: its pulse range and the pulse it is driven at (None: no write yet)."""

    min_us: int = MIN_PULSE_US
    max_us: int = MAX_PULSE_US
    pulse_us: int | None = None

    def write(self, value: int) -> None:
        # Arduino's Servo.write: below MIN_PULSE_WIDTH it is an angle in degrees
        if value < MIN_PULSE_US:
            angle = min(max(value, 0), 180)
            self.pulse_us = round(self.min_us + angle * (self.max_us - self.min_us) / 180)
        else:
            self.pulse_us = min(max(value, self.min_us), self.max_us)


@dataclass
class EmulatedBoard:
    """StandardFirmata's state: pin modes and levels, servos, reporting, sampling interval."""

    pins: int = UNO_PINS
    modes: list[int] = field(default_factory=list)
    levels: list[int] = field(default_factory=list)  # written output levels (OUTPUT pins)
    servos: dict[int, Servo] = field(default_factory=dict)
    pwm: dict[int, int] = field(default_factory=dict)
    analog_reporting: set[int] = field(default_factory=set)
    digital_reporting: set[int] = field(default_factory=set)
    sampling_interval_ms: int = DEFAULT_SAMPLING_INTERVAL_MS
    previous_ports: dict[int, int] = field(default_factory=dict)
    dropped: int = 0  # data bytes without a command, truncated or unknown messages
    received: int = 0  # whole messages understood
    writes: int = 0  # output changes (digital, servo, pwm, modes)
    analog_writes: int = 0  # ANALOG_MESSAGE / EXTENDED_ANALOG messages received

    def __post_init__(self) -> None:
        self._buf: list[int] = []
        self._cmd: int | None = None
        self._sysex = False
        self.just_enabled: set[int] = set()
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """SYSTEM_RESET / power-on: digital pins OUTPUT LOW, analog pins ANALOG, no reports."""
        self.modes = [
            ANALOG if _analog_channel(p) is not None else (OUTPUT if _is_digital(p) else -1)
            for p in range(self.pins)
        ]
        self.levels = [0] * self.pins
        self.servos.clear()
        self.pwm.clear()
        self.analog_reporting.clear()
        self.digital_reporting.clear()
        self.previous_ports.clear()
        self.sampling_interval_ms = DEFAULT_SAMPLING_INTERVAL_MS

    def output_level(self, pin: int) -> int:
        """The level the pin drives: its written level if OUTPUT, else 0 (not driving)."""
        return self.levels[pin] if self.modes[pin] == OUTPUT else 0

    def servo_pulse_us(self, pin: int) -> int | None:
        """The servo's pulse on ``pin``, or None when it is detached or never written."""
        s = self.servos.get(pin)
        return None if s is None else s.pulse_us

    def input_pins(self) -> list[int]:
        return [p for p in range(self.pins) if self.modes[p] in (INPUT, PULLUP)]

    # ------------------------------------------------------------------ input
    def feed(self, data: bytes) -> bytes:
        """Parse the host's ``data``; return the board's answers (possibly empty)."""
        out = bytearray()
        for b in data:
            if self._sysex:
                if b == END_SYSEX:
                    self._sysex = False
                    out += self._on_sysex(self._buf)
                    self._buf = []
                elif b & 0x80:
                    # a command byte inside a sysex: the sysex is lost, the byte starts anew
                    self.dropped += 1
                    self._sysex = False
                    self._buf = []
                    out += self._start(b)
                else:
                    self._buf.append(b)
                continue
            if b & 0x80:
                if self._cmd is not None:
                    self.dropped += 1  # the previous message was cut short
                out += self._start(b)
                continue
            if self._cmd is None:
                self.dropped += 1
                continue
            self._buf.append(b)
            if len(self._buf) == _DATA_BYTES[self._cmd & (0xF0 if self._cmd < 0xF0 else 0xFF)]:
                cmd, buf = self._cmd, self._buf
                self._cmd, self._buf = None, []
                out += self._on_message(cmd, buf)
        return bytes(out)

    def _start(self, b: int) -> bytes:
        self._cmd, self._buf = None, []
        if b == START_SYSEX:
            self._sysex = True
            return b""
        key = b & 0xF0 if b < 0xF0 else b
        if key not in _DATA_BYTES:
            self.dropped += 1
            return b""
        if _DATA_BYTES[key] == 0:
            return self._on_message(b, [])
        self._cmd = b
        return b""

    def _on_message(self, cmd: int, d: list[int]) -> bytes:
        self.received += 1
        if cmd == REPORT_VERSION:
            return version_report()
        if cmd == SYSTEM_RESET:
            self.reset()
            self.writes += 1
            return b""
        if cmd == SET_PIN_MODE:
            self.set_pin_mode(d[0], d[1])
            return b""
        if cmd == SET_DIGITAL_PIN_VALUE:
            pin = d[0]
            if pin < self.pins and self.modes[pin] == OUTPUT:
                self._set_level(pin, d[1] & 1)
            return b""
        hi, lo = cmd & 0xF0, cmd & 0x0F
        value = d[0] | (d[1] << 7) if len(d) == 2 else 0
        if hi == DIGITAL_MESSAGE:
            for bit in range(8):
                pin = lo * 8 + bit
                if pin < self.pins and _is_digital(pin) and self.modes[pin] == OUTPUT:
                    self._set_level(pin, (value >> bit) & 1)
            return b""
        if hi == ANALOG_MESSAGE:
            self.analog_write(lo, value)
            return b""
        if hi == REPORT_ANALOG:
            if d[0]:
                self.analog_reporting.add(lo)
                self.just_enabled.add(lo)  # the caller sends the value at once (it has the inputs)
                return b""
            self.analog_reporting.discard(lo)
            return b""
        if hi == REPORT_DIGITAL:
            if d[0]:
                self.digital_reporting.add(lo)
                self.previous_ports.pop(lo, None)  # sent at once by digital_report
            else:
                self.digital_reporting.discard(lo)
            return b""
        return b""  # unreachable: _start admits only known commands

    def _on_sysex(self, d: list[int]) -> bytes:
        if not d:
            self.dropped += 1
            return b""
        cmd, args = d[0], d[1:]
        self.received += 1
        if cmd == REPORT_FIRMWARE:
            return firmware_report()
        if cmd == CAPABILITY_QUERY:
            body = bytearray([START_SYSEX, CAPABILITY_RESPONSE])
            for pin in range(self.pins):
                if _is_digital(pin):
                    body += bytes([INPUT, 1, PULLUP, 1, OUTPUT, 1])
                if _analog_channel(pin) is not None:
                    body += bytes([ANALOG, 10])
                if pin in UNO_PWM:
                    body += bytes([PWM, 8])
                if _is_digital(pin):
                    body += bytes([SERVO, 14])
                if pin in UNO_I2C:
                    body += bytes([I2C, 1])
                body.append(0x7F)
            body.append(END_SYSEX)
            return bytes(body)
        if cmd == ANALOG_MAPPING_QUERY:
            chans = [_analog_channel(p) for p in range(self.pins)]
            return bytes(
                [START_SYSEX, ANALOG_MAPPING_RESPONSE]
                + [127 if c is None else c for c in chans]
                + [END_SYSEX]
            )
        if cmd == PIN_STATE_QUERY and args:
            pin = args[0]
            if pin >= self.pins:
                return b""
            mode = self.modes[pin]
            if mode == SERVO:
                state = self.servo_pulse_us(pin) or 0
            elif mode == PWM:
                state = self.pwm.get(pin, 0)
            else:
                state = self.levels[pin]
            return bytes(
                [START_SYSEX, PIN_STATE_RESPONSE, pin, max(mode, 0) & 0x7F]
                + list(two_bytes(state))
                + [END_SYSEX]
            )
        if cmd == SAMPLING_INTERVAL and len(args) >= 2:
            self.sampling_interval_ms = max(
                args[0] | (args[1] << 7), MINIMUM_SAMPLING_INTERVAL_MS
            )
            return b""
        if cmd == SERVO_CONFIG and len(args) >= 5:
            pin = args[0]
            if _is_digital(pin):
                lo_us = args[1] | (args[2] << 7)
                hi_us = args[3] | (args[4] << 7)
                self.servos[pin] = Servo(lo_us, hi_us)
                self.modes[pin] = SERVO
                self.writes += 1
            return b""
        if cmd == EXTENDED_ANALOG and len(args) >= 2:
            value = 0
            for i, b in enumerate(args[1:4]):
                value |= b << (7 * i)
            self.analog_write(args[0], value)
            return b""
        self.received -= 1
        self.dropped += 1  # unknown or short sysex: StandardFirmata ignores it
        return b""

    # ---------------------------------------------------------------- actions
    def set_pin_mode(self, pin: int, mode: int) -> None:
        if pin >= self.pins:
            return
        if pin in self.servos and mode != SERVO:
            del self.servos[pin]  # detach
        ch = _analog_channel(pin)
        if ch is not None:
            if mode == ANALOG:
                self.analog_reporting.add(ch)
            else:
                self.analog_reporting.discard(ch)
        if not _is_digital(pin) and mode != ANALOG:
            return
        if mode == OUTPUT:
            self.levels[pin] = 0
        elif mode == SERVO:
            self.servos.setdefault(pin, Servo())
        elif mode == PWM:
            if pin not in UNO_PWM:
                return
            self.pwm[pin] = 0
        elif mode == ANALOG and ch is None:
            return
        elif mode not in (INPUT, PULLUP, ANALOG, I2C):
            return  # "Unknown pin mode": StandardFirmata leaves the pin as it was
        self.modes[pin] = mode
        self.writes += 1

    def analog_write(self, pin: int, value: int) -> None:
        self.analog_writes += 1
        if pin >= self.pins:
            return
        if self.modes[pin] == SERVO and pin in self.servos:
            self.servos[pin].write(value)
            self.writes += 1
        elif self.modes[pin] == PWM:
            self.pwm[pin] = min(value, 255)
            self.writes += 1

    def _set_level(self, pin: int, level: int) -> None:
        if self.levels[pin] != level:
            self.writes += 1
        self.levels[pin] = level

    # ----------------------------------------------------------------- output
    def sample(self, counts: dict[int, int], channels: set[int] | None = None) -> bytes:
        """ANALOG_MESSAGEs for the reported channels (or ``channels``), ``counts`` 0..1023."""
        out = bytearray()
        for ch in sorted(self.analog_reporting if channels is None else channels):
            pin = UNO_ANALOG_FIRST + ch
            if pin < self.pins and self.modes[pin] == ANALOG and ch in counts:
                v = min(max(int(counts[ch]), 0), 1023)
                out += bytes([ANALOG_MESSAGE | (ch & 0x0F), v & 0x7F, (v >> 7) & 0x7F])
        return bytes(out)

    def digital_report(self, input_levels: dict[int, int]) -> bytes:
        """DIGITAL_MESSAGEs for reported ports whose input pins changed since last sent."""
        out = bytearray()
        for port in sorted(self.digital_reporting):
            value = 0
            for bit in range(8):
                pin = port * 8 + bit
                if pin < self.pins and self.modes[pin] in (INPUT, PULLUP):
                    level = input_levels.get(pin, 1 if self.modes[pin] == PULLUP else 0)
                    value |= (level & 1) << bit
            if self.previous_ports.get(port) != value:
                self.previous_ports[port] = value
                out += bytes([DIGITAL_MESSAGE | port, value & 0x7F, (value >> 7) & 0x7F])
        return bytes(out)
