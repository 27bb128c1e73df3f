"""What a mechanism run did at the tip: contact error, penetration, oscillation (mm).

Pure: arrays in, numbers out. The demo reads haptic_pc's mechanism cycle log
(one row per 1 kHz control cycle: the tip from the device's own kinematics,
and whether a stop touched the link or a motor pushed it) and the scene's
shapes, and hands the columns here. The definitions are the lockstep
loop's (``experiments.multidof_loop``), so a live run and its lockstep twin
are read the same way:

* ``signed distance``: the tip's distance to the nearest surface, < 0 inside
  a shape (m inside, reported in mm);
* ``contact_error_mm``: the signed distance at the first cycle the device
  resists the tip (a stop touches the link, or a non-zero link force); null
  if it never does. < 0: the tip was inside when the device first resisted;
* ``max_penetration_mm``: the deepest sample inside any shape (0 if never);
* ``oscillation_mm``: max - min of the signed distance over the run's last
  ``settle_window_s`` (0.25 s), and ``rest_error_mm`` its mean (where the tip
  rests: < 0 inside, > 0 held short);
* ``resist_cycles``: cycles at which the device resisted, and
  ``contacts``: the runs of such cycles (a tip bouncing off a wall makes many).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = ["signed_distances_m", "tip_metrics"]

#: The window at the end of a run over which the tip's rest and oscillation are taken, s.
SETTLE_WINDOW_S = 0.25


def signed_distances_m(tips_m: np.ndarray, shapes: Sequence) -> np.ndarray:
    """Each tip position's (rows of x, y, z in m) signed distance to the nearest of
    ``shapes`` (objects with ``signed_distance_m(point)``), m."""
    if not shapes:
        raise ValueError("a mechanism scene has at least one shape")
    out = np.empty(len(tips_m))
    for i, p in enumerate(tips_m):
        point = (float(p[0]), float(p[1]), float(p[2]))
        out[i] = min(s.signed_distance_m(point) for s in shapes)
    return out


def _runs(mask: np.ndarray) -> int:
    if mask.size == 0:
        return 0
    m = mask.astype(np.int8)
    return int(m[0] + np.count_nonzero(np.diff(m) == 1))


def tip_metrics(
    t_s: np.ndarray,
    signed_distance_m: np.ndarray,
    resisting: np.ndarray,
    settle_window_s: float = SETTLE_WINDOW_S,
) -> dict:
    """The tip figures (module docstring) from per-cycle time (s), signed distance (m)
    and whether the device resisted (bool). ValueError on empty or mismatched columns
    or a non-finite distance (a run the simulation lost is not summarised as a result)."""
    t = np.asarray(t_s, dtype=float)
    sd = np.asarray(signed_distance_m, dtype=float)
    res = np.asarray(resisting, dtype=bool)
    if not (len(t) == len(sd) == len(res)) or len(t) == 0:
        raise ValueError(
            f"tip_metrics needs equal, non-empty columns; got {len(t)}, {len(sd)}, {len(res)}"
        )
    if not np.all(np.isfinite(sd)):
        raise ValueError("the tip's distance is not finite in every cycle")
    if not (math.isfinite(settle_window_s) and settle_window_s > 0):
        raise ValueError(f"settle_window_s must be > 0, got {settle_window_s!r}")
    hits = np.flatnonzero(res)
    first = None if hits.size == 0 else int(hits[0])
    settle = sd[t >= t[-1] - settle_window_s]
    return {
        "contact_error_mm": None if first is None else 1e3 * float(sd[first]),
        "first_contact_s": None if first is None else float(t[first] - t[0]),
        "max_penetration_mm": 1e3 * max(0.0, -float(sd.min())),
        "oscillation_mm": 1e3 * float(settle.max() - settle.min()),
        "rest_error_mm": 1e3 * float(settle.mean()),
        "closest_mm": 1e3 * float(sd.min()),
        "resist_cycles": int(hits.size),
        "contacts": _runs(res),
    }
