"""The live mechanism's per-cycle core: one reading and the link events in,
one checked command and (on exchange cycles) one report frame out.

Rules of this module: pure like :mod:`haptic_pc.core` (no clock, no port, no
file: time is the reading's ``t_s``); the control itself is
:class:`~haptic_pc.mechanism.MechanismController`, shared with the lockstep
loop; this module adds the wire (decoding replies, encoding reports) and the
safety. One :meth:`MechanismCore.cycle`:

1. **the reading is checked**: every joint position finite and within its
   joint code's range (:meth:`protocol.JointCode.in_range`: what the report
   can carry), every carrier finite. A fault latches the safe state for the
   rest of the run (motors off, brakes open, no link force), with the joint
   and the value in ``safe_reason``;
2. **link events**: each :class:`~protocol.FrameReply` is decoded
   (:func:`~haptic_pc.mechanism.decode_reply`) with the report bytes it
   answers (``betas_deg``, paired by the connection); slots this controller
   does not understand are counted (``unexpected_slots``). STOP sets
   ``peer_stopped`` (the loop ends the run);
3. **safety**: kill or the foot switch released (the terminal's ``k`` /
   ``f``), or the watchdog (no valid byte for ``watchdog_s``): the safe
   command; **safe start**, as the finger's: at the start and after any of
   these, the safe command until a fresh reply says no stop is in contact (every
   slot understood, no Force code above 0: the device cannot pull a link out
   of a surface, the operator backs out); then control resumes with a
   fresh controller (no latch survives a gap) that starts from that reply;
4. **the command** (the controller's, or the safe one) is checked
   (:func:`~haptic_pc.mechanism.checked_mechanism_command`: finite targets,
   link forces within the motor limit); a command that fails the check is
   never written: the run goes safe (latched) and says why;
5. **the exchange**: at the first cycle at or after each ``k T``
   (``T = exchange_every / rate_hz``), the report frame is
   :func:`protocol.encode_positions` of the positions read (after a sensor
   fault, the last valid positions: the display keeps the mechanism where it
   was, and the mode frame says it is safe). When the safe state begins or
   ends, an announcement frame follows, ``MODE_SAFE`` (or ``MODE_FREE``) in
   every slot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import protocol
from protocol import FrameReply, PeerBack, PeerStopped, StatusCode

from .core import CoreConfig
from .mechanism import (
    MechanismCommand,
    MechanismControlConfig,
    MechanismController,
    checked_mechanism_command,
    decode_reply,
)

__all__ = ["SAFE_START", "MechanismCore", "MechanismCycleResult", "MechanismInputs"]

#: The safe state before the first reply (and after any other) says the tip is free.
SAFE_START = "safe start: waiting for a reply that the tip is outside every surface"


def _outside(inputs, controller: str) -> bool:
    """A reply says no stop is in contact: every joint's force code known and 0."""
    if controller == "traditional":
        return inputs.link_force is not None and all(f == 0.0 for f in inputs.link_force)
    return all(p == 0.0 for p in inputs.force_pct)  # NaN (unknown) is not 0


@dataclass(frozen=True, slots=True)
class MechanismInputs:
    """One cycle's sensors (SI): ``q`` joint positions, ``carriers`` the carriers;
    ``stop_contacts`` per joint (a stop touches the link; empty when unknown);
    the hand's ``foot_switch`` and ``kill``."""

    t_s: float
    q: tuple[float, ...]
    carriers: tuple[float, ...]
    stop_contacts: tuple[bool, ...] = ()
    foot_switch: bool = True
    kill: bool = False


@dataclass(frozen=True, slots=True)
class MechanismCycleResult:
    """What one cycle decided.

    Attributes:
        t_s: the reading's time, s.
        q, carriers: the reading (SI).
        command: the checked command written to the device.
        tip_m: the tip from the device's kinematics (NaN after a sensor fault).
        stop_contacts: per joint, a stop touches the link (the reading's).
        report_frame: the report frame's bytes this cycle, or None.
        mode_frame: every slot's ``MODE_*`` when the safe state began or ended.
        reply: a fresh reply was applied this cycle.
        safe: the safe command was written; ``safe_reason`` why ("" when not).
        events: operator messages raised this cycle.
        peer_stopped: the display machine sent STOP.
    """

    t_s: float
    q: tuple[float, ...]
    carriers: tuple[float, ...]
    command: MechanismCommand
    tip_m: tuple[float, float, float]
    stop_contacts: tuple[bool, ...]
    report_frame: tuple[int, ...] | None
    mode_frame: tuple[StatusCode, ...] | None
    reply: bool
    safe: bool
    safe_reason: str
    events: tuple[str, ...]
    peer_stopped: bool

    def made_safe(self, t_s: float, reason: str) -> MechanismCycleResult:
        """This result as the run's safe end at ``t_s`` (motors off)."""
        n = len(self.command.targets)
        return replace(
            self,
            t_s=t_s,
            command=MechanismCommand.safe(n),
            report_frame=None,
            mode_frame=None,
            reply=False,
            safe=True,
            safe_reason=reason,
            events=(),
        )


class MechanismCore:
    """The live mechanism's cycle (see the module docstring).

    Args:
        mechanism: prismatic, revolute, 3p or rrr.
        control: the controller and its parameters.
        faces: each joint's ``(lower_face, upper_face)`` (the device's).
        geometry: the device's kinematics.
        config: the rate, exchange interval and watchdog (``safety.watchdog_s``).
    """

    def __init__(
        self,
        mechanism: str,
        control: MechanismControlConfig,
        faces: Sequence[tuple[float, float]],
        geometry,
        config: CoreConfig,
    ) -> None:
        self.mechanism = mechanism
        self.codes = protocol.joint_codes(mechanism)
        self.n_joints = len(self.codes)
        if len(faces) != self.n_joints:
            raise ValueError(f"{mechanism} has {self.n_joints} joints, got {len(faces)} faces")
        self.control = control
        self.faces = tuple(faces)
        self.geometry = geometry
        self.config = config
        self.controller = MechanismController(control, self.faces, geometry)
        self.cycles = 0
        self.replies_applied = 0
        self.unexpected_slots = 0
        self.rejected_commands = 0
        self.exchanges = 0
        #: announcement frames of MODE_SAFE / MODE_FREE sent
        self.mode_frames = 0
        #: the latched reason (a sensor fault, a command that failed its check)
        self.latched = ""
        #: why the run first went safe ("" if it never did)
        self.first_safe_reason = ""
        self._t_prev: float | None = None
        self._q_prev: tuple[float, ...] | None = None
        self._last_heard: float | None = None
        self._next_exchange = 0.0
        self._last_frame: tuple[int, ...] | None = None
        self._was_safe = False
        self._peer_stopped = False
        self._pending = None
        self._mode_waiting: tuple[StatusCode, ...] | None = None
        self._armed = False
        self._why_prev = ""

    @property
    def exchange_period_s(self) -> float:
        return self.config.exchange_period_s

    def _check_reading(self, r: MechanismInputs) -> str:
        if len(r.q) != self.n_joints or len(r.carriers) != self.n_joints:
            return (
                f"sensor fault: {len(r.q)} positions and {len(r.carriers)} carriers read, "
                f"the {self.mechanism} has {self.n_joints} joints"
            )
        for code, q in zip(self.codes, r.q, strict=True):
            if not math.isfinite(q):
                return f"sensor fault: joint {code.name} reads {q!r}"
            if not code.in_range(q):
                return (
                    f"sensor fault: joint {code.name} reads {code.show(q)}, outside the "
                    f"report's range +-{code.show(code.position_limit)}"
                )
        for code, c in zip(self.codes, r.carriers, strict=True):
            if not math.isfinite(c):
                return f"sensor fault: joint {code.name}'s carrier reads {c!r}"
        return ""

    def cycle(
        self, reading: MechanismInputs, received: Sequence[object] = (), *, heard: bool = False
    ) -> MechanismCycleResult:
        """One cycle for ``reading`` and the link events since the last; ``heard``: a
        valid byte arrived since the last cycle."""
        t = float(reading.t_s)
        events: list[str] = []
        self.cycles += 1
        if self._last_heard is None:
            self._last_heard = t  # the run's start is no silence
        if heard:
            self._last_heard = t
        fault = self._check_reading(reading)
        if fault and not self.latched:
            self.latched = f"{fault} (latched until restart)"
            events.append(f"{self.latched}; motors off, brakes open")
        fresh = None
        for ev in received:
            if isinstance(ev, FrameReply):
                try:
                    dec = decode_reply(
                        self.control.controller,
                        self.mechanism,
                        self.codes,
                        ev.commands,
                        ev.betas_deg,
                        self.control.motor_force_max,
                    )
                except ValueError as exc:  # pragma: no cover - the connection frames it
                    events.append(f"reply ignored: {exc}")
                    continue
                self.unexpected_slots += dec.unexpected
                fresh = dec.inputs
            elif isinstance(ev, PeerStopped):
                self._peer_stopped = True
            elif isinstance(ev, PeerBack):
                events.append(f"link back after {ev.silent_s:.2f} s of silence")
        silent = t - self._last_heard
        why = self.latched
        if not why and reading.kill:
            why = "kill"
        if not why and not reading.foot_switch:
            why = "foot switch released"
        if not why and silent > self.config.safety.watchdog_s:
            why = f"watchdog: no valid byte for {silent:.3f} s"
        if why:
            self._armed = False
        elif not self._armed:
            if fresh is not None and _outside(fresh, self.control.controller):
                self._armed = True
            else:
                why = SAFE_START
        prev = self._why_prev
        kind = why.split(":")[0]  # "watchdog", "kill", ...: its figures change every cycle
        if why and kind != prev.split(":")[0] and why != SAFE_START and not self.latched:
            events.append(f"safe state: {why}; motors off, brakes open")
        elif why == SAFE_START and prev and prev != SAFE_START:
            events.append(f"{SAFE_START}; motors off")
        elif not why and prev:
            if self.first_safe_reason:
                events.append("safe state cleared: control resumes from a clean state")
            self.controller = MechanismController(self.control, self.faces, self.geometry)
            self._pending = None
        self._why_prev = why
        if fresh is not None:
            self._pending = fresh
        n = self.n_joints
        q = reading.q
        dt = t - self._t_prev if self._t_prev is not None and t > self._t_prev else (
            1.0 / self.config.rate_hz
        )  # fmt: skip
        applied = False
        if why:
            cmd = MechanismCommand.safe(n)
        else:
            q_prev = self._q_prev if self._q_prev is not None else q
            raw = self.controller.step(
                q, reading.carriers, q_prev, self._pending, fresh is not None, dt
            )
            applied = fresh is not None
            try:
                cmd = checked_mechanism_command(raw, n, self.control.motor_force_max)
            except ValueError as exc:
                self.rejected_commands += 1
                self.latched = why = f"command refused: {exc} (latched until restart)"
                events.append(f"{why}; motors off, brakes open")
                cmd = MechanismCommand.safe(n)
                applied = False
        if applied:
            self.replies_applied += 1
        mode = None
        if bool(why) != self._was_safe:
            code = StatusCode.MODE_SAFE if why else StatusCode.MODE_FREE
            mode = (code,) * (2 * n)
        self._was_safe = bool(why)
        if why and why != SAFE_START and not self.first_safe_reason:
            self.first_safe_reason = why
        frame = None
        if t + 1e-12 >= self._next_exchange:
            if not fault:
                self._last_frame = protocol.encode_positions(self.mechanism, q)
            if self._last_frame is None:  # a fault before any report: the zero position
                self._last_frame = protocol.encode_positions(self.mechanism, (0.0,) * n)
            frame = self._last_frame
            self.exchanges += 1
            period = self.exchange_period_s
            self._next_exchange += period
            if self._next_exchange <= t:  # fell behind (skipped cycles): no burst
                self._next_exchange = t + period
        elif mode is not None:
            self._mode_waiting = mode  # it follows the next exchange's report frame
            mode = None
        if frame is not None and self._mode_waiting is not None:
            mode = mode or self._mode_waiting
            self._mode_waiting = None
        if mode is not None:
            self.mode_frames += 1
        if not fault:
            self._q_prev = q
            tip = self.geometry.tip(q)
        else:
            tip = (math.nan, math.nan, math.nan)
        self._t_prev = t
        return MechanismCycleResult(
            t_s=t,
            q=tuple(q),
            carriers=tuple(reading.carriers),
            command=cmd,
            tip_m=tuple(tip),  # type: ignore[arg-type]
            stop_contacts=tuple(reading.stop_contacts),
            report_frame=frame,
            mode_frame=mode,
            reply=applied,
            safe=bool(why),
            safe_reason=why,
            events=tuple(events),
            peer_stopped=self._peer_stopped,
        )
