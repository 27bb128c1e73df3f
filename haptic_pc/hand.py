"""N finger channels over one framed link: one :class:`HapticCore` per finger.

Rules of this module: pure, like :mod:`haptic_pc.core` (no clock, no port, no
file), and it adds no control logic: every finger is a whole
:class:`~haptic_pc.core.HapticCore` (its own calibration, drum map,
controller, safety monitor and PWM), and this module only routes.

One :meth:`HandCore.cycle`:

1. the hand's reading is split per finger (:meth:`HandReading.finger`): each
   finger gets its own pots and the hand's one foot switch and one kill; a
   channel the backend reports faulted reads NaN, which the finger's
   calibration refuses;
2. link events are split per finger: a :class:`~protocol.FrameReply` becomes
   finger i's :class:`~protocol.Reply` (``commands[i]`` with the beta finger i
   sent in that frame), an :class:`~protocol.AnnouncementFrame` finger i's
   :class:`~protocol.Announcement`; everything about the link itself (STOP,
   silence, a new session) goes to every finger; whether a valid byte arrived
   (the watchdog's food) is the same for all;
3. every finger's core runs its cycle;
4. on exchange cycles (all cores count the same cycles) the fingers' report
   bytes make one report frame; when any finger's mode changed, an
   announcement frame carries every finger's current mode.

Fault isolation follows from the split: a finger whose sensor reads out of
range, whose channel the backend flags, or whose safety trips goes safe in
its own core (drive off, zero duty) while the other cores never see it. The
whole hand goes safe on what every core sees: a link silence (each watchdog
trips on the same timing), STOP, the pedal released or kill.

A faulted finger has no beta to report; its slot carries the last beta it
sent (its reply is then answered for a finger that is safe anyway, and the
display keeps showing it where it last was), 0 before any.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import protocol
from protocol import (
    Announcement,
    AnnouncementFrame,
    FrameReply,
    Reply,
    Status,
    StatusCode,
)
from shared.device import ActuatorCommand, DriveMode, HandReading, safe_command

from .controllers import ControlMode
from .core import CoreConfig, CycleResult, HapticCore

__all__ = ["HandCore", "HandCycleResult", "MODE_CODES"]

#: Each control mode's ``MODE_*`` code (the announcement frame's slot).
MODE_CODES = {
    ControlMode.FREE: StatusCode.MODE_FREE,
    ControlMode.HOLD: StatusCode.MODE_HOLD,
    ControlMode.FORCE: StatusCode.MODE_FORCE,
    ControlMode.SAFE: StatusCode.MODE_SAFE,
}


class ChannelCheck:
    """One finger channel's plausibility check, before its core sees the reading.

    * **not a number**: a NaN or infinite reading of either pot (a dead ADC channel);
    * **out of range**: the bend pot beyond its calibrated span by more than
      ``margin_deg`` worth of volts (a broken wire reads the rail; the
      calibration would clamp it to a plausible 0 or 180 deg), or the drum pot
      beyond its map by as much;
    * **stuck drum encoder**: under position control the drum reading stays more
      than ``stuck_error_deg`` from the target and does not move for
      ``stuck_s`` (a drum that moves, however slowly, is not stuck). Latched:
      a stuck encoder does not heal; the finger stays safe until restart.

    :meth:`fault` returns why the channel is not to be trusted ("" = fine).
    """

    def __init__(
        self,
        calibration,
        *,
        margin_deg: float = 30.0,
        stuck_error_deg: float = 20.0,
        stuck_s: float = 0.5,
    ) -> None:
        f = calibration.finger
        span = abs(f.v_high - f.v_low) * margin_deg / protocol.BETA_MAX_DEG
        self._finger_v = (min(f.v_low, f.v_high) - span, max(f.v_low, f.v_high) + span)
        dv = calibration.drum.volts
        dspan = abs(dv[-1] - dv[0]) * margin_deg / protocol.BETA_MAX_DEG
        self._drum_v = (min(dv) - dspan, max(dv) + dspan)
        self.calibration = calibration
        self.stuck_error_deg = stuck_error_deg
        self.stuck_s = stuck_s
        self.latched = ""
        self._stuck_since: float | None = None
        self._stuck_v = math.nan

    def fault(self, t_s: float, finger_v: float, drum_v: float, last: CycleResult | None) -> str:
        if self.latched:
            return self.latched
        lo, hi = self._finger_v
        if not (isinstance(finger_v, (int, float)) and math.isfinite(finger_v)):
            return f"bend pot reading is not a number ({finger_v!r})"
        if not (isinstance(drum_v, (int, float)) and math.isfinite(drum_v)):
            return f"drum pot reading is not a number ({drum_v!r})"
        if not lo <= finger_v <= hi:
            return f"bend pot out of range: {finger_v:.3f} V outside {lo:.3f}..{hi:.3f} V"
        lo, hi = self._drum_v
        if not lo <= drum_v <= hi:
            return f"drum pot out of range: {drum_v:.3f} V outside {lo:.3f}..{hi:.3f} V"
        far = (
            last is not None
            and last.command.mode is DriveMode.POSITION
            and math.isfinite(drum_v)
            and abs(last.gamma_deg - self.calibration.drum.deg_for_volts(drum_v))
            > self.stuck_error_deg
        )
        if not far or drum_v != self._stuck_v:
            self._stuck_since = t_s if far else None
            self._stuck_v = drum_v
            return ""
        if self._stuck_since is not None and t_s - self._stuck_since >= self.stuck_s:
            self.latched = (
                f"drum encoder stuck at {drum_v:.3f} V for {t_s - self._stuck_since:.2f} s "
                f"while the drum was driven to {last.gamma_deg:.1f} deg (latched until restart)"
            )
            return self.latched
        return ""


@dataclass(frozen=True, slots=True)
class HandCycleResult:
    """What one hand cycle decided: each finger's :class:`CycleResult` and the frames.

    Attributes:
        t_s: the reading's time, s.
        fingers: finger i's cycle in slot i.
        report_frame: the betas of this cycle's report frame (whole deg, finger i in
            slot i), or None on a cycle without an exchange.
        mode_frame: every finger's ``MODE_*`` code when any finger's mode changed
            since it was last reported (sent after the report frame), else None.
        foot_switch, kill: the hand's inputs as used this cycle.
        channel_faults: the backend's per-finger channel faults this cycle.
    """

    t_s: float
    fingers: tuple[CycleResult, ...]
    report_frame: tuple[int, ...] | None
    mode_frame: tuple[StatusCode, ...] | None
    foot_switch: bool
    kill: bool
    channel_faults: tuple[str, ...] = ()

    @property
    def commands(self) -> tuple[ActuatorCommand, ...]:
        """The checked command of each finger (what to write to the device)."""
        return tuple(r.command for r in self.fingers)

    @property
    def events(self) -> tuple[str, ...]:
        """Every finger's operator messages, each prefixed with the fingers it concerns
        (numbered 1..N, finger 1 first): ``finger 2: ...``, ``fingers 1, 3: ...``, or
        ``all fingers: ...``
        when every finger said the same (a link watchdog trips on all at once)."""
        who: dict[str, list[int]] = {}
        for i, r in enumerate(self.fingers):
            for e in r.events:
                who.setdefault(e, []).append(i)
        out = []
        n = len(self.fingers)
        for e, fingers in who.items():
            if n > 1 and len(fingers) == n:
                out.append(f"all fingers: {e}")
            elif len(fingers) == 1:
                out.append(f"finger {fingers[0] + 1}: {e}")
            else:
                out.append(f"fingers {', '.join(str(i + 1) for i in fingers)}: {e}")
        return tuple(out)

    @property
    def peer_stopped(self) -> bool:
        return any(r.peer_stopped for r in self.fingers)

    def made_safe(self, t_s: float, reason: str) -> HandCycleResult:
        """This result as the safe end of a run at ``t_s``: every finger drive off."""
        fingers = tuple(
            replace(
                r,
                t_s=t_s,
                mode=ControlMode.SAFE,
                duty=0.0,
                command=safe_command(r.command.servo_target_v),
                report_byte=None,
                mode_report=None,
                safe_reason=reason,
                events=(),
            )
            for r in self.fingers
        )
        return replace(self, t_s=t_s, fingers=fingers, report_frame=None, mode_frame=None)


class HandCore:
    """N :class:`HapticCore` channels behind one framed exchange (see the module docstring).

    Args:
        cores: one core per finger (1..5), distinct objects, all with the same
            rate and exchange interval (one loop, one exchange per period).
    """

    def __init__(self, cores: Sequence[HapticCore]) -> None:
        cores = tuple(cores)
        if not 1 <= len(cores) <= protocol.MAX_FINGERS:
            raise ValueError(f"a hand has 1..{protocol.MAX_FINGERS} finger cores, got {len(cores)}")
        if len({id(c) for c in cores}) != len(cores):
            raise ValueError("each finger needs its own HapticCore (the same one was given twice)")
        first = cores[0].config
        for i, c in enumerate(cores):
            if (c.config.rate_hz, c.config.exchange_every) != (first.rate_hz, first.exchange_every):
                raise ValueError(
                    f"finger {i + 1}'s core runs at {c.config.rate_hz:g} Hz exchanging every "
                    f"{c.config.exchange_every} cycles; finger 1's at {first.rate_hz:g} Hz "
                    f"every {first.exchange_every}: one loop needs one rate and one exchange"
                )
        self.cores = cores
        self._last_sent = [0] * len(cores)
        #: each finger's plausibility check (its own calibration's ranges)
        self.checks = tuple(ChannelCheck(c.calibration) for c in cores)
        self._last: list[CycleResult | None] = [None] * len(cores)
        self._faults = [""] * len(cores)

    @property
    def fingers(self) -> int:
        return len(self.cores)

    @property
    def config(self) -> CoreConfig:
        """The rate, exchange interval and safety every finger shares (finger 1's)."""
        return self.cores[0].config

    @property
    def cycles(self) -> int:
        return self.cores[0].cycles

    def _split(self, received: Sequence[object]) -> list[list[object]]:
        n = self.fingers
        per: list[list[object]] = [[] for _ in range(n)]
        for ev in received:
            if isinstance(ev, FrameReply):
                if len(ev.commands) != n:
                    continue  # cannot happen with N agreed; never misattribute a slot
                for i in range(n):
                    per[i].append(Reply(ev.commands[i], ev.betas_deg[i], ev.sent_s))
            elif isinstance(ev, AnnouncementFrame):
                if len(ev.messages) != n:
                    continue
                for i in range(n):
                    per[i].append(Announcement(ev.messages[i]))
            elif isinstance(ev, (Reply, Announcement, Status)):
                # an unframed reply (or bare command) belongs to one finger only when
                # there is one finger; with several it cannot be attributed
                if n == 1:
                    per[0].append(ev)
            else:
                for lst in per:  # the link's own news: every finger's
                    lst.append(ev)
        return per

    def cycle(
        self, reading: HandReading, received: Sequence[object] = (), *, heard: bool | None = None
    ) -> HandCycleResult:
        """One cycle of every finger for ``reading`` and the link events since the last.

        ``heard``: a valid byte arrived since the last cycle (None: ``bool(received)``).
        """
        n = self.fingers
        if reading.fingers != n:
            raise ValueError(f"the hand reading has {reading.fingers} fingers, the hand {n}")
        heard = bool(received) if heard is None else heard
        per = self._split(received)
        faults = []
        for i, check in enumerate(self.checks):
            why = reading.fault(i) or check.fault(
                reading.t_s, reading.finger_pot_v[i], reading.drum_pot_v[i], self._last[i]
            )
            faults.append(why)
        if any(faults):
            reading = replace(reading, channel_faults=tuple(faults))
        results = tuple(
            core.cycle(reading.finger(i), per[i], heard=heard) for i, core in enumerate(self.cores)
        )
        notes: list[tuple[int, str]] = []
        for i, why in enumerate(faults):
            if bool(why) != bool(self._faults[i]):
                notes.append((i, f"channel fault: {why}; this finger goes safe alone"
                              if why else "channel fault cleared"))  # fmt: skip
            self._faults[i] = why
        self._last = list(results)
        if notes:
            results = tuple(
                replace(r, events=r.events + tuple(t for j, t in notes if j == i))
                for i, r in enumerate(results)
            )
        frame = modes = None
        if results[0].report_byte is not None:
            betas = []
            for i, r in enumerate(results):
                b = r.report_byte
                if b is not None and 0 <= b <= protocol.BETA_MAX_DEG:
                    self._last_sent[i] = b
                betas.append(self._last_sent[i])
            frame = tuple(betas)
            if any(r.mode_report is not None for r in results):
                modes = tuple(MODE_CODES[r.mode] for r in results)
        return HandCycleResult(
            t_s=float(reading.t_s),
            fingers=results,
            report_frame=frame,
            mode_frame=modes,
            foot_switch=bool(reading.foot_switch_pressed),
            kill=bool(reading.kill),
            channel_faults=tuple(faults) if any(faults) else (),
        )
