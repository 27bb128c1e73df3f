"""The per-cycle CSV log: one row per control cycle, units in the header.

Rules of this module: it formats and writes rows; it decides nothing. The
file is opened line-buffered, so every row reaches the operating system as
soon as it is written: a crash (or SIGKILL) loses at most the row being
written. The same file is what the ``replay`` backend reads back
(:mod:`haptic_pc.replay`), so the raw potentiometer volts and the inputs are
logged, not only the degrees.

Columns (the unit is the suffix of each name; flags are 0/1):

=================  =======================================================
``t_s``            the reading's time, s
``finger_pot_v``   raw finger potentiometer, V
``drum_pot_v``     raw drum potentiometer, V
``beta_deg``       calibrated finger bend, deg
``beta_dot_deg_s`` its rate, deg/s
``drum_deg``       measured drum position, deg
``gamma_deg``      drum target, deg
``mode``           free / hold / force / safe
``cmd_byte``       latest valid command byte received (empty: none yet)
``force_pct``      latest force code, % of F_max (empty after an alpha code)
``duty``           PWM duty after safety, 0..1
``drive``          off / position / force (what the device was told)
``motor_on``       relay state written this cycle
``servo_v``        servo set-point written, V
``report_byte``    byte sent to the display this cycle (empty: none)
``foot_switch``    pedal pressed
``kill``           kill input active
``watchdog``       link watchdog in its safe state
``armed``          safe start passed, force allowed
``clamped``        the force clamp acted
=================  =======================================================
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TextIO

from shared.device import SensorReading

from .core import CycleResult

__all__ = ["COLUMNS", "CycleLog", "row_cells"]

COLUMNS = (
    "t_s",
    "finger_pot_v",
    "drum_pot_v",
    "beta_deg",
    "beta_dot_deg_s",
    "drum_deg",
    "gamma_deg",
    "mode",
    "cmd_byte",
    "force_pct",
    "duty",
    "drive",
    "motor_on",
    "servo_v",
    "report_byte",
    "foot_switch",
    "kill",
    "watchdog",
    "armed",
    "clamped",
)


def _f(x: float, digits: int) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else "nan"


def _opt(x: int | None) -> str:
    return "" if x is None else str(x)


class CycleLog:
    """Writes one CSV row per cycle to ``path`` (line-buffered; see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: TextIO = open(self.path, "w", buffering=1, newline="")  # noqa: SIM115
        self._file.write(",".join(COLUMNS) + "\n")
        self.rows = 0

    def write(self, reading: SensorReading, res: CycleResult) -> None:
        """Append the row for one cycle."""
        self._file.write(",".join(row_cells(reading, res)) + "\n")
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> CycleLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def row_cells(reading: SensorReading, res: CycleResult) -> tuple[str, ...]:
    """One cycle's cells, in :data:`COLUMNS` order."""
    c = res.command
    return (
        _f(res.t_s, 6),
        _f(reading.finger_pot_v, 5),
        _f(reading.drum_pot_v, 5),
        _f(res.beta_deg, 3),
        _f(res.beta_dot_deg_s, 2),
        _f(res.drum_deg, 3),
        _f(res.gamma_deg, 3),
        res.mode.value,
        _opt(res.last_command_byte),
        _opt(res.force_percent),
        _f(res.duty, 4),
        c.mode.value,
        "1" if c.motor_on else "0",
        _f(c.servo_target_v, 5),
        _opt(res.report_byte),
        "1" if res.foot_switch else "0",
        "1" if res.kill else "0",
        "1" if res.watchdog else "0",
        "1" if res.armed else "0",
        "1" if res.clamped else "0",
    )
