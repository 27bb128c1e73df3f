"""The robot's sensors turned into the reply code haptic_pc expects: pure.

Rules of this module: no MuJoCo, no clock, no I/O. The codings are the source's, byte
for byte (``protocol``); this module only chooses which code the robot's sensors mean.

* :func:`gap_deg`: the rangefinder's distance (m, from the fingertip's centre along its
  path; negative: nothing hit) as the angle the finger still has to turn before the tip
  touches, deg. The tip at radius L with a sphere of radius r, the object's face a plane
  at angle Delta ahead: ``d = (L sin Delta + r) / cos Delta``, so
  ``Delta = atan2(d, L) - asin(r / sqrt(L**2 + d**2))``.
* :func:`reply_for`: the reply to one beta (source §5.2.1, fig. 5.2):

  - in contact (the fingertip's ``touch`` force above :data:`TOUCH_THRESHOLD_N`): the
    force code, ``F% = 100 * force_scale * F_robot / F_max`` (capped at 100), whatever the
    coding — "the operator feels a force proportional to the robot's force sensor";
  - DECAFF-B (zone coding): ``ZONE_OCCUPIED`` when the binary proximity sensor saw the
    object within its preset range (the rangefinder thresholded) now or at any robot
    step since the last exchange (a whisker switch latched by the robot's controller:
    at 600 deg/s a 10 deg range is crossed within one 29 Hz exchange), ``ZONE_EMPTY``
    otherwise;
  - DECAFF-A (alpha coding): alpha from the distance sensor, in the operator's frame:
    the object's angle as the robot measures it (its joint angle plus the gap) less the
    beta being answered, 0..alpha_max (alpha_max: nothing in range);
  - traditional (force codes only): out of contact the alpha code as for DECAFF-A
    (the traditional laws ignore its value; it tells haptic_pc the finger is outside
    the object, which arming needs), in contact the force code: position forward,
    sensed force back.
* :class:`SensorWatch`: a NaN or infinite reading, or a rangefinder stuck at one value
  while the finger moves, is a sensor fault (the caller goes to its safe state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import protocol
from protocol import Force, PreContact, Status, StatusCode

__all__ = [
    "TOUCH_THRESHOLD_N",
    "RobotReading",
    "SensorFault",
    "SensorWatch",
    "force_percent",
    "gap_deg",
    "reply_for",
    "trip_distance_m",
]

#: Contact: the fingertip's touch force above this, N (MuJoCo's soft contact starts
#: below it; a real tip sensor has a noise floor too).
TOUCH_THRESHOLD_N = 0.01


@dataclass(frozen=True, slots=True)
class RobotReading:
    """The robot's sensors at one instant (SI; the angles deg)."""

    t_s: float
    q_deg: float
    qdot_deg_s: float
    range_m: float  # negative: nothing in the ray's path
    touch_n: float
    torque_n_m: float = 0.0
    saturated: bool = False
    #: The binary proximity sensor tripped at some step since the last reading (the robot
    #: samples it at its own rate and latches it for the next exchange); None: not known.
    proximity: bool | None = None
    #: The largest fingertip force at any robot step since the last reading, N (an impact
    #: lasts a few ms: an exchange's sample misses it); None: not known.
    peak_touch_n: float | None = None

    @property
    def in_contact(self) -> bool:
        return self.touch_n > TOUCH_THRESHOLD_N


class SensorFault(RuntimeError):
    """A sensor reads NaN, infinity, or is stuck: one line saying which."""


def gap_deg(range_m: float, finger_length_m: float, tip_radius_m: float) -> float | None:
    """The angle to contact, deg, from the rangefinder's distance (None: nothing hit)."""
    if not math.isfinite(range_m):
        raise SensorFault(f"rangefinder reads {range_m!r}")
    if range_m < 0:
        return None
    L, r = finger_length_m, tip_radius_m
    return math.degrees(math.atan2(range_m, L) - math.asin(r / math.hypot(L, range_m)))


def trip_distance_m(range_deg: float, finger_length_m: float, tip_radius_m: float) -> float:
    """The rangefinder distance (m) at which the gap is ``range_deg``: the inverse of
    :func:`gap_deg`, ``(L sin Delta + r) / cos Delta``."""
    a = math.radians(range_deg)
    return (finger_length_m * math.sin(a) + tip_radius_m) / math.cos(a)


def force_percent(touch_n: float, force_scale: float, f_max_n: float) -> float:
    """The reflected force as a percentage of the display's F_max (0..100)."""
    if not math.isfinite(touch_n):
        raise SensorFault(f"force sensor reads {touch_n!r}")
    return min(100.0, max(0.0, 100.0 * force_scale * touch_n / f_max_n))


def reply_for(
    coding: str | None,
    beta_deg: float,
    reading: RobotReading,
    *,
    finger_length_m: float,
    tip_radius_m: float,
    proximity_range_deg: float,
    force_scale: float,
    f_max_n: float,
    alpha_max_deg: int = protocol.ALPHA_MAX_DEG,
) -> tuple[PreContact | Force | Status, float | None]:
    """The reply to ``beta_deg`` from ``reading``, and the gap (deg, None: nothing seen).

    ``coding``: ``"decaff-a"``, ``"decaff-b"`` or None (force codes only).
    """
    gap = gap_deg(reading.range_m, finger_length_m, tip_radius_m)
    percent = force_percent(reading.touch_n, force_scale, f_max_n)
    if reading.in_contact:
        return Force(int(round(percent))), gap
    if coding == "decaff-b":
        near = gap is not None and gap <= proximity_range_deg
        if reading.proximity is not None:
            near = near or reading.proximity
        return Status(StatusCode.ZONE_OCCUPIED if near else StatusCode.ZONE_EMPTY), gap
    if gap is None:
        return PreContact(alpha_max_deg), gap
    alpha = reading.q_deg + gap - beta_deg
    return PreContact(int(min(max(round(alpha), 0), alpha_max_deg))), gap


@dataclass
class SensorWatch:
    """Flags a stuck rangefinder: the same reading (a hit) for ``stuck_s`` while the joint
    moved at least ``moved_deg`` out of contact. NaN and infinity are flagged by
    :func:`gap_deg` / :func:`force_percent` themselves."""

    stuck_s: float = 0.3
    moved_deg: float = 5.0
    _since: tuple[float, float, float] | None = None  # (t, range, q) the run started

    def check(self, reading: RobotReading) -> None:
        for name, v in (("joint angle", reading.q_deg), ("joint velocity", reading.qdot_deg_s)):
            if not math.isfinite(v):
                raise SensorFault(f"{name} reads {v!r}")
        r = reading.range_m
        if reading.in_contact or r < 0 or not math.isfinite(r):
            self._since = None
            return
        if self._since is None or self._since[1] != r:
            self._since = (reading.t_s, r, reading.q_deg)
            return
        t0, _, q0 = self._since
        if reading.t_s - t0 >= self.stuck_s and abs(reading.q_deg - q0) >= self.moved_deg:
            raise SensorFault(
                f"rangefinder stuck at {r:.4f} m for {reading.t_s - t0:.2f} s while the "
                f"finger moved {abs(reading.q_deg - q0):.1f} deg"
            )
