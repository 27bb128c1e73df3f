"""``./run demo --fingers N``: the hand's pieces of the demo (pure, apart from reading the log).

* :func:`finger_surfaces`: each finger's surface on the grasped object (deg);
* :func:`hand_operator_args`: haptic-pc's arguments for N fingers, each tapping
  its own surface (rest 30 deg before it, press 15 deg past it), finger i
  started ``(i - 1) * stagger`` s after finger 1 (fingers numbered 1..N);
* :func:`finger_view`: one finger's cells of a hand log row under the
  one-finger names (for the live readout);
* :func:`hand_summary`: the per-finger figures (``contact_error_deg``,
  ``max_penetration_deg``, ``oscillation_deg``, ...) from the hand's cycle log,
  and the whole hand's (the worst finger for each error, presses summed).
"""

from __future__ import annotations

import math
from pathlib import Path

from demo.summary import find_presses, read_cycle_log, summarize_presses
from haptic_pc.hand_log import HAND_COLUMNS, finger_prefix

__all__ = ["finger_surfaces", "finger_view", "hand_operator_args", "hand_summary", "worst"]

#: Whole-hand keys taken from the worst finger: the largest value (or |value|).
WORST_OF = ("max_penetration_deg", "oscillation_deg", "rest_penetration_deg")


def finger_surfaces(surface_deg: float, fingers: int, spec: str | None = None) -> list[float]:
    """Each finger's surface, deg: ``spec`` (``"55,60,65"``, one per finger) or, without
    it, ``surface_deg`` for every finger. ValueError names ``--surfaces``."""
    if not spec:
        return [float(surface_deg)] * fingers
    try:
        values = [float(x) for x in spec.split(",")]
    except ValueError:
        raise ValueError(f"--surfaces {spec!r}: not a list of numbers (deg)") from None
    if len(values) != fingers:
        raise ValueError(f"--surfaces: {len(values)} values for --fingers {fingers}")
    if not all(math.isfinite(v) and 30.0 <= v <= 165.0 for v in values):
        raise ValueError(f"--surfaces {spec!r}: each must be in 30..165 deg")
    return values


def hand_operator_args(
    surfaces: list[float], seconds: float, *, stagger_s: float, rate_hz: float = 1.5
) -> list[str]:
    """haptic-pc's hand arguments: ``--fingers N``, the stagger, and each finger's tap
    (rest 30 deg before its surface, press 15 deg past it) as ``--finger-param``."""
    taps = 100000 if seconds == 0 else max(1, math.ceil(seconds * rate_hz))
    out = [
        "--fingers", str(len(surfaces)), "--finger-stagger", f"{stagger_s:g}",
        "--operator", "tap",
        "--operator-param", f"rate_hz={rate_hz:g}", "--operator-param", f"taps={taps}",
    ]  # fmt: skip
    for i, s in enumerate(surfaces):
        out += ["--finger-param", f"{i + 1}:rest_deg={max(0.0, s - 30.0):g}"]
        out += ["--finger-param", f"{i + 1}:press_deg={min(180.0, s + 15.0):g}"]
    return out


def finger_view(row: dict[str, str], finger: int) -> dict[str, str]:
    """The cells of the finger at index ``finger`` (0-based: 0 is ``finger1_*``) of a
    hand log row, under the one-finger column names."""
    prefix = finger_prefix(finger)
    view = {c: row.get(c, "") for c in HAND_COLUMNS}
    view.update({k[len(prefix) :]: v for k, v in row.items() if k.startswith(prefix)})
    return view


def worst(values: list[float], *, signed: bool = False) -> float:
    """The worst of ``values`` (nan ignored): the largest, or with ``signed`` the one
    farthest from 0, sign kept."""
    finite = [v for v in values if not math.isnan(v)]
    if not finite:
        return math.nan
    return max(finite, key=abs) if signed else max(finite)


def hand_summary(
    log: str | Path, surfaces: list[float], *, settle_cycles: int = 1
) -> tuple[list[dict], dict]:
    """Per finger ``{finger, surface_deg, presses, contact_error_deg, ...}`` from the
    hand's log, and the whole hand's keys (the worst finger's error; presses summed)."""
    fingers = []
    for i, surface in enumerate(surfaces):
        trace = read_cycle_log(log, finger=i)
        presses = find_presses(
            trace.beta_deg, trace.report_byte, surface, settle_cycles=settle_cycles
        )
        figures = summarize_presses(presses, trace.beta_deg, surface)
        fingers.append({"finger": i + 1, "surface_deg": surface, **figures})
    whole: dict[str, float | int] = {
        "presses": sum(int(f["presses"]) for f in fingers),
        "contact_error_deg": worst([f["contact_error_deg"] for f in fingers], signed=True),
        "contact_error_abs_deg": worst([f["contact_error_abs_deg"] for f in fingers]),
    }
    for key in WORST_OF:
        whole[key] = worst([f[key] for f in fingers])
    return fingers, whole
