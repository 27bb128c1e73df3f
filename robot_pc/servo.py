"""The robotic finger's position servo: its reference from the betas it is sent, and its law.

Rules of this module: pure (no MuJoCo, no clock: time comes in). SI inside (rad, rad/s,
N m); the betas arrive in whole degrees.

* The reference (:class:`ServoReference`): the latest commanded angle, extrapolated
  along the rate of the last two commands for at most one command interval (a first-order
  hold: a ramp of betas sent at S Hz becomes a ramp, not a staircase), then slewed at
  no more than the servo's velocity limit.
* The law (:func:`servo_torque`): ``tau = kp (r - q) + kv (r' - q')`` with
  ``kp = I w**2``, ``kv = 2 zeta I w`` (w = 2 pi x the bandwidth; the reference rate r'
  is the velocity feed-forward, on with ``velocity_feedforward = true``), clipped to
  the torque limit. :func:`servo_torque` says whether it clipped. The bundled scenes
  leave the feed-forward off: the extrapolated rate of whole-degree betas at 29 Hz is
  noisy, and in contact it pulled the finger off the object and slammed it back
  (lockstep, robot_slow at 600 deg/s: peak forces of 90-155 N with it, 5 N without).
* Without feed-forward the reference is the latest command, held (a staircase).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .scene import FingerSpec

__all__ = ["ServoReference", "servo_torque"]


@dataclass
class ServoReference:
    """The servo's reference angle, rad, from commands ``(angle_deg, t_s)``."""

    spec: FingerSpec
    r_rad: float = 0.0
    rate_rad_s: float = 0.0
    _cmd: tuple[float, float] | None = None  # (angle rad, t) latest command
    _prev: tuple[float, float] | None = None
    _t: float | None = None

    def start(self, angle_deg: float, t_s: float) -> None:
        """Hold ``angle_deg`` from ``t_s`` on (the finger's start, or after a pause)."""
        a = math.radians(angle_deg)
        self.r_rad, self.rate_rad_s = a, 0.0
        self._cmd, self._prev, self._t = (a, t_s), None, t_s

    def command(self, angle_deg: float, t_s: float) -> None:
        """A new commanded angle (the operator's beta, deg) received at ``t_s``."""
        a = math.radians(angle_deg)
        if self._cmd is not None and t_s <= self._cmd[1]:
            self._cmd = (a, self._cmd[1])  # same read: the newer angle, no rate from it
            return
        self._prev, self._cmd = self._cmd, (a, t_s)

    def target(self, t_s: float) -> tuple[float, float]:
        """The command at ``t_s``: (angle rad, rate rad/s), extrapolated with the feed-forward."""
        if self._cmd is None:
            return self.r_rad, 0.0
        a, t1 = self._cmd
        if self._prev is None or not self.spec.velocity_feedforward:
            return a, 0.0
        a0, t0 = self._prev
        span = t1 - t0
        if span <= 0 or span > 0.25:  # a pause: hold the command
            return a, 0.0
        rate = (a - a0) / span
        ahead = t_s - t1
        if ahead >= span:  # no newer command within one interval: hold where it got
            return a + rate * span, 0.0
        return a + rate * max(ahead, 0.0), rate

    def advance(self, t_s: float) -> tuple[float, float]:
        """Move the reference to ``t_s`` (at most the velocity limit); (angle, rate)."""
        goal, goal_rate = self.target(t_s)
        if self._t is None:
            self._t = t_s
            self.r_rad = goal
        dt = t_s - self._t
        self._t = t_s
        vmax = math.radians(self.spec.velocity_limit_deg_s)
        if dt <= 0:
            return self.r_rad, self.rate_rad_s
        step = min(max(goal - self.r_rad, -vmax * dt), vmax * dt)
        self.r_rad += step
        limited = abs(goal - self.r_rad) > 1e-12
        rate = step / dt if limited else goal_rate
        self.rate_rad_s = min(max(rate, -vmax), vmax)
        return self.r_rad, self.rate_rad_s


def servo_torque(
    spec: FingerSpec, r_rad: float, rate_rad_s: float, q_rad: float, qdot_rad_s: float
) -> tuple[float, bool]:
    """The servo's torque, N m, and whether the torque limit clipped it."""
    ff = rate_rad_s if spec.velocity_feedforward else 0.0
    tau = spec.kp_n_m_per_rad * (r_rad - q_rad) + spec.kv_n_m_s_per_rad * (ff - qdot_rad_s)
    lim = spec.torque_limit_n_m
    if tau > lim:
        return lim, True
    if tau < -lim:
        return -lim, True
    return tau, False
