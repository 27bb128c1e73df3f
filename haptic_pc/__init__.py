"""haptic_pc: the device machine (docs/control_laws.md).

Reads the finger, runs the contact drum's control loop at a fixed rate and
exchanges one byte each way with vr_pc every ``f`` cycles.

Modules, each about one idea:

* :mod:`shared.device` (in ``shared``, so backends need not import this
  package) — the device interface (readings, commands, the checked public
  step), re-exported here; :mod:`~haptic_pc.backends` — backends by name,
  imported lazily (``simulated`` in :mod:`~haptic_pc.simulated`, ``replay``
  in :mod:`~haptic_pc.replay`).
* :mod:`~haptic_pc.calibration` — eq. 3.1, the 20-deg drum map, the file.
* :mod:`~haptic_pc.controllers` — DECAFF-A, DECAFF-B, traditional, braking
  pulse, passivity observer/controller (pure).
* :mod:`~haptic_pc.pwm` — nested-loop and error-accumulating modulators.
* :mod:`~haptic_pc.safety` — kill, foot switch, watchdog, safe start, clamp.
* :mod:`~haptic_pc.core` — :class:`HapticCore`, the pure per-cycle pipeline.
* :mod:`~haptic_pc.loop` — the real-time loop (clock, endpoint, log);
  :mod:`~haptic_pc.cycle_log` — the CSV log; :mod:`~haptic_pc.cli` — ``haptic-pc``.

Importing this package imports neither the simulation nor pyserial, nor
vr_pc: both machines in one process (the lockstep runs) are composed by the
top-level ``lockstep`` package.
"""

from shared.device import (
    ActuatorCommand,
    CommandRejected,
    Device,
    DeviceError,
    DriveMode,
    EndOfInput,
    HandDevice,
    HandReading,
    OneFingerHand,
    SensorReading,
    checked_command,
    safe_command,
)

from .calibration import Calibration, CalibrationError, DrumMap, FingerCalibration
from .controllers import (
    CONTROLLERS,
    BrakingPulse,
    Controller,
    ControlMode,
    ControlOutput,
    DecaffA,
    DecaffB,
    ExchangeContext,
    FingerState,
    PassivityControlled,
    Traditional,
    make_controller,
)
from .core import CoreConfig, CycleResult, HapticCore, exchange_every_for
from .hand import ChannelCheck, HandCore, HandCycleResult
from .pwm import ErrorAccumulatingPwm, NestedLoopPwm, make_modulator
from .safety import SafetyConfig

__all__ = [
    "CONTROLLERS",
    "ActuatorCommand",
    "ChannelCheck",
    "HandCore",
    "HandCycleResult",
    "HandDevice",
    "HandReading",
    "OneFingerHand",
    "BrakingPulse",
    "Calibration",
    "CalibrationError",
    "CommandRejected",
    "ControlMode",
    "ControlOutput",
    "Controller",
    "CoreConfig",
    "CycleResult",
    "DecaffA",
    "DecaffB",
    "Device",
    "DeviceError",
    "DriveMode",
    "DrumMap",
    "EndOfInput",
    "ErrorAccumulatingPwm",
    "ExchangeContext",
    "FingerCalibration",
    "FingerState",
    "HapticCore",
    "NestedLoopPwm",
    "PassivityControlled",
    "SafetyConfig",
    "SensorReading",
    "Traditional",
    "checked_command",
    "exchange_every_for",
    "make_controller",
    "make_modulator",
    "safe_command",
]
