"""Safety: what may reach the motor this cycle, whatever the controller wants.

Rules of this module: pure, no clock (time comes in as ``t_s``). It decides,
once per cycle and in this order of precedence:

1. **Kill input or sensor fault** (a NaN or out-of-range finger reading):
   motor off in this same cycle (drive ``OFF``).
2. **Foot switch released** (the source's normally-open pedal in series with
   the motor supply): motor off in this same cycle. No force is displayed
   unless the pedal is down.
3. **Link watchdog**: no valid byte for ``watchdog_s`` -> the safe state:
   the drum is retracted to ``beta + alpha_max`` under position control
   (moving away from the finger, it cannot push it) for ``retract_s``, then
   the motor is switched off. A message says so; recovery is automatic when
   valid bytes return (through the safe start below). A retract begun is
   finished (the motor stays on, driving the drum to its retract target, for
   the rest of ``retract_s``) even when the link returns sooner.
4. **Safe start** (at start-up and after any of the above): nothing but the
   retracted, motor-off state until a valid command has arrived and it says
   the finger is outside every surface; then the force duty ramps from 0 to
   its full value over ``ramp_s``. A finger held inside a surface when the
   link comes back stays safe (it never re-engages a press in progress: the
   drum is retracted away from it and cannot be brought back into contact
   without pushing it); one message tells the operator to withdraw it, and
   vr_pc's HUD says the same while it shows haptic_pc's mode as safe with the
   finger inside (docs/faults.md).
5. **Force clamp**: the duty never exceeds ``max_duty``; NaN becomes 0.

Whatever passes is turned into an :class:`~shared.device.ActuatorCommand`
by the core and checked by :func:`~shared.device.checked_command`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .controllers import ControlMode, ControlOutput

__all__ = ["SafetyConfig", "SafetyDecision", "SafetyMonitor"]


@dataclass(frozen=True, slots=True)
class SafetyConfig:
    """Safety parameters.

    Attributes:
        watchdog_s: longest silence (no valid byte) before the safe state, s.
        retract_s: how long the safe state drives the drum away before the
            motor goes off, s.
        ramp_s: duration of the force ramp after (re)arming, s (0 = none).
        max_duty: force clamp, fraction of F_max (0..1).
        alpha_max_deg: where the safe state retracts the drum to, ahead of
            the finger, deg.
    """

    watchdog_s: float = 0.25
    retract_s: float = 0.3
    ramp_s: float = 0.2
    max_duty: float = 1.0
    alpha_max_deg: float = 50.0

    def __post_init__(self) -> None:
        for name in ("watchdog_s", "retract_s", "ramp_s", "alpha_max_deg"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.watchdog_s <= 0:
            raise ValueError("watchdog_s must be > 0")
        if not 0.0 <= self.max_duty <= 1.0:
            raise ValueError(f"max_duty must be in 0..1, got {self.max_duty!r}")


@dataclass(frozen=True, slots=True)
class SafetyDecision:
    """The safety layer's verdict for one cycle.

    Attributes:
        output: what to do (``SAFE`` mode when overridden).
        motor_allowed: False forces drive ``OFF`` (motor cut) this cycle.
        armed: force display is allowed (safe start passed).
        ramp: the force ramp's factor applied to the duty, 0..1.
        watchdog_tripped: the link watchdog is in its safe state.
        clamped: the duty was clamped (NaN, above ``max_duty``).
        reason: why the state is safe ("" when it is not).
    """

    output: ControlOutput
    motor_allowed: bool
    armed: bool
    ramp: float
    watchdog_tripped: bool
    clamped: bool
    reason: str


class SafetyMonitor:
    """Keeps the safety state across cycles; :meth:`step` once per cycle."""

    def __init__(self, config: SafetyConfig | None = None) -> None:
        self.config = config or SafetyConfig()
        self.armed = False
        self.watchdog_tripped = False
        self._armed_at_s = 0.0
        self._safe_since_s: float | None = None
        self._told_to_withdraw = False
        #: the link came back after a watchdog trip and the safe start has not re-armed
        self._after_gap = False
        #: Messages for the operator since the last :meth:`take_events`.
        self.events: list[str] = []

    def take_events(self) -> list[str]:
        ev, self.events = self.events, []
        return ev

    def _disarm(self) -> None:
        self.armed = False

    def step(
        self,
        t_s: float,
        beta_deg: float,
        wanted: ControlOutput,
        *,
        finger_ok: bool,
        foot_switch_pressed: bool,
        kill: bool,
        seconds_since_valid: float,
        link_seen: bool,
        outside_surfaces: bool,
        peer_stopped: bool = False,
    ) -> SafetyDecision:
        """Decide this cycle (see the module docstring for the order of rules).

        Args:
            t_s: this cycle's time, s.
            beta_deg: the finger bend (finite when ``finger_ok``), deg.
            wanted: the controller's output.
            finger_ok: the finger reading is a finite, in-range number.
            foot_switch_pressed: the pedal is down.
            kill: the emergency-stop input is active.
            seconds_since_valid: time since the last valid byte, s.
            link_seen: at least one valid byte has arrived (else the start-up
                wait, not a watchdog trip).
            outside_surfaces: the latest command says the finger is clear of
                every surface.
            peer_stopped: the display machine said STOP.
        """
        c = self.config
        beta = beta_deg if finger_ok else 90.0
        retract = beta + c.alpha_max_deg
        cut = None
        if kill:
            cut = "kill input active"
        elif not finger_ok:
            cut = "finger sensor fault (reading not a number in range)"
        elif not foot_switch_pressed:
            cut = "foot switch released"
        elif peer_stopped:
            cut = "display machine stopped"
        if cut is not None:
            if self.armed or self.watchdog_tripped:
                self.events.append(f"motor off: {cut}")
            self._disarm()
            self._safe_since_s = None
            return SafetyDecision(
                ControlOutput(ControlMode.SAFE, retract),
                False,
                False,
                0.0,
                self.watchdog_tripped,
                False,
                cut,
            )

        silent = seconds_since_valid > c.watchdog_s
        if link_seen and silent:
            if not self.watchdog_tripped:
                self.watchdog_tripped = True
                self._safe_since_s = t_s
                self.events.append(
                    f"link watchdog: no valid byte for {seconds_since_valid:.3f} s "
                    f"(limit {c.watchdog_s:g} s) - safe state: motor off, drum retracted "
                    f"to beta + {c.alpha_max_deg:g} deg"
                )
            self._disarm()
            since = self._safe_since_s if self._safe_since_s is not None else t_s
            retracting = t_s - since < c.retract_s
            return SafetyDecision(
                ControlOutput(ControlMode.SAFE, retract),
                retracting,
                False,
                0.0,
                True,
                False,
                "link watchdog",
            )
        if self.watchdog_tripped and not silent:
            self.watchdog_tripped = False
            self._after_gap = True
            self.events.append("link recovered: valid bytes again; re-arming (safe start)")

        if not self.armed:
            if link_seen and outside_surfaces:
                self.armed = True
                self._armed_at_s = t_s
                self._safe_since_s = None
                self._told_to_withdraw = self._after_gap = False
                self.events.append("armed: finger outside every surface; force ramping up")
            else:
                if self._after_gap and not self._told_to_withdraw:
                    # a held press after a link gap: it stays safe (motor off) until the
                    # finger is out; say so once, the operator cannot guess it
                    self._told_to_withdraw = True
                    self.events.append(
                        "the finger is inside a surface: withdraw it to re-arm (motor off, "
                        "drum retracted until the display reports it outside)"
                    )
                why = (
                    "waiting for the first command"
                    if not link_seen
                    else ("waiting for the finger to leave the surface")
                )
                # a retract the watchdog began finishes even when the link is back before
                # it did: cutting the motor mid-swing let the drum coast past 180 deg
                since = self._safe_since_s
                retracting = since is not None and t_s - since < c.retract_s
                return SafetyDecision(
                    ControlOutput(ControlMode.SAFE, retract),
                    retracting,
                    False,
                    0.0,
                    False,
                    False,
                    why,
                )

        ramp = 1.0 if c.ramp_s <= 0 else min(1.0, max(0.0, (t_s - self._armed_at_s) / c.ramp_s))
        out = wanted
        clamped = False
        if out.mode is ControlMode.FORCE:
            duty = out.duty
            if duty != duty or duty < 0:
                duty, clamped = 0.0, True
            if duty > c.max_duty:
                duty, clamped = c.max_duty, True
            duty *= ramp
            if duty != out.duty:
                out = ControlOutput(out.mode, out.drum_target_deg, duty)
        return SafetyDecision(out, True, True, ramp, False, clamped, "")
