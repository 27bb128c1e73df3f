"""What a run did, from haptic_pc's per-cycle log: contact, penetration, oscillation.

Pure: arrays in, numbers out (the demo and the end-to-end tests read the CSV
log into arrays with :func:`read_cycle_log`).

Definitions (all angles in degrees of finger bend, measured beta as haptic_pc
sees it after calibration):

* A **press** is a maximal run of cycles with ``beta >= surface - approach_deg``
  (the finger near or past the surface; ``approach_deg`` = 2 by default).
* **Contact position** of a press: the first cycle in it at which the finger
  stops advancing (``beta`` does not increase over the next cycle) — where
  the finger was stopped. ``contact_error_deg`` is the mean over presses of
  ``contact position - surface`` (positive: past the surface).
* **Maximum penetration**: ``max(0, max(beta) - surface)`` over the run.
* **Rest penetration**: the median over presses of ``max(0, rest - surface)``
  with ``rest`` the press's median angle — where a soft surface held the
  finger (the physical equilibrium of hand and surface), not the overshoot.
* **Oscillation** of a press: ``max - min`` of the last 10 finger angles sent
  to vr_pc (report bytes) before the finger starts to withdraw — the source's
  measure, the last 10 positions when the subject reports the edge. The
  withdrawal starts after the last cycle at which beta is within 0.5 deg of
  the press's median angle (its resting level). ``oscillation_deg`` is the
  median over presses.
"""

from __future__ import annotations

import csv
import json
import math
import statistics
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "CycleTrace",
    "Press",
    "find_presses",
    "read_cycle_log",
    "summarize_presses",
    "write_summary",
]


@dataclass
class CycleTrace:
    """The columns of a cycle log that the summary needs."""

    t_s: np.ndarray
    beta_deg: np.ndarray
    report_byte: np.ndarray  # -1 where no report was sent that cycle
    mode: list[str]
    motor_on: np.ndarray
    watchdog: np.ndarray
    #: the drum's angle (deg) and the commanded force (% of F_max); nan where the log
    #: has no such column or value
    drum_deg: np.ndarray | None = None
    force_pct: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.t_s)


def read_cycle_log(path: str | Path, finger: int | None = None) -> CycleTrace:
    """Read haptic_pc's CSV cycle log (``--log``). A torn last row is skipped.

    ``finger``: in a hand's log (``haptic-pc --fingers N``), finger ``finger``'s
    columns (its index, 0-based: 0 is ``finger1_*``; :func:`haptic_pc.hand_log.finger_rows`).
    """
    t, beta, report, mode, motor, wd, drum, force = [], [], [], [], [], [], [], []
    with open(path, newline="") as f:
        if finger is None:
            rows = csv.DictReader(f)
        else:
            from haptic_pc.hand_log import finger_rows

            rows = finger_rows(path, finger)
        for row in rows:
            if None in row.values() or None in row:
                continue  # a row cut short (or run on) by a crash
            try:
                t_s = float(row["t_s"])
                b = float(row["beta_deg"])
            except (TypeError, ValueError, KeyError):
                continue  # a row cut short by a crash
            t.append(t_s)
            beta.append(b)
            rb = row.get("report_byte") or ""
            report.append(int(rb) if rb.strip().lstrip("-").isdigit() else -1)
            mode.append(row.get("mode") or "")
            motor.append((row.get("motor_on") or "0") in ("1", "True", "true"))
            wd.append((row.get("watchdog") or "0") in ("1", "True", "true"))
            drum.append(_float_or_nan(row.get("drum_deg")))
            force.append(_float_or_nan(row.get("force_pct")))
    return CycleTrace(
        np.asarray(t),
        np.asarray(beta),
        np.asarray(report, dtype=int),
        mode,
        np.asarray(motor, dtype=bool),
        np.asarray(wd, dtype=bool),
        np.asarray(drum, dtype=float),
        np.asarray(force, dtype=float),
    )


def _float_or_nan(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


@dataclass(frozen=True)
class Press:
    start: int  # first cycle index of the press
    end: int  # one past the last
    contact_deg: float
    peak_deg: float
    oscillation_deg: float
    rest_deg: float = math.nan


def find_presses(
    beta_deg: np.ndarray,
    report_byte: np.ndarray,
    surface_deg: float,
    *,
    approach_deg: float = 2.0,
    n_last: int = 10,
    settle_cycles: int = 1,
) -> list[Press]:
    """The presses in a trace (see the module docstring).

    ``settle_cycles``: the finger has stopped at a cycle when ``beta`` does not
    increase over the next ``settle_cycles`` cycles (1: the next cycle). A
    coarse ADC (the Firmata board's 10 bits, 0.21 deg per count at the finger)
    holds one reading for many cycles of a slow final approach; there a
    settle of about 20 ms tells a held reading from a stop.
    """
    near = beta_deg >= surface_deg - approach_deg
    presses: list[Press] = []
    if not near.any():
        return presses
    edges = np.flatnonzero(np.diff(np.concatenate(([0], near.astype(int), [0]))))
    for start, end in zip(edges[::2], edges[1::2], strict=True):
        seg = beta_deg[start:end]
        if settle_cycles <= 1:
            stop = np.flatnonzero(np.diff(seg) <= 0)
        else:
            ahead = np.lib.stride_tricks.sliding_window_view(
                np.concatenate((seg[1:], np.full(settle_cycles, -np.inf))), settle_cycles
            )[: seg.size - 1]
            stop = np.flatnonzero(ahead.max(axis=1) <= seg[:-1])
        contact = float(seg[stop[0]] if stop.size else seg[-1])
        rest = np.flatnonzero(seg >= np.median(seg) - 0.5)
        hold_end = start + int(rest[-1]) + 1
        reports = report_byte[start:hold_end]
        sent = reports[(reports >= 0) & (reports <= 180)]
        osc = float(np.ptp(sent[-n_last:])) if sent.size >= 2 else 0.0
        rest_deg = float(np.median(seg))
        presses.append(Press(int(start), int(end), contact, float(seg.max()), osc, rest_deg))
    return presses


def summarize_presses(
    presses: Iterable[Press], beta_deg: np.ndarray, surface_deg: float
) -> dict[str, float | int]:
    """``contact_error_deg``, ``max_penetration_deg``, ``oscillation_deg``,
    ``rest_penetration_deg``, ``presses``."""
    ps = list(presses)
    nan = math.nan
    return {
        "presses": len(ps),
        "contact_error_deg": statistics.fmean(p.contact_deg - surface_deg for p in ps)
        if ps
        else nan,
        "contact_error_abs_deg": statistics.fmean(abs(p.contact_deg - surface_deg) for p in ps)
        if ps
        else nan,
        "max_penetration_deg": float(max(0.0, float(np.max(beta_deg)) - surface_deg))
        if len(beta_deg)
        else nan,
        "oscillation_deg": statistics.median(p.oscillation_deg for p in ps) if ps else nan,
        "rest_penetration_deg": statistics.median(max(0.0, p.rest_deg - surface_deg) for p in ps)
        if ps
        else nan,
    }


def write_summary(summaries: list[dict], path: Path | None, run_dir: Path) -> Path:
    """``summary.json``: one run's summary, or ``{"runs": [...]}`` for several (--compare),
    at ``path`` (``--summary``) or in the run folder; prints and returns where."""
    doc = summaries[0] if len(summaries) == 1 else {"runs": summaries}
    out = Path(path) if path is not None else Path(run_dir) / "summary.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"summary: {out}")
    return out
