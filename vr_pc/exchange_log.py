"""vr_pc's per-exchange log: what the display received, computed and sent, one CSV row each.

Rules of this module: the responder thread only appends a row to a queue
(:meth:`ExchangeLog.add`, no I/O, so a slow disk never delays a reply); the
program's main loop calls :meth:`ExchangeLog.flush` a few times a second,
which writes the queued rows and flushes the file, so a crash loses at most
the rows since the last flush. The file is opened in ``x`` mode: an existing
log is never overwritten.

Columns (SI, with degrees at the edges as on the wire):

``t_s``
    arrival time of the report, s since the log was opened (the clock the
    contact model differentiates, so its velocity can be recomputed exactly);
``beta_byte``
    the finger angle received, whole degrees;
``penetration_m``, ``velocity_m_per_s``
    the fingertip's penetration and backward-difference velocity;
``spring_force_n``, ``damping_force_n``, ``force_n``, ``force_percent``
    K x, B x', their sum clamped to 0..F_max, and that as an unrounded
    percent of F_max;
``reply_byte``
    the byte sent back (pre-contact distance, force code or zone code);
``announcement_byte``
    the surface-class announcement sent right after the reply, or empty.

Several fingers (a hand, ``fingers`` >= 2 or a hand that follows haptic_pc's
count): one row per report frame, the columns ``t_s``, ``fingers`` (the
count this frame carried), ``seq`` (its sequence number 0..7; empty for a
one-finger exchange a following hand answered), then the per-finger columns
above once per finger with the finger's number appended, finger 1 first:
``beta_byte_1``, ``penetration_m_1``, ..., ``announcement_byte_1``,
``beta_byte_2``, ... A fixed hand of N fingers has N groups; a following hand
has five (the most a frame carries), empty for the fingers a frame lacks.
``announcement_byte_i`` is finger i's slot of the announcement frame sent
right after the reply frame, or empty. With one finger the columns are
exactly those above (today's log).

Read it with the standard library's :mod:`csv` or ``pandas.read_csv``.
"""

from __future__ import annotations

import collections
import csv
import math
import os
from collections.abc import Sequence
from pathlib import Path

from protocol import MAX_FINGERS

from .contact_model import ContactState

__all__ = ["COLUMNS", "ExchangeLog", "ExchangeLogError", "FINGER_COLUMNS", "hand_columns"]

COLUMNS = (
    "t_s",
    "beta_byte",
    "penetration_m",
    "velocity_m_per_s",
    "spring_force_n",
    "damping_force_n",
    "force_n",
    "force_percent",
    "reply_byte",
    "announcement_byte",
)
#: The columns each finger of a hand has (``COLUMNS`` but the arrival time).
FINGER_COLUMNS = COLUMNS[1:]


def hand_columns(groups: int) -> tuple[str, ...]:
    """A hand's header: ``t_s``, ``fingers``, ``seq``, then each finger's columns, numbered."""
    if not 1 <= groups <= MAX_FINGERS:
        raise ValueError(f"a hand has 1..{MAX_FINGERS} fingers, got {groups}")
    cols = ["t_s", "fingers", "seq"]
    for i in range(1, groups + 1):
        cols += [f"{c}_{i}" for c in FINGER_COLUMNS]
    return tuple(cols)


class ExchangeLogError(Exception):
    """The log file cannot be created (exists, no such folder, no permission)."""


def _num(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ""


class ExchangeLog:
    """An append-only CSV of every exchange vr_pc answered (see the module docstring).

    Args:
        path: the CSV file to create; it must not exist.
        t0_s: the arrival clock's value that becomes ``t_s = 0``.
        hand: None for one finger (today's columns), else how many finger
            column groups a hand's rows have (1..5, see the module docstring).
    """

    def __init__(
        self, path: str | os.PathLike[str], t0_s: float, *, hand: int | None = None
    ) -> None:
        header = COLUMNS if hand is None else hand_columns(hand)
        self.path = Path(path)
        try:
            self._file = self.path.open("x", newline="", encoding="ascii")
        except OSError as exc:
            raise ExchangeLogError(f"--log {self.path}: {exc.strerror or exc}") from exc
        self._csv = csv.writer(self._file, lineterminator="\n")
        self._csv.writerow(header)
        self.hand = hand
        self._file.flush()
        self.t0_s = t0_s
        self._rows: collections.deque[tuple[float, int | None, tuple[ContactState, ...]]] = (
            collections.deque()
        )
        #: Rows written so far.
        self.rows = 0

    def add(self, t_arrival_s: float, state: ContactState) -> None:
        """Queue one exchange (called by the responder thread, after the reply)."""
        self._rows.append((t_arrival_s, None, (state,)))

    def add_frame(
        self, t_arrival_s: float, seq: int | None, states: Sequence[ContactState]
    ) -> None:
        """Queue one report frame's exchange, finger i's state in ``states[i]``."""
        self._rows.append((t_arrival_s, seq, tuple(states)))

    @staticmethod
    def _finger_cells(st: ContactState) -> list:
        ann = "" if st.announcement is None else str(int(st.announcement))
        return [
            st.beta_deg,
            _num(st.penetration_m),
            _num(st.velocity_m_per_s),
            _num(st.spring_force_n),
            _num(st.damping_force_n),
            _num(st.force_n),
            _num(st.force_percent),
            st.reply_byte,
            ann,
        ]

    def _row(self, t: float, seq: int | None, states: tuple[ContactState, ...]) -> list:
        if self.hand is None:
            return [_num(t - self.t0_s), *self._finger_cells(states[0])]
        row = [_num(t - self.t0_s), len(states), "" if seq is None else seq]
        for st in states[: self.hand]:
            row += self._finger_cells(st)
        row += [""] * (len(FINGER_COLUMNS) * (self.hand - min(len(states), self.hand)))
        return row

    def flush(self) -> int:
        """Write the queued rows and flush the file; returns how many were written."""
        n = 0
        while self._rows:
            t, seq, states = self._rows.popleft()
            self._csv.writerow(self._row(t, seq, states))
            n += 1
        if n:
            self._file.flush()
        self.rows += n
        return n

    def close(self) -> None:
        """Write what is queued and close the file (idempotent)."""
        if not self._file.closed:
            self.flush()
            self._file.close()
