"""The device contract: what haptic_pc reads from and writes to the hardware.

This module is the contract between the controllers and any device backend
(the simulated device in :mod:`simulation`, a replayed log, or a real
data-acquisition board). The controllers never know which one they talk to.

Rules of this module:

* It holds plain data (frozen dataclasses) and one abstract class. No I/O,
  no clocks, no numpy.
* Everything is in the units the hardware speaks: potentiometer voltages
  (V), relay states (bool), time (s). Degrees appear only after calibration,
  which is haptic_pc's job, not the backend's.
* A backend only reads sensors and sets outputs. Clamping, NaN checks and the
  safe state are done *before* ``write`` by :func:`checked_command` (the public
  step), so a backend may assume every command it sees is valid.

A real DAQ backend needs, per finger: two ADC channels (finger bend
potentiometer, contact-drum potentiometer), one digital output for the motor
relay, one for the motor direction, one analog output (or a serial command)
for the drum's position-servo set-point, and one digital input for the foot
switch (the source's normally-open pedal in series with the motor supply).
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass

__all__ = [
    "ActuatorCommand",
    "CommandRejected",
    "Device",
    "DriveMode",
    "SensorReading",
    "checked_command",
]


class DriveMode(enum.Enum):
    """How the contact drum's motor is driven this cycle."""

    #: Motor unpowered; the drum neither holds nor pushes.
    OFF = "off"
    #: The drum's position servo drives toward ``servo_target_v``.
    POSITION = "position"
    #: Force control: the relay is on or off this cycle (PWM), pushing the drum
    #: against flexion with the motor's full force while on.
    FORCE = "force"


@dataclass(frozen=True, slots=True)
class SensorReading:
    """One sample of the device's inputs.

    Attributes:
        t_s: time of the sample, seconds, on the backend's clock.
        finger_pot_v: finger bend potentiometer voltage, V (0..5 on the
            source's board).
        drum_pot_v: contact-drum potentiometer voltage, V.
        foot_switch_pressed: True while the operator holds the pedal down;
            force display is allowed only then.
        kill: True when an emergency-stop input is active; the motor must be
            cut in the same cycle.
    """

    t_s: float
    finger_pot_v: float
    drum_pot_v: float
    foot_switch_pressed: bool = True
    kill: bool = False


@dataclass(frozen=True, slots=True)
class ActuatorCommand:
    """One cycle's outputs to the device.

    Attributes:
        mode: how the drum is driven (see :class:`DriveMode`).
        servo_target_v: drum position set-point as a drum-potentiometer
            voltage, V. Used in ``POSITION`` mode; kept (and still valid) in
            the others so a mode switch has a defined target.
        motor_on: the motor relay state this cycle. In ``FORCE`` mode this is
            the PWM output; in ``POSITION`` mode the servo drives the motor
            and this must be True; in ``OFF`` mode it must be False.
        direction: +1 pushes the drum against flexion (toward extension, the
            force the finger feels), -1 retracts it. Only +1 is allowed in
            ``FORCE`` mode.
    """

    mode: DriveMode
    servo_target_v: float
    motor_on: bool
    direction: int = 1


#: The command every backend falls back to: motor off, nothing pushed.
def safe_command(servo_target_v: float) -> ActuatorCommand:
    return ActuatorCommand(DriveMode.OFF, servo_target_v, False, 1)


class CommandRejected(ValueError):
    """A command failed validation; it was not sent to the device."""


def checked_command(
    cmd: ActuatorCommand, *, servo_min_v: float, servo_max_v: float
) -> ActuatorCommand:
    """Validate and clamp ``cmd`` to the device's limits.

    The servo target is clamped into ``[servo_min_v, servo_max_v]``. A NaN or
    infinite target, a wrong type, an unknown direction, a relay state that
    contradicts the mode, or reverse drive in force mode raises
    :class:`CommandRejected`; the caller then sends a safe command instead.
    Nothing unvalidated reaches the actuator.
    """
    if not isinstance(cmd, ActuatorCommand):
        raise CommandRejected(f"not an ActuatorCommand: {cmd!r}")
    if not isinstance(cmd.mode, DriveMode):
        raise CommandRejected(f"unknown drive mode {cmd.mode!r}")
    target = cmd.servo_target_v
    if isinstance(target, bool) or not isinstance(target, (int, float)):
        raise CommandRejected(f"servo target must be a number of volts, got {target!r}")
    if not math.isfinite(target):
        raise CommandRejected(f"servo target is not finite: {target!r}")
    if cmd.direction not in (1, -1) or isinstance(cmd.direction, bool):
        raise CommandRejected(f"direction must be +1 or -1, got {cmd.direction!r}")
    if not isinstance(cmd.motor_on, bool):
        raise CommandRejected(f"motor_on must be a bool, got {cmd.motor_on!r}")
    if cmd.mode is DriveMode.OFF and cmd.motor_on:
        raise CommandRejected("motor_on is True in OFF mode")
    if cmd.mode is DriveMode.POSITION and not cmd.motor_on:
        raise CommandRejected("motor_on is False in POSITION mode (use OFF)")
    if cmd.mode is DriveMode.FORCE and cmd.direction != 1:
        raise CommandRejected("reverse drive is not allowed in FORCE mode")
    lo, hi = min(servo_min_v, servo_max_v), max(servo_min_v, servo_max_v)
    clamped = min(max(float(target), lo), hi)
    if clamped == target and type(target) is float:
        return cmd
    return ActuatorCommand(cmd.mode, clamped, cmd.motor_on, cmd.direction)


class Device(abc.ABC):
    """A device backend: sensors in, actuator outputs out.

    The control loop calls, once per cycle and in this order,
    ``read(t_s)`` then ``write(cmd)``. ``t_s`` is the loop's clock (seconds
    since the loop started); a simulated backend advances its world to that
    time, a real backend may ignore it and stamp the sample with its own
    clock. ``write`` receives only commands that passed
    :func:`checked_command`.

    Backends raise :class:`DeviceError` (or a subclass) for hardware faults;
    the loop then goes to its safe state. ``close`` must leave the motor off.
    """

    #: Registry name of the backend (``"simulated"``, ``"replay"``, ...).
    name: str = "abstract"

    #: Servo set-point limits in volts (the drum pot's mechanical range).
    servo_min_v: float = 0.0
    servo_max_v: float = 5.0

    @abc.abstractmethod
    def read(self, t_s: float) -> SensorReading:
        """Sample the sensors at loop time ``t_s`` (s)."""

    @abc.abstractmethod
    def write(self, cmd: ActuatorCommand) -> None:
        """Apply ``cmd`` until the next call."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the hardware, motor off."""

    def __enter__(self) -> Device:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DeviceError(RuntimeError):
    """The hardware (or its simulation) failed; the loop must go safe."""


class EndOfInput(DeviceError):
    """The backend has no more samples (a replayed log ended): stop cleanly, motor off."""


__all__ += ["DeviceError", "EndOfInput", "safe_command"]


# -- several fingers: a hand ---------------------------------------------------------


@dataclass(frozen=True, slots=True)
class HandReading:
    """One sample of a hand's inputs: finger i's pots in slot i, one pedal and one kill.

    Attributes:
        t_s: time of the sample, s (every finger's: one sample of the whole hand).
        finger_pot_v: each finger's bend potentiometer voltage, V.
        drum_pot_v: each finger's contact-drum potentiometer voltage, V.
        foot_switch_pressed: the hand's one pedal (force display only while held).
        kill: the hand's one emergency-stop input.
        channel_faults: per finger, why the backend distrusts that finger's channel
            ("" = none): a stuck encoder, an ADC channel gone silent. The finger's
            readings are then treated as invalid (it goes safe alone); the other
            fingers run on. Empty tuple: no fault on any finger.
    """

    t_s: float
    finger_pot_v: tuple[float, ...]
    drum_pot_v: tuple[float, ...]
    foot_switch_pressed: bool = True
    kill: bool = False
    channel_faults: tuple[str, ...] = ()

    @property
    def fingers(self) -> int:
        return len(self.finger_pot_v)

    def fault(self, finger: int) -> str:
        """Finger ``finger``'s channel fault ("" = none)."""
        return self.channel_faults[finger] if self.channel_faults else ""

    def finger(self, i: int) -> SensorReading:
        """Finger ``i``'s reading as one-finger hardware gives it (the hand's pedal and
        kill); a faulted channel reads NaN volts, which calibration refuses."""
        if self.fault(i):
            return SensorReading(self.t_s, math.nan, math.nan, self.foot_switch_pressed, self.kill)
        return SensorReading(
            self.t_s,
            self.finger_pot_v[i],
            self.drum_pot_v[i],
            self.foot_switch_pressed,
            self.kill,
        )


class HandDevice(abc.ABC):
    """A backend for N fingers (1..5): one read of every finger, one write of every drum.

    Per cycle, in this order: ``read_hand(t_s)`` then ``write_hand(commands)``
    with one :func:`checked_command`-validated :class:`ActuatorCommand` per
    finger (finger i's in slot i). The servo limits are per finger
    (``servo_min_v[i]``, ``servo_max_v[i]``). Raising :class:`DeviceError`
    fails the whole hand (the loop goes safe); a fault of one finger's channel
    is reported in :attr:`HandReading.channel_faults` instead. ``close`` leaves
    every motor off. A one-finger :class:`Device` is a hand of one through
    :class:`OneFingerHand`.
    """

    name: str = "abstract-hand"

    @property
    @abc.abstractmethod
    def fingers(self) -> int:
        """N, the fingers this device drives."""

    @property
    def servo_min_v(self) -> tuple[float, ...]:
        return (0.0,) * self.fingers

    @property
    def servo_max_v(self) -> tuple[float, ...]:
        return (5.0,) * self.fingers

    @abc.abstractmethod
    def read_hand(self, t_s: float) -> HandReading:
        """Sample every finger's sensors at loop time ``t_s`` (s)."""

    @abc.abstractmethod
    def write_hand(self, commands: tuple[ActuatorCommand, ...]) -> None:
        """Apply finger i's ``commands[i]`` until the next call."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release the hardware, every motor off."""

    def __enter__(self) -> HandDevice:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class OneFingerHand(HandDevice):
    """Today's one-finger :class:`Device` seen as a hand of one (finger 0)."""

    def __init__(self, device: Device) -> None:
        self.device = device
        self.name = device.name

    @property
    def fingers(self) -> int:
        return 1

    @property
    def servo_min_v(self) -> tuple[float, ...]:
        return (self.device.servo_min_v,)

    @property
    def servo_max_v(self) -> tuple[float, ...]:
        return (self.device.servo_max_v,)

    def read_hand(self, t_s: float) -> HandReading:
        r = self.device.read(t_s)
        return HandReading(
            r.t_s, (r.finger_pot_v,), (r.drum_pot_v,), r.foot_switch_pressed, r.kill
        )

    def write_hand(self, commands: tuple[ActuatorCommand, ...]) -> None:
        if len(commands) != 1:
            raise ValueError(f"a one-finger device takes one command, got {len(commands)}")
        self.device.write(commands[0])

    def close(self) -> None:
        self.device.close()


__all__ += ["HandDevice", "HandReading", "OneFingerHand"]
