"""The hand's per-cycle CSV log: the hand's columns, then each finger's, one row per cycle.

Rules of this module: like :mod:`haptic_pc.cycle_log` (which it reuses cell
for cell), it formats and writes; it decides nothing; line-buffered.

Layout: ``t_s``, ``foot_switch``, ``kill`` (the hand's: one pedal, one kill),
then for each finger i = 1..N (finger 1 first, as vr-pc numbers them) every
other column of the one-finger log, prefixed ``finger{i}_`` (``finger1_beta_deg``,
``finger1_mode``, ..., ``finger3_report_byte``), and ``finger{i}_channel_fault``
(1 while that finger's channel is distrusted). ``finger{i}_report_byte`` is finger i's slot of
the report frame sent that cycle (empty: none).

Reading one finger back: :func:`finger_rows` gives finger i's rows under the
one-finger column names (with the hand's ``t_s``, ``foot_switch``, ``kill``),
so everything that reads a one-finger log reads a finger of the hand
(:class:`haptic_pc.replay.ReplayDevice` with ``finger=i``,
``demo.summary.read_cycle_log(path, finger=i)``).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import TextIO

from shared.device import HandReading, SensorReading

from .cycle_log import COLUMNS, row_cells
from .hand import HandCycleResult

__all__ = ["HAND_COLUMNS", "HandCycleLog", "finger_prefix", "finger_rows", "hand_columns"]

#: The hand's own columns (one pedal, one kill, one time).
HAND_COLUMNS = ("t_s", "foot_switch", "kill")
_PER_FINGER = tuple(c for c in COLUMNS if c not in HAND_COLUMNS) + ("channel_fault",)
_KEEP = tuple(i for i, c in enumerate(COLUMNS) if c not in HAND_COLUMNS)
_REPORT = COLUMNS.index("report_byte")


def finger_prefix(index: int) -> str:
    """The column prefix of the finger at ``index`` (0-based; numbered from 1 in the
    columns): ``finger_prefix(0) == "finger1_"``."""
    return f"finger{index + 1}_"


def hand_columns(fingers: int) -> tuple[str, ...]:
    """Every column of a hand log of ``fingers`` fingers, in order."""
    return HAND_COLUMNS + tuple(
        finger_prefix(i) + c for i in range(fingers) for c in _PER_FINGER
    )


class HandCycleLog:
    """Writes one CSV row per hand cycle to ``path`` (see the module docstring)."""

    def __init__(self, path: str | Path, fingers: int) -> None:
        self.path = Path(path)
        self.fingers = fingers
        self._file: TextIO = open(self.path, "w", buffering=1, newline="")  # noqa: SIM115
        self._file.write(",".join(hand_columns(fingers)) + "\n")
        self.rows = 0

    def write(self, reading: HandReading, res: HandCycleResult) -> None:
        """Append the row for one hand cycle."""
        cells = [f"{res.t_s:.6f}", "1" if res.foot_switch else "0", "1" if res.kill else "0"]
        faults = res.channel_faults
        for i, r in enumerate(res.fingers):
            # the raw volts as read, also on a channel the check distrusts
            raw = SensorReading(res.t_s, reading.finger_pot_v[i], reading.drum_pot_v[i])
            full = list(row_cells(raw, r))
            full[_REPORT] = "" if res.report_frame is None else str(res.report_frame[i])
            cells += [full[j] for j in _KEEP]
            cells.append("1" if faults and faults[i] else "0")
        self._file.write(",".join(cells) + "\n")
        self.rows += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> HandCycleLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def finger_rows(path: str | Path, finger: int) -> list[dict[str, str]]:
    """The rows of the finger at index ``finger`` (0-based: 0 is ``finger1_*``) of a hand
    log, under the one-finger column names.

    Raises ValueError when the log has no such finger.
    """
    prefix = finger_prefix(finger)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        names = reader.fieldnames or []
        if prefix + "beta_deg" not in names:
            have = sum(1 for n in names if n.endswith("_beta_deg"))
            raise ValueError(f"{path}: no finger {finger + 1} in this log ({have} finger(s))")
        rows = []
        for row in reader:
            if None in row.values() or None in row:
                continue  # a row cut short (or run on) by a crash
            one = {c: row[c] for c in HAND_COLUMNS}
            one.update({c: row[prefix + c] for c in _PER_FINGER})
            rows.append(one)
    return rows
