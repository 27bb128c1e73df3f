"""The demo's live readout: one line per press, from haptic-pc's cycle log as it grows.

A sampled readout aliases with a periodic operator (a line every 2 s of a
1.5 presses/s script shows the same phase every time, the finger at rest), so
the readout reads *every* row and reports each press when it ends: its peak
finger angle, the drum angle at that moment, the modes it went through and
the largest force command. A press is what the summary calls one (see
:mod:`demo.summary`): a run of cycles with ``beta >= surface - approach_deg``.

Pure parts (:class:`PressTracker`) apart from the file reading
(:class:`LogFollower`) and the terminal drawing (:func:`status_line`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "LogFollower",
    "PressReport",
    "PressTracker",
    "format_press",
    "status_line",
    "summary_table",
]

CLEAR_LINE = "\r\x1b[K"  # carriage return, then erase to the end of the line


@dataclass
class PressReport:
    """One finished press (angles deg, force % of the maximum)."""

    number: int
    start_s: float
    end_s: float
    peak_beta_deg: float
    drum_at_peak_deg: float
    modes: list[str] = field(default_factory=list)
    peak_force_pct: float = math.nan


def _num(cell: str | None) -> float:
    try:
        return float(cell) if cell not in (None, "") else math.nan
    except ValueError:
        return math.nan


class PressTracker:
    """Feeds on cycle-log rows (dicts of strings); returns each press as it ends."""

    def __init__(self, surface_deg: float, approach_deg: float = 2.0) -> None:
        self.surface_deg = surface_deg
        self.threshold_deg = surface_deg - approach_deg
        self.count = 0
        self._open: PressReport | None = None

    def feed(self, row: dict[str, str]) -> PressReport | None:
        t, beta = _num(row.get("t_s")), _num(row.get("beta_deg"))
        if math.isnan(t) or math.isnan(beta):
            return None
        press = self._open
        if beta >= self.threshold_deg:
            if press is None:
                self.count += 1
                press = self._open = PressReport(self.count, t, t, -math.inf, math.nan)
            press.end_s = t
            if beta > press.peak_beta_deg:
                press.peak_beta_deg = beta
                press.drum_at_peak_deg = _num(row.get("drum_deg"))
            mode = row.get("mode") or ""
            if mode and (not press.modes or press.modes[-1] != mode):
                press.modes.append(mode)
            force = _num(row.get("force_pct"))
            if not math.isnan(force) and not force <= press.peak_force_pct:
                press.peak_force_pct = force
            return None
        if press is not None:
            self._open = None
            return press
        return None

    def flush(self) -> PressReport | None:
        """The press still open at the end of the log (the run stopped mid-press)."""
        press, self._open = self._open, None
        return press


def format_press(p: PressReport, surface_deg: float) -> str:
    force = "-" if math.isnan(p.peak_force_pct) else f"{p.peak_force_pct:.0f} %"
    return (
        f"press {p.number:3d} at {p.start_s:6.2f} s: peak beta {p.peak_beta_deg:6.2f} deg "
        f"({p.peak_beta_deg - surface_deg:+.2f} vs surface), drum {p.drum_at_peak_deg:6.1f} deg, "
        f"mode {'>'.join(p.modes) or '-'}, peak force {force}"
    )


def status_line(row: dict[str, str]) -> str:
    """The live terminal line (current state), drawn over itself with :data:`CLEAR_LINE`."""
    force = row.get("force_pct") or ""
    what = f"F {_num(force):5.1f} %" if force else f"cmd {row.get('cmd_byte') or '-':>3}"
    return (
        f"t {_num(row.get('t_s')):6.2f} s  beta {_num(row.get('beta_deg')):5.1f}  "
        f"drum {_num(row.get('drum_deg')):5.1f} deg  {row.get('mode', ''):<5} {what}  "
        f"motor {'on' if row.get('motor_on') == '1' else 'off'}"
    )


class LogFollower:
    """Reads the complete rows appended to a CSV log since the last call."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.header: list[str] | None = None
        self._offset = 0
        self._partial = b""

    def new_rows(self) -> list[dict[str, str]]:
        try:
            with open(self.path, "rb") as f:
                f.seek(self._offset)
                chunk = f.read()
        except OSError:
            return []
        self._offset += len(chunk)
        data = self._partial + chunk
        lines = data.split(b"\n")
        self._partial = lines.pop()  # an incomplete last line waits for the rest
        rows = []
        for raw in lines:
            cells = raw.decode(errors="replace").rstrip("\r").split(",")
            if self.header is None:
                self.header = cells
                continue
            if len(cells) == len(self.header):
                rows.append(dict(zip(self.header, cells, strict=True)))
        return rows


def terminal_width(default: int = 120) -> int:
    try:
        return os.get_terminal_size().columns
    except OSError:
        return default


def summary_table(summaries: list[dict], rows, heads: list[str], cell: int) -> str:
    """The summaries side by side: a column per run headed ``heads``, a line per
    ``(label, key, format, legend)`` row (a value the format refuses is shown as is)."""
    width = 22
    lines = ["".ljust(width) + "".join(h.rjust(cell) for h in heads)]
    for label, key, fmt, _ in rows:
        cells = []
        for s in summaries:
            v = s.get(key)
            try:
                cells.append(fmt.format(v).rjust(cell))
            except (TypeError, ValueError):
                cells.append(str(v).rjust(cell))
        lines.append(label.ljust(width) + "".join(cells))
    return "\n".join(lines)
