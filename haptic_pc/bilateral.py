"""Bilateral DECAFF-A and DECAFF-B per joint, with the brake rule (the
source's eqs. 5.10-5.13 and its brake condition).

Rules of this module: pure control laws, no I/O, no clock (the exchange
period is a parameter). One joint, in its own coordinate (m for a prismatic
joint, rad for a revolute one), between two stops on one motor-driven
carrier: the lower stop (B: resists motion toward lower coordinates) has its
face at ``carrier + lower_face``, the upper stop (A) at ``carrier +
upper_face``.

**Direction choice.** The stop that matters is the one ahead of the motion:
the sign of the most recent link velocity (kept while the link is still)
chooses it, and the carrier target puts that stop the pre-contact distance
ahead of the link:

* moving up (``x' > 0``): ``G = x + alpha_A - upper_face`` (eq. 5.11 with
  ``upper_face = D_x - d``; eq. 5.12 with ``theta - delta``);
* moving down (``x' < 0``): ``G = x - alpha_B - lower_face`` (eq. 5.10 with
  ``lower_face = d``; eq. 5.13 with ``delta``).

Both stops ride one carrier, so the lead ``alpha`` is capped at the free
travel between them less a margin (``upper_face - lower_face -
trailing_margin``): past it the trailing stop would strike the link from
behind. The cap is ``min(alpha_max, that)``.

**DECAFF-A** (analog): the latest distance in the direction of motion;
above ``alpha_star`` the target tracks, at or below it the target latches
(``G*``) and holds until the distance grows past ``alpha_star`` again. A
reversal alone does not release it (a link bouncing on a stop reverses by
micrometres every few milliseconds; releasing there re-latched the stop at
the penetrated position, a measured limit cycle of 1 mm): the latch holds
while backing away until the distance exceeds ``alpha_star``, or until an
object on the other side is nearer than the other stop.

**DECAFF-B** (binary): a zone flag per direction; empty,
the lead is the cap; on entry the latch is ``x + alpha_star - x' T / 2``
past the link (the half-sample correction, mirrored for downward motion);
backing away, the latch holds while its zone stays occupied (unless the
other side's zone is occupied too).

**Contact.** ``force_pct`` from the display: 0 free or pre-contact, 100
rigid (hold the latch under position control), in between soft: force
control with duty ``force_pct / 100``, pushing against the motion
(``force_sign``).

**Brake** (the source: engage only under the pre-contact freeze and once
the carrier has settled, ``|gamma(t) - gamma(t-1)| < epsilon``): engaged
while all of these hold, released the first cycle one fails:

* latched (the pre-contact freeze) and the target the same as last cycle
  (a new pre-contact, a new latch or a released one, opens it);
* not in force control (soft contact needs the motor);
* settled: the measured carrier moved less than ``brake_epsilon`` since the
  last cycle;
* the link not leaving the latched stop: moving away from it by more than
  ``brake_epsilon`` in the cycle while off its face by more than
  ``brake_epsilon`` (the stop may have to follow soon; a bounce on the face
  does not count).

A press that grows faster than ``brake_epsilon`` times the servo's
stiffness per cycle keeps the carrier moving, so the brake closes only
once the contact has settled: it holds what it caught, and a press started
on an open brake is the motor's alone.

With the brake on, the stop holds up to the brake's holding force (a device
parameter, :mod:`simulation.mechanisms.bilateral`) without motor torque.

**Traditional per joint** (:class:`TraditionalJoint`, the baseline): no
pre-contact; the motor acts on the link directly and pushes only after
penetration, ``F = K depth + B depth'`` against it (the damper never pulls),
capped at ``force_max``; the depth is the display's, per direction, as
sampled (its rate by differencing the samples the law is given).

Input checks: a non-finite link or carrier position raises ``ValueError``
(a sensor fault is the safety layer's business); a non-finite distance is
ignored (the previous one is kept), as invalid bytes are. Every target is
finite and, with ``carrier_limits``, clamped to them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

__all__ = [
    "BilateralCommand",
    "BilateralConfig",
    "BilateralDecaffA",
    "BilateralDecaffB",
    "TraditionalCommand",
    "TraditionalConfig",
    "TraditionalJoint",
]


@dataclass(frozen=True, slots=True)
class BilateralConfig:
    """Geometry and gains of one bilateral joint (its own units)."""

    lower_face: float
    upper_face: float
    alpha_star: float
    alpha_max: float
    #: the closest the trailing stop may come behind the link.
    trailing_margin: float
    #: the brake engages once the carrier moved less than this in a cycle.
    brake_epsilon: float
    #: the exchange period T (s) for DECAFF-B's half-sample correction.
    exchange_period_s: float = 1.0 / 29.0
    #: optional (low, high) carrier range; targets are clamped into it.
    carrier_limits: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in (
            "lower_face",
            "upper_face",
            "alpha_star",
            "alpha_max",
            "trailing_margin",
            "brake_epsilon",
            "exchange_period_s",
        ):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"BilateralConfig.{name} must be finite")
        if not self.upper_face > self.lower_face:
            raise ValueError("BilateralConfig.upper_face must exceed lower_face")
        if not 0.0 < self.alpha_star < self.alpha_max:
            raise ValueError("BilateralConfig needs 0 < alpha_star < alpha_max")
        if not 0.0 <= self.trailing_margin < self.free_travel - self.alpha_star:
            raise ValueError(
                "BilateralConfig.trailing_margin must leave room for alpha_star: "
                f"0 <= margin < {self.free_travel - self.alpha_star}"
            )
        if self.brake_epsilon <= 0.0 or self.exchange_period_s <= 0.0:
            raise ValueError("BilateralConfig.brake_epsilon and exchange_period_s must be > 0")
        if self.carrier_limits is not None:
            lo, hi = self.carrier_limits
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError("BilateralConfig.carrier_limits must be finite, low < high")

    @property
    def free_travel(self) -> float:
        """Travel of the link between the two stops (D_x - 2d, theta - 2 delta)."""
        return self.upper_face - self.lower_face

    @property
    def lead_cap(self) -> float:
        """The largest usable lead: alpha_max, or the free travel less the margin."""
        return min(self.alpha_max, self.free_travel - self.trailing_margin)


@dataclass(frozen=True, slots=True)
class BilateralCommand:
    """One cycle's command for one joint."""

    #: carrier servo target (G_x or gamma), finite.
    target: float
    #: "position" or "force".
    mode: str
    #: PWM duty 0..1 in force mode (0 in position mode).
    duty: float
    #: +1 pushes the link toward higher coordinates, -1 lower (force mode).
    force_sign: int
    #: the direction of motion chosen (+1 up: stop A; -1 down: stop B).
    direction: int
    latched: bool
    brake: bool


class _Bilateral:
    def __init__(self, config: BilateralConfig) -> None:
        self.config = config
        self.direction = 1
        self._x_prev: float | None = None
        self._carrier_prev: float | None = None
        self._target_prev: float | None = None
        #: the link's displacement in the last cycle (joint units).
        self.step_dx = 0.0
        self.latch: float | None = None
        #: the direction the latch was taken in (its stop).
        self.latch_dir = 1
        self.velocity = 0.0

    def _begin(self, x: float, carrier: float, dt_s: float) -> BilateralConfig:
        """A cycle's start: sense the direction (:meth:`_sense`); the config."""
        self._sense(x, carrier, dt_s)
        return self.config

    def _sense(self, x: float, carrier: float, dt_s: float) -> bool:
        """Update the direction; True when it reversed."""
        if not (math.isfinite(x) and math.isfinite(carrier)):
            raise ValueError(f"link and carrier positions must be finite, got {x!r}, {carrier!r}")
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be positive and finite, got {dt_s!r}")
        reversed_ = False
        self.step_dx = 0.0
        if self._x_prev is not None:
            dx = x - self._x_prev
            self.step_dx = dx
            self.velocity = dx / dt_s
            if dx != 0.0:
                new = 1 if dx > 0.0 else -1
                reversed_ = new != self.direction
                self.direction = new
        self._x_prev = x
        return reversed_

    def _gap(self, x: float) -> float:
        """Distance from the link to the stop on the side it now moves to,
        with the carrier at the latch."""
        c = self.config
        assert self.latch is not None
        if self.direction > 0:
            return self.latch + c.upper_face - x
        return x - (self.latch + c.lower_face)

    def _target_for_lead(self, x: float, lead: float) -> float:
        c = self.config
        if self.direction > 0:
            return x + lead - c.upper_face  # eqs. 5.11, 5.12
        return x - lead - c.lower_face  # eqs. 5.10, 5.13

    def _back_away(self, release: Callable[[], bool]) -> None:
        """Moving away from a latched stop: drop the latch if ``release()``, else
        keep facing the latched side (a bounce reversal must not unlatch)."""
        if self.latch is not None and self.direction != self.latch_dir:
            if release():
                self.latch = None
            else:
                self.direction = self.latch_dir

    def _target(
        self, x: float, free: bool, free_lead: float, latch_lead: Callable[[], float]
    ) -> float:
        """The carrier target: ``free_lead`` ahead while ``free``; else the latch,
        set once at ``latch_lead()`` ahead when there is none yet."""
        if free:
            self.latch = None
            return self._target_for_lead(x, free_lead)
        if self.latch is None:
            self.latch = self._target_for_lead(x, latch_lead())
            self.latch_dir = self.direction
        return self.latch

    def _leaving(self, x: float) -> bool:
        """The link moves away from the latched stop by more than epsilon in the
        cycle, off its face by more than epsilon (a bounce on it is not)."""
        c = self.config
        assert self.latch is not None
        face = self.latch + (c.upper_face if self.latch_dir > 0 else c.lower_face)
        off = self.latch_dir * (face - x)
        return self.step_dx * self.latch_dir < -c.brake_epsilon and off > c.brake_epsilon

    def _command(
        self, target: float, carrier: float, force_pct: float, x: float
    ) -> BilateralCommand:
        c = self.config
        if c.carrier_limits is not None:
            target = min(max(target, c.carrier_limits[0]), c.carrier_limits[1])
        f = force_pct if math.isfinite(force_pct) else 0.0
        f = min(max(f, 0.0), 100.0)
        soft = 0.0 < f < 100.0 and self.latch is not None
        settled = self._carrier_prev is not None and abs(carrier - self._carrier_prev) < (
            c.brake_epsilon
        )
        frozen = self.latch is not None and target == self._target_prev
        away = self.latch is not None and self._leaving(x)
        self._carrier_prev = carrier
        self._target_prev = target
        brake = frozen and not soft and settled and not away
        return BilateralCommand(
            target=target,
            mode="force" if soft else "position",
            duty=f / 100.0 if soft else 0.0,
            force_sign=-self.direction,
            direction=self.direction,
            latched=self.latch is not None,
            brake=brake,
        )


class BilateralDecaffA(_Bilateral):
    """Analog DECAFF per joint: ``step(x, carrier, alpha_upper, alpha_lower,
    force_pct, dt_s)`` each cycle (distances in the joint's units, each
    measured in its own direction; ``inf`` for nothing in range)."""

    def __init__(self, config: BilateralConfig) -> None:
        super().__init__(config)
        self._alpha = {1: math.inf, -1: math.inf}

    def step(
        self,
        x: float,
        carrier: float,
        alpha_upper: float,
        alpha_lower: float,
        force_pct: float = 0.0,
        dt_s: float = 1e-3,
    ) -> BilateralCommand:
        c = self._begin(x, carrier, dt_s)
        for key, val in ((1, alpha_upper), (-1, alpha_lower)):
            if not math.isnan(val):
                self._alpha[key] = max(0.0, val)
        # backing away from a latched stop: the latch holds until the distance
        # to its surface exceeds alpha_star, unless an object on the other
        # side is nearer than the other stop.
        self._back_away(
            lambda: (
                self._alpha[self.latch_dir] > c.alpha_star
                or self._alpha[self.direction] < self._gap(x)
            )
        )
        alpha = min(self._alpha[self.direction], c.lead_cap)
        free = alpha > c.alpha_star and (self.latch is None or not (0.0 < force_pct))
        target = self._target(x, free, alpha, lambda: alpha)
        return self._command(target, carrier, force_pct, x)


class BilateralDecaffB(_Bilateral):
    """Binary DECAFF per joint: ``step(x, carrier, zone_upper, zone_lower,
    force_pct, dt_s)``; a zone flag is True while an object lies within
    ``alpha_star`` of the link in that direction."""

    def step(
        self,
        x: float,
        carrier: float,
        zone_upper: bool,
        zone_lower: bool,
        force_pct: float = 0.0,
        dt_s: float = 1e-3,
        alpha_star: float | None = None,
    ) -> BilateralCommand:
        """``alpha_star``: this cycle's zone depth in the joint's units, when the
        device works it out from its own kinematics (a multi-joint mechanism:
        the joint motion that carries the tip the zone's depth along its path);
        None: the configured one. Capped to the lead cap."""
        c = self._begin(x, carrier, dt_s)
        depth = c.alpha_star
        if alpha_star is not None and math.isfinite(alpha_star) and alpha_star > 0.0:
            depth = min(alpha_star, c.lead_cap)
        zone = {1: bool(zone_upper), -1: bool(zone_lower)}
        # backing away: hold while the latched side's zone is occupied,
        # unless the other side's zone is occupied too.
        self._back_away(lambda: zone[self.direction] or not zone[self.latch_dir])
        free = not zone[self.direction] and not (0.0 < force_pct)

        def entry_lead() -> float:
            # the object entered somewhere in the last exchange: on average
            # half a period's travel ago (eq. 5.9), mirrored downward.
            lead = depth - abs(self.velocity) * c.exchange_period_s / 2.0
            return min(max(lead, 0.0), c.lead_cap)

        target = self._target(x, free, c.lead_cap, entry_lead)
        return self._command(target, carrier, force_pct, x)


@dataclass(frozen=True, slots=True)
class TraditionalConfig:
    """The traditional baseline of one joint (its own units: N/m, N s/m, N or
    N m/rad, N m s/rad, N m)."""

    stiffness: float
    damping: float
    force_max: float

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping", "force_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"TraditionalConfig.{name} must be finite and >= 0, got {v!r}")
        if self.force_max <= 0.0:
            raise ValueError("TraditionalConfig.force_max must be > 0")


@dataclass(frozen=True, slots=True)
class TraditionalCommand:
    """One cycle's link force (+ toward higher coordinates), finite and within
    ``+-force_max``; ``saturated`` when the cap applied."""

    force: float
    saturated: bool


class TraditionalJoint:
    """Traditional control per joint: ``step(depth_upper, depth_lower, dt_s)``
    with the penetration past a surface on each side (>= 0 inside, <= 0 or
    ``inf``-free outside; NaN keeps the previous value)."""

    def __init__(self, config: TraditionalConfig) -> None:
        self.config = config
        self._depth = {1: 0.0, -1: 0.0}
        self._prev: dict[int, float] = {}

    def step(
        self, depth_upper: float, depth_lower: float, dt_s: float = 1e-3
    ) -> TraditionalCommand:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise ValueError(f"dt_s must be positive and finite, got {dt_s!r}")
        c = self.config
        force = 0.0
        for side, depth in ((1, depth_upper), (-1, depth_lower)):
            if not math.isnan(depth):
                self._depth[side] = depth if math.isfinite(depth) else -1.0
            d = max(0.0, self._depth[side])
            rate = (d - self._prev[side]) / dt_s if side in self._prev else 0.0
            self._prev[side] = d
            if d > 0.0:  # force only after penetration; the damper never pulls
                push = max(0.0, c.stiffness * d + c.damping * rate)
                force -= side * push
        capped = min(max(force, -c.force_max), c.force_max)
        return TraditionalCommand(force=capped, saturated=capped != force)
