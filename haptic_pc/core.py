"""The per-cycle core: one sensor reading and the received commands in, one actuator command out.

Rules of this module: it is pure with respect to the outside world. It knows
no clock (time is the reading's ``t_s``), no port and no file; the real-time
loop (:mod:`haptic_pc.loop`) and the lockstep runner
(:mod:`lockstep`) both drive the same :class:`HapticCore`, so what a
test measures in simulated time is what runs against a real port.

One :meth:`HapticCore.cycle`:

1. calibration: finger-pot volts -> beta (eq. 3.1, clamped 0..180 deg), drum
   pot -> drum angle (the 20-deg map); beta' from a short backward difference;
2. link events (from :class:`protocol.HapticConnection`): each
   :class:`~protocol.Reply` is handed to the controller with the beta of
   the report it answers (the connection pairs them first-in first-out and
   discards stale ones); :class:`~protocol.PeerStopped` and silence feed the
   safety layer. After any recovery (a silence longer than the watchdog
   ended, the watchdog re-armed) the controller starts from a clean state
   (a restarted display's completed handshake, :class:`~protocol.PeerHello`,
   keeps the wall until the new session's first reply; a lone HELLO,
   :class:`~protocol.StrayHello`, changes nothing and is logged once), and
   the connection only lets replies to reports sent after it through, so a
   latch comes from fresh exchanges only;
3. controller -> safety (kill, foot switch, watchdog, safe start, force
   clamp) -> PWM (relay on/off this cycle in force mode);
4. the command is mapped to volts and passed through
   :func:`~shared.device.checked_command` — nothing NaN or out of range
   reaches the actuator;
5. on every ``exchange_every``-th cycle, the byte to send (beta, whole deg)
   and, when the mode changed since it was last reported, the mode code
   (``MODE_FREE`` / ``HOLD`` / ``FORCE`` / ``SAFE``) to send after it, for the
   display's readout (vr_pc never answers it).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable
from dataclasses import dataclass

import protocol
from protocol import (
    Announcement,
    Force,
    HandshakeDone,
    PeerBack,
    PeerHello,
    PeerStopped,
    PreContact,
    Reply,
    Status,
    StatusCode,
    StrayHello,
)
from shared.device import (
    ActuatorCommand,
    CommandRejected,
    DriveMode,
    SensorReading,
    checked_command,
    safe_command,
)

from .calibration import Calibration
from .controllers import Controller, ControlMode, ExchangeContext, FingerState
from .pwm import ErrorAccumulatingPwm, Modulator
from .safety import SafetyConfig, SafetyMonitor

__all__ = ["CoreConfig", "CycleResult", "HapticCore", "exchange_every_for"]

BETA_MAX_DEG = float(protocol.BETA_MAX_DEG)
_ZONE_CODES = (StatusCode.ZONE_EMPTY, StatusCode.ZONE_OCCUPIED)
#: A command the controller receives.
Command = PreContact | Force | Status
_MODE_CODES = {
    ControlMode.FREE: int(StatusCode.MODE_FREE),
    ControlMode.HOLD: int(StatusCode.MODE_HOLD),
    ControlMode.FORCE: int(StatusCode.MODE_FORCE),
    ControlMode.SAFE: int(StatusCode.MODE_SAFE),
}


def exchange_every_for(rate_hz: float, exchange_hz: float) -> int:
    """Cycles between exchanges for an exchange rate ``exchange_hz`` (Hz), at least 1.

    At 1000 Hz: 29 Hz -> every 34 cycles (29.4 Hz), 11 Hz -> every 91 (11.0 Hz).
    """
    if not (rate_hz > 0 and exchange_hz > 0):
        raise ValueError("rates must be positive")
    return max(1, round(rate_hz / exchange_hz))


@dataclass(frozen=True, slots=True)
class CoreConfig:
    """Core parameters.

    Attributes:
        rate_hz: control rate, Hz (the period is used for the exchange period
            T; the actual time step comes from the readings).
        exchange_every: f, cycles between exchanges with the display machine.
        velocity_window: cycles the beta' backward difference spans (a
            12-bit pot over 180 deg is 0.044 deg per count: over 1 ms that is
            44 deg/s of noise per count, over 10 ms 4.4 deg/s).
        safety: the safety layer's parameters.
        report_mode: send the controller mode to the display when it changes
            (one extra byte after that exchange's beta).
    """

    rate_hz: float = 1000.0
    exchange_every: int = 34
    velocity_window: int = 10
    safety: SafetyConfig = SafetyConfig()
    report_mode: bool = True

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"rate_hz must be positive, got {self.rate_hz!r}")
        if not (isinstance(self.exchange_every, int) and self.exchange_every >= 1):
            raise ValueError(
                f"exchange_every must be a whole number >= 1, got {self.exchange_every!r}"
            )
        if not (isinstance(self.velocity_window, int) and self.velocity_window >= 1):
            raise ValueError("velocity_window must be a whole number >= 1")

    @property
    def exchange_period_s(self) -> float:
        """T, seconds between exchanges."""
        return self.exchange_every / self.rate_hz


@dataclass(frozen=True, slots=True)
class CycleResult:
    """Everything one cycle decided (what the log and the lockstep trace record).

    Attributes:
        t_s: the reading's time, s.
        beta_deg: calibrated finger bend, deg (NaN on a sensor fault).
        beta_dot_deg_s: its rate, deg/s.
        drum_deg: the drum's measured position, deg (from the drum map).
        mode: FREE / HOLD / FORCE, or SAFE when safety overrode the controller.
        gamma_deg: drum target, deg (clamped to 0..180).
        duty: PWM duty after safety, 0..1.
        command: the checked actuator command (what to write to the device).
        report_byte: the byte to send to the display machine this cycle, or None.
        mode_report: a ``MODE_*`` status byte to send after ``report_byte``
            (the mode changed since it was last reported), or None.
        last_command_byte: the latest valid command byte received, or None.
        force_percent: the latest force code's percent, or None after a
            pre-contact code.
        armed, watchdog, clamped: safety flags (see :class:`SafetyDecision`).
        foot_switch, kill: the inputs as used this cycle.
        safe_reason: why the state is safe ("" when it is not).
        events: operator messages raised this cycle (watchdog, recovery, ...).
        peer_stopped: the display machine sent STOP (the loop may end).
    """

    t_s: float
    beta_deg: float
    beta_dot_deg_s: float
    drum_deg: float
    mode: ControlMode
    gamma_deg: float
    duty: float
    command: ActuatorCommand
    report_byte: int | None
    mode_report: int | None
    last_command_byte: int | None
    force_percent: int | None
    armed: bool
    watchdog: bool
    clamped: bool
    foot_switch: bool
    kill: bool
    safe_reason: str
    events: tuple[str, ...]
    peer_stopped: bool

    @property
    def motor_on(self) -> bool:
        return self.command.motor_on


class HapticCore:
    """Calibration -> controller -> safety -> PWM -> checked command, per cycle.

    Args:
        calibration: volts <-> degrees.
        controller: the control law.
        pwm: the modulator (default :class:`~haptic_pc.pwm.ErrorAccumulatingPwm`).
        config: rates, exchange interval, safety.
        servo_min_v, servo_max_v: the device's servo set-point range, V
            (``Device.servo_min_v`` / ``servo_max_v``).
        refine_context: a hook for experiments that model a different wire
            (the accuracy sweep's fine wire): called with each received command
            and its :class:`~haptic_pc.controllers.ExchangeContext` just before
            the controller sees them, it returns the context the controller
            gets. None (the default, the live loop): unchanged.

    Attributes:
        last_beta_deg: the calibrated finger bend of the latest cycle, deg
            (NaN before the first cycle or when the pot reading was invalid).
    """

    def __init__(
        self,
        calibration: Calibration,
        controller: Controller,
        *,
        pwm: Modulator | None = None,
        config: CoreConfig | None = None,
        servo_min_v: float = 0.0,
        servo_max_v: float = 5.0,
        refine_context: Callable[[Command, ExchangeContext], ExchangeContext] | None = None,
    ) -> None:
        self.calibration = calibration
        self.refine_context = refine_context
        self.last_beta_deg = math.nan
        self.controller = controller
        self.pwm = pwm if pwm is not None else ErrorAccumulatingPwm()
        self.config = config or CoreConfig()
        self.servo_min_v = servo_min_v
        self.servo_max_v = servo_max_v
        self.safety = SafetyMonitor(self.config.safety)
        self.cycles = 0
        self.rejected_commands = 0
        self._hist_t = [0.0] * self.config.velocity_window
        self._hist_b = [0.0] * self.config.velocity_window
        self._hist_n = 0
        self._beta_sent: float | None = None
        self._last_valid_t: float | None = None
        self._last_cmd_byte: int | None = None
        self._force: int | None = None
        self._peer_stopped = False
        self._in_force = False
        self._mode_reported: int | None = None
        self._sent: collections.deque[float] = collections.deque(maxlen=64)
        self._events: list[str] = []
        #: the local coding's K / B announcements, assembled (``protocol._impedance``)
        self._impedance = protocol.ImpedanceAssembler()

    # -- pieces ------------------------------------------------------------

    def _velocity(self, t: float, beta: float) -> float:
        n = self.config.velocity_window
        i = self._hist_n % n
        if self._hist_n >= n:
            t0, b0 = self._hist_t[i], self._hist_b[i]
        elif self._hist_n:
            t0, b0 = self._hist_t[0], self._hist_b[0]
        else:
            t0, b0 = t, beta
        self._hist_t[i] = t
        self._hist_b[i] = beta
        self._hist_n += 1
        dt = t - t0
        return (beta - b0) / dt if dt > 0 else 0.0

    def _surface_class(self, rigid: bool) -> None:
        """vr_pc's announcement of the surface ahead: rigid or soft at wire resolution."""
        before = self.controller.surface_class
        self.controller.on_surface_class(rigid)
        if self.controller.surface_class != before:
            how = "held as a position stop" if rigid else "rendered by force control"
            self._events.append(f"display: surface {self.controller.surface_class} ({how})")

    def _history_to(self, sent_deg: float) -> tuple[float, ...]:
        """The betas sent up to the report a reply answers (oldest first, at most 3).

        The reply's report is found as the newest sent beta equal to it: a repeat
        of the same whole degree further back only occurs when the finger turned
        (its step is then about 0 and the zone rule gives the same depth).
        """
        sent = list(self._sent)
        for i in range(len(sent) - 1, -1, -1):
            if sent[i] == sent_deg:
                return tuple(sent[max(0, i - 2) : i + 1])
        return (sent_deg,)

    def _take(self, item: object, t: float, beta: float, beta_dot: float) -> None:
        """One link event (or, without a connection, a bare command message)."""
        if isinstance(item, Announcement):
            item = item.message
        if isinstance(item, Status) and protocol.is_impedance_code(item.code):
            # the local coding's K and B (announcements: no reply, no FIFO slot)
            done = self._impedance.feed(item.code)
            take = getattr(self.controller, "on_impedance", None)
            if done is not None and take is not None:
                take(done.stiffness_n_per_m, done.damping_n_s_per_m)
            return
        if isinstance(item, Status) and item.code in protocol.ANNOUNCEMENTS:
            self._surface_class(item.code is StatusCode.SURFACE_RIGID)
            return
        if isinstance(item, Reply):
            msg, sent = item.command, float(item.beta_deg)
        elif isinstance(item, (PreContact, Force)) or (
            isinstance(item, Status) and item.code in _ZONE_CODES
        ):
            # a bare command (unit tests, callers without a connection): paired
            # with the newest beta sent
            msg = item
            sent = self._beta_sent if self._beta_sent is not None else beta
        else:
            if isinstance(item, PeerStopped):
                if not self._peer_stopped:
                    self.controller.reset()
                self._peer_stopped = True
            elif isinstance(item, (PeerBack, HandshakeDone)):
                self.controller.reset()  # recovery: latch again from fresh exchanges only
                self._peer_stopped = False
            elif isinstance(item, PeerHello):
                # a restarted display completed its handshake: the wall held stays until
                # the new session's first reply confirms it or moves it (its alpha)
                self._peer_stopped = False
            elif isinstance(item, StrayHello) and item.count == 1:
                self._events.append(
                    "link: a lone HELLO from the display mid-session (no handshake followed): "
                    "ignored, the session and the wall kept (further ones are only counted: "
                    "stray_hello in STATS)"
                )
            return
        self._peer_stopped = False
        self._last_cmd_byte = protocol.encode_command(msg)
        self._force = msg.percent if isinstance(msg, Force) else None
        ctx = ExchangeContext(
            sent, beta, beta_dot, self.config.exchange_period_s, self._history_to(sent)
        )
        if self.refine_context is not None:
            ctx = self.refine_context(msg, ctx)
        self.controller.on_command(msg, ctx)

    # -- the cycle -----------------------------------------------------------

    def cycle(
        self, reading: SensorReading, received: list | tuple = (), *, heard: bool | None = None
    ) -> CycleResult:
        """Run one control cycle for ``reading`` and the link events since the last.

        ``heard``: a valid byte arrived since the last cycle (it feeds the
        watchdog; a keep-alive or a stale reply gives no event but is proof
        of life). None: ``bool(received)``.
        """
        t = float(reading.t_s)
        cal = self.calibration
        v = reading.finger_pot_v
        finite_v = isinstance(v, (int, float)) and math.isfinite(v)
        beta = cal.finger.beta_deg(v) if finite_v else math.nan
        self.last_beta_deg = beta
        finger_ok = finite_v and 0.0 <= beta <= BETA_MAX_DEG
        dv = reading.drum_pot_v
        drum = (
            cal.drum.deg_for_volts(dv)
            if isinstance(dv, (int, float)) and math.isfinite(dv)
            else math.nan
        )
        beta_dot = self._velocity(t, beta) if finger_ok else 0.0
        if beta_dot != beta_dot:
            beta_dot = 0.0

        was_tripped = self.safety.watchdog_tripped
        if received if heard is None else heard:
            self._last_valid_t = t
        for item in received:
            self._take(item, t, beta if finger_ok else 0.0, beta_dot)

        wanted = self.controller.output(FingerState(t, beta if finger_ok else 0.0, beta_dot, drum))
        since = math.inf if self._last_valid_t is None else t - self._last_valid_t
        decision = self.safety.step(
            t,
            beta,
            wanted,
            finger_ok=finger_ok,
            foot_switch_pressed=bool(reading.foot_switch_pressed),
            kill=bool(reading.kill),
            seconds_since_valid=since,
            link_seen=self._last_valid_t is not None,
            outside_surfaces=self.controller.outside_surfaces,
            peer_stopped=self._peer_stopped,
        )
        if decision.watchdog_tripped != was_tripped:
            # stale latches must not survive a link loss, nor anything from before
            # it the recovery
            self.controller.reset()
        out = decision.output
        gamma = out.drum_target_deg
        if gamma != gamma:
            gamma = beta + self.config.safety.alpha_max_deg if finger_ok else BETA_MAX_DEG
        gamma = min(max(gamma, 0.0), BETA_MAX_DEG)
        target_v = cal.drum.volts_for_deg(gamma)

        duty = 0.0
        if out.mode is ControlMode.FORCE:
            duty = out.duty
            self._in_force = True
            cmd = ActuatorCommand(DriveMode.FORCE, target_v, self.pwm.step(duty), 1)
        else:
            if self._in_force:
                self.pwm.reset()
                self._in_force = False
            if out.mode is ControlMode.SAFE and not decision.motor_allowed:
                cmd = safe_command(target_v)
            else:
                cmd = ActuatorCommand(DriveMode.POSITION, target_v, True, 1)
        try:
            cmd = checked_command(cmd, servo_min_v=self.servo_min_v, servo_max_v=self.servo_max_v)
        except CommandRejected:
            self.rejected_commands += 1
            lo, hi = sorted((self.servo_min_v, self.servo_max_v))
            cmd = safe_command(hi if target_v != target_v else min(max(target_v, lo), hi))
            duty = 0.0

        report = mode_report = None
        if self.cycles % self.config.exchange_every == 0:
            if finger_ok:
                report = protocol.encode_report(beta)
                self._beta_sent = float(report)
                self._sent.append(self._beta_sent)
            else:
                report = int(StatusCode.KEEPALIVE)
            code = _MODE_CODES[out.mode]
            if self.config.report_mode and code != self._mode_reported:
                mode_report = self._mode_reported = code
        self.cycles += 1
        events = self._events + self.controller.take_notes() + self.safety.take_events()
        self._events = []
        return CycleResult(
            t_s=t,
            beta_deg=beta,
            beta_dot_deg_s=beta_dot,
            drum_deg=drum,
            mode=out.mode,
            gamma_deg=gamma,
            duty=duty,
            command=cmd,
            report_byte=report,
            mode_report=mode_report,
            last_command_byte=self._last_cmd_byte,
            force_percent=self._force,
            armed=decision.armed,
            watchdog=decision.watchdog_tripped,
            clamped=decision.clamped,
            foot_switch=bool(reading.foot_switch_pressed),
            kill=bool(reading.kill),
            safe_reason=decision.reason,
            events=tuple(events),
            peer_stopped=self._peer_stopped,
        )
