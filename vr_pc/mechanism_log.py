"""``vr-pc --mechanism --log FILE``: one CSV row per exchange the display answered.

Rules of this module: as :mod:`vr_pc.exchange_log`: the responder thread only
queues a row (:meth:`MechanismLog.add`, no I/O); the program's main loop
calls :meth:`MechanismLog.flush` a few times a second; the file is opened in
``x`` mode (an existing log is never overwritten). SI in every column.

Columns, for a mechanism of J joints named as in :func:`protocol.joint_codes`
(``x``; ``theta``; ``x, y, z``; ``beta1, beta2, beta3``):

``t_s``
    the report frame's arrival, s since the log was opened;
``seq``
    its sequence number (0..7; the reply frame echoes it);
``coding``
    the coding answered with (``decaff-a``, ``decaff-b``, ``traditional``);
``q_<joint>``
    each joint's position as received, m (prismatic) or rad (revolute);
``tip_x_m``, ``tip_y_m``, ``tip_z_m``
    the tip from the mechanism's geometry, m;
``distance_m``
    the tip's signed distance to the nearest surface, m (< 0 inside);
``code_<joint>_upper``, ``code_<joint>_lower``
    the 2 J reply bytes sent, joint by joint, the upper stop first
    (0..50 a gap in steps, 51..151 a force of 0..100 %, 224 / 225 zone
    empty / occupied).

Read it with :mod:`csv` or ``pandas.read_csv``.
"""

from __future__ import annotations

import collections
import csv
import math
import os
from pathlib import Path

from protocol import joint_codes

from .mechanism_responder import MechanismReply

__all__ = ["MechanismLog", "MechanismLogError", "columns"]


class MechanismLogError(Exception):
    """The log file cannot be created (exists, no such folder, no permission)."""


def columns(mechanism: str) -> tuple[str, ...]:
    """The header of a ``mechanism`` log (module docstring)."""
    names = [j.name for j in joint_codes(mechanism)]
    cols = ["t_s", "seq", "coding", *(f"q_{n}" for n in names)]
    cols += ["tip_x_m", "tip_y_m", "tip_z_m", "distance_m"]
    for n in names:
        cols += [f"code_{n}_upper", f"code_{n}_lower"]
    return tuple(cols)


def _num(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ""


class MechanismLog:
    """An append-only CSV of every exchange (see the module docstring).

    Args:
        path: the CSV file to create; it must not exist.
        mechanism: the mechanism (its joints name the columns).
        t0_s: the arrival clock's value that becomes ``t_s = 0``.
    """

    def __init__(self, path: str | os.PathLike[str], mechanism: str, t0_s: float) -> None:
        self.path = Path(path)
        self.header = columns(mechanism)
        try:
            self._file = self.path.open("x", newline="", encoding="ascii")
        except OSError as exc:
            raise MechanismLogError(f"--log {self.path}: {exc.strerror or exc}") from exc
        self._csv = csv.writer(self._file, lineterminator="\n")
        self._csv.writerow(self.header)
        self._file.flush()
        self.t0_s = t0_s
        self._rows: collections.deque[tuple[float, int, MechanismReply]] = collections.deque()
        #: Rows written so far.
        self.rows = 0

    def add(self, t_arrival_s: float, seq: int, reply: MechanismReply) -> None:
        """Queue one exchange (the responder thread, after the reply was written)."""
        self._rows.append((t_arrival_s, seq, reply))

    def flush(self) -> None:
        """Write the queued rows and flush the file (the main loop, a few times a second)."""
        wrote = False
        while self._rows:
            t, seq, r = self._rows.popleft()
            self._csv.writerow(
                [
                    _num(t - self.t0_s),
                    seq,
                    r.coding,
                    *(_num(v) for v in r.q),
                    *(_num(v) for v in r.tip_m),
                    _num(r.signed_distance_m),
                    *r.codes,
                ]
            )
            self.rows += 1
            wrote = True
        if wrote:
            self._file.flush()

    def close(self) -> None:
        self.flush()
        self._file.close()
