"""What one tele-operated grasp measures: pure (numpy arrays in, numbers out).

From the operator's finger angle (deg), the robot's joint angle (deg) and the robot's
fingertip force (N) sampled at common times (s):

* ``robot_peak_force_n``: the largest fingertip force (``peak_force_n``, when given: the
  largest at any robot step between two samples, which an impact of a few ms needs);
* ``robot_grasp_force_n``: the steady grasp force, the median force over the last
  ``steady_s`` of the run (the grasp held);
* ``overshoot_deg``: how far the operator's finger went past the angle at which the
  robot first touched the object (the robot's joint angle at first touch): the source's
  "the operator's finger is already far past the object when the robot touches it";
* ``grasp_time_s``: from the start of the closing motion (the operator's finger first
  1 deg past its start) to a steady grasp: the first time after which the robot's force
  stays within ``settle_band`` of the steady grasp force (None: never steady);
* ``stable``: the operator's finger spread at most ``stable_spread_deg`` over the last
  second;
* ``peak_over_grasp``: the ratio of the first two (None without a grasp).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .sensing import TOUCH_THRESHOLD_N

__all__ = ["GraspMetrics", "grasp_metrics"]


@dataclass(frozen=True, slots=True)
class GraspMetrics:
    robot_peak_force_n: float
    robot_grasp_force_n: float
    overshoot_deg: float | None
    grasp_time_s: float | None
    stable: bool
    spread_deg: float
    touch_deg: float | None
    peak_over_grasp: float | None

    def as_dict(self) -> dict:
        return asdict(self)


def grasp_metrics(
    t_s: np.ndarray,
    human_deg: np.ndarray,
    robot_deg: np.ndarray,
    force_n: np.ndarray,
    *,
    steady_s: float = 1.0,
    settle_band: float = 0.1,
    stable_spread_deg: float = 1.0,
    peak_force_n: np.ndarray | None = None,
) -> GraspMetrics:
    """The grasp's figures (module docstring); the arrays of equal length, time rising."""
    t, h, q, f = (np.asarray(a, dtype=float) for a in (t_s, human_deg, robot_deg, force_n))
    if not (len(t) == len(h) == len(q) == len(f)) or len(t) < 2:
        raise ValueError("the four series must have the same length, at least 2")
    f = np.where(np.isfinite(f), f, 0.0)
    end = t[-1]
    last = t >= end - steady_s
    peak = float(np.max(f))
    if peak_force_n is not None:
        p = np.asarray(peak_force_n, dtype=float)
        peak = max(peak, float(np.max(np.where(np.isfinite(p), p, 0.0))))
    grasp = float(np.median(f[last]))
    touched = np.flatnonzero(f > TOUCH_THRESHOLD_N)
    touch_deg = float(q[touched[0]]) if touched.size else None
    overshoot = None if touch_deg is None else float(np.max(h) - touch_deg)
    moving = np.flatnonzero(h > h[0] + 1.0)
    grasp_time = None
    if moving.size and grasp > TOUCH_THRESHOLD_N:
        outside = np.flatnonzero(np.abs(f - grasp) > settle_band * grasp)
        if not outside.size:
            settled = t[0]
        elif outside[-1] + 1 < len(t):
            settled = t[outside[-1] + 1]
        else:
            settled = math.nan
        if math.isfinite(settled) and t[outside[-1]] < end - steady_s if outside.size else True:
            grasp_time = float(settled - t[moving[0]])
    spread = float(np.ptp(h[t >= end - 1.0]))
    ratio = peak / grasp if grasp > TOUCH_THRESHOLD_N else None
    return GraspMetrics(
        robot_peak_force_n=peak,
        robot_grasp_force_n=grasp,
        overshoot_deg=overshoot,
        grasp_time_s=grasp_time,
        stable=spread <= stable_spread_deg,
        spread_deg=spread,
        touch_deg=touch_deg,
        peak_over_grasp=ratio,
    )
