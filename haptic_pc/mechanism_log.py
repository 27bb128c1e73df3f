"""The live mechanism's per-cycle CSV log (``haptic-pc --mechanism M --log FILE``)
and its reader.

Rules of this module: it formats, writes and reads; it decides nothing. The
file is line-buffered (every row is on disk when written), so a crash loses
at most the row being written; :func:`read_mechanism_log` skips a row cut short.

Columns, one row per control cycle, J joints numbered j = 0..J-1 base to tip
(joint j is slots 2j, 2j+1 of the frames), SI throughout:

==================  ==================================================================
column              meaning
==================  ==================================================================
``t_s``             the cycle's time (s from the loop's start: its scheduled read time)
``q{j}``            joint j's position as read (m prismatic, rad revolute)
``carrier{j}``      joint j's stop carrier as read (m or rad)
``target{j}``       the carrier target commanded (m or rad); empty while the stops are
                    parked (traditional, the safe state)
``link_force{j}``   the motor's force on the link commanded (N or N m, + toward higher q)
``brake{j}``        1 while joint j's brake is commanded closed
``stop_contact{j}`` 1 while a stop touches joint j's link (at the read)
``tip_x_m`` ...     the tip (m) from the device's own kinematics
                    (:mod:`kinematics.mechanisms`) at the read; ``tip_y_m``, ``tip_z_m``
``exchange``        1 on a cycle that sent a report frame
``reply``           1 on a cycle that applied a fresh reply
``safe``            1 while the safe command was written (motors off, brakes open)
==================  ==================================================================

The last row, written when the run ends, is the safe command the device was
left with (``safe`` 1). After a sensor fault ``q{j}`` holds what the sensor
read (NaN, inf or the out-of-range value) and the tip is empty.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TextIO

import numpy as np

from .mechanism_core import MechanismCycleResult

__all__ = ["MechanismCycleLog", "mechanism_columns", "read_mechanism_log"]

PER_JOINT = ("q", "carrier", "target", "link_force", "brake", "stop_contact")
TAIL = ("tip_x_m", "tip_y_m", "tip_z_m", "exchange", "reply", "safe")


def mechanism_columns(n_joints: int) -> tuple[str, ...]:
    """Every column of a log of ``n_joints`` joints, in order."""
    return (
        ("t_s",) + tuple(f"{kind}{j}" for kind in PER_JOINT for j in range(n_joints)) + TAIL
    )


def _num(v: float) -> str:
    return "" if not math.isfinite(v) else repr(float(v))


class MechanismCycleLog:
    """Writes one CSV row per mechanism cycle to ``path`` (see the module docstring)."""

    def __init__(self, path: str | Path, n_joints: int) -> None:
        self.path = Path(path)
        self.n_joints = n_joints
        self._file: TextIO = open(self.path, "w", buffering=1, newline="")  # noqa: SIM115
        self._file.write(",".join(mechanism_columns(n_joints)) + "\n")
        self.rows = 0

    def write(self, reading: object, res: MechanismCycleResult) -> None:
        """Append the row for one cycle (``reading`` is unused: ``res`` has it)."""
        n = self.n_joints
        cmd = res.command
        contacts = res.stop_contacts or (False,) * n
        cells = [f"{res.t_s:.6f}"]
        cells += [repr(float(v)) for v in res.q]  # as read, also a fault's value
        cells += [_num(v) for v in res.carriers]
        cells += ["" if cmd.park else _num(v) for v in cmd.targets]
        cells += [_num(v) for v in cmd.link_forces]
        cells += ["1" if b else "0" for b in cmd.brakes]
        cells += ["1" if c else "0" for c in contacts]
        cells += [_num(v) for v in res.tip_m]
        cells += [
            "1" if res.report_frame is not None else "0",
            "1" if res.reply else "0",
            "1" if res.safe else "0",
        ]
        self._file.write(",".join(cells) + "\n")
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> MechanismCycleLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_mechanism_log(path: str | Path) -> dict[str, np.ndarray]:
    """Every column of a mechanism log as a float array (empty cells NaN), one
    entry a row; a row cut short by a crash is skipped.

    Raises ValueError when the file is not a mechanism log (no ``q0`` column).
    """
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if not header or "t_s" not in header or "q0" not in header:
            raise ValueError(f"{path}: not a mechanism log (no t_s and q0 columns)")
        rows = [r for r in reader if len(r) == len(header)]
    out: dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        out[name] = np.array([float(r[i]) if r[i] != "" else math.nan for r in rows])
    return out
