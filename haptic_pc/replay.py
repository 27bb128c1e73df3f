"""The ``replay`` backend: plays a recorded cycle log back as a device.

Rules of this module: it reads a CSV written by :class:`~haptic_pc.cycle_log.CycleLog`
(or any CSV with at least ``t_s``, ``finger_pot_v`` and ``drum_pot_v``
columns) and serves its rows as :class:`~shared.device.SensorReading`
values. Time is the log's, shifted so its first row is at ``t = 0``: a read at
``t_s`` returns the last row at or before it (sample-and-hold). Past the last
row it raises :class:`~shared.device.EndOfInput`, which the loop treats as
a clean end of run. Commands written to it are kept in :attr:`ReplayDevice.commands`
(the recorded run's finger does not react to them: it is a recording).

What it does not model: the finger's response to a different controller. A
replay re-examines what the haptic side would have decided given the same
sensor history — calibration, controller, safety and PWM changes — not a new
physical interaction.
"""

from __future__ import annotations

import bisect
import csv
from pathlib import Path

from shared.device import ActuatorCommand, Device, DeviceError, EndOfInput, SensorReading

__all__ = ["ReplayDevice", "ReplayError"]

REQUIRED = ("t_s", "finger_pot_v", "drum_pot_v")


class ReplayError(DeviceError):
    """The log cannot be replayed (missing file, missing column, bad number)."""


def _flag(value: str | None, default: bool) -> bool:
    if value is None or value == "":
        return default
    return value.strip() not in ("0", "false", "False")


class ReplayDevice(Device):
    """Serves a recorded log's sensor rows (see the module docstring).

    Args:
        path: the CSV log.
        keep_commands: remember every command written (for comparisons).
        finger: in a hand's log (:mod:`haptic_pc.hand_log`), the finger to replay
            (its index, 0-based: 0 replays the ``finger1_*`` columns, with the hand's pedal
            and kill);
            None: a one-finger log.
    """

    name = "replay"

    def __init__(
        self, path: str | Path, *, keep_commands: bool = True, finger: int | None = None
    ) -> None:
        self.path = Path(path)
        try:
            if finger is None:
                with open(self.path, newline="") as f:
                    rows = list(csv.DictReader(f))
            else:
                from .hand_log import finger_rows

                rows = finger_rows(self.path, finger)
        except ValueError as exc:
            raise ReplayError(str(exc)) from exc
        except OSError as exc:
            raise ReplayError(f"cannot read replay log {str(self.path)!r}: {exc}") from exc
        if not rows:
            raise ReplayError(f"replay log {str(self.path)!r} has no rows")
        missing = [c for c in REQUIRED if c not in rows[0]]
        if missing:
            raise ReplayError(
                f"replay log {str(self.path)!r} lacks column(s) {', '.join(missing)}; "
                "record it with haptic-pc --log"
            )
        self._t: list[float] = []
        self._readings: list[SensorReading] = []
        for i, row in enumerate(rows):
            try:
                t = float(row["t_s"])
                reading = SensorReading(
                    t,
                    float(row["finger_pot_v"]),
                    float(row["drum_pot_v"]),
                    _flag(row.get("foot_switch"), True),
                    _flag(row.get("kill"), False),
                )
            except (TypeError, ValueError) as exc:
                if i == len(rows) - 1:
                    break  # a truncated last row (the run crashed mid-write)
                raise ReplayError(f"{self.path}: row {i + 2}: {exc}") from exc
            self._t.append(t)
            self._readings.append(reading)
        if not self._t:
            raise ReplayError(f"replay log {str(self.path)!r} has no complete rows")
        self._t0 = self._t[0]
        self.duration_s = self._t[-1] - self._t0
        self._period_s = self.duration_s / max(len(self._t) - 1, 1)
        self.keep_commands = keep_commands
        self.commands: list[ActuatorCommand] = []

    def __len__(self) -> int:
        return len(self._t)

    def read(self, t_s: float) -> SensorReading:
        t_log = self._t0 + t_s
        if t_s > self.duration_s + self._period_s / 2:
            raise EndOfInput(f"replay of {self.path.name} ended after {self.duration_s:.3f} s")
        i = max(0, bisect.bisect_right(self._t, t_log + 1e-9) - 1)
        r = self._readings[i]
        return SensorReading(t_s, r.finger_pot_v, r.drum_pot_v, r.foot_switch_pressed, r.kill)

    def write(self, cmd: ActuatorCommand) -> None:
        if self.keep_commands:
            self.commands.append(cmd)
