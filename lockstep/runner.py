"""The lockstep runner: the same haptic core, in simulated time, with an in-process display peer.

Rules of this module: no sleeping, no port, no thread. Cycle ``k`` happens at
``t = t0 + k / rate``; the device is read at ``t``, the core decides, the
command is written, and on exchange cycles the report byte is handed to the
peer, whose reply is delivered to the core at the first cycle at or after
``t + delay_s`` (the round trip: at 9600 baud one byte each way is 2.08 ms).
The peer sees the byte half-way, at ``t + delay_s / 2``.

The bytes go through the same :class:`protocol.HapticConnection` the live
loop uses: each report opens a FIFO slot, each reply is paired with the
report it answers, stale and unpaired replies are discarded and counted,
``STOP`` and invalid bytes are handled there and nowhere else.

Fault injection: ``peer_stalls`` are intervals ``(start_s, end_s)`` during
which the peer is frozen (``kill -STOP`` ... ``kill -CONT``): a report it
would see inside one waits, in order, and is answered at ``end_s`` (the
whole backlog in one burst, as a resumed process reads it in one read).

The peer is any callable ``peer(byte, t_s) -> reply byte or None`` — for
example :meth:`vr_pc.contact_model.ContactModel.respond` (betas alone) — or
returning a tuple of bytes sent back to back (:class:`vr_pc.display_peer.DisplayPeer`:
vr_pc's own connection and contact model, the reply and an unsolicited
announcement after it). ``peer=None`` never answers (a dead link).

The result keeps a per-cycle trace in numpy arrays, with helpers for what the
experiments measure (first contact, peak penetration, oscillation).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from haptic_pc.core import CycleResult, HapticCore
from protocol import HapticConnection
from shared.device import Device, EndOfInput, SensorReading
from shared.spec import LINK

__all__ = ["LockstepResult", "LockstepStepper", "Peer", "TraceRecorder", "run_lockstep"]

#: ``peer(report_byte, t_s) -> command byte, bytes, or None``.
Peer = Callable[[int, float], "int | tuple[int, ...] | None"]

MODE_CODES = {"free": 0, "hold": 1, "force": 2, "safe": 3}

#: Round trip of one byte each way at 9600 baud 8N1, s.
DEFAULT_DELAY_S = LINK.round_trip_s


class LockstepStepper:
    """One lockstep cycle at a time: ``stepper(reading) -> ActuatorCommand``.

    The same exchange model as :func:`run_lockstep` (replies delivered at the
    first cycle at or after ``t + delay_s``), for callers that own the time
    loop themselves — e.g. ``experiments run``'s controller hook, which reads
    the device, calls this, and writes the command. ``last`` is the latest
    :class:`~haptic_pc.core.CycleResult`.
    """

    def __init__(
        self,
        core: HapticCore,
        peer: Peer | None,
        *,
        delay_s: float = DEFAULT_DELAY_S,
        peer_stalls: Sequence[tuple[float, float]] = (),
        connection: HapticConnection | None = None,
    ) -> None:
        if not (delay_s >= 0 and math.isfinite(delay_s)):
            raise ValueError(f"delay_s must be a finite number >= 0, got {delay_s!r}")
        for a, b in peer_stalls:
            if not (math.isfinite(a) and math.isfinite(b) and b >= a):
                raise ValueError(f"a peer stall must be (start_s, end_s), end >= start: {(a, b)}")
        self.core = core
        self.peer = peer
        self.delay_s = delay_s
        self.peer_stalls = sorted(peer_stalls)
        self.connection = connection or HapticConnection(
            coding=core.controller.needs_coding, watchdog_s=core.config.safety.watchdog_s
        )
        self.pending: collections.deque[tuple[float, int]] = collections.deque()
        #: reports the frozen peer has not read yet: (time it reads them, byte)
        self.inbox: collections.deque[tuple[float, int]] = collections.deque()
        self.last: CycleResult | None = None

    @property
    def invalid_bytes(self) -> int:
        """Reply bytes that were not valid commands (counted by the connection, dropped)."""
        return self.connection.stats.invalid

    def _stall_end(self, t_s: float) -> float | None:
        for a, b in self.peer_stalls:
            if a <= t_s < b:
                return b
        return None

    def _to_peer(self, byte: int, seen_s: float) -> None:
        end = self._stall_end(seen_s)
        if end is not None or self.inbox:
            self.inbox.append((seen_s if end is None else end, byte))
            return
        self._answer(byte, seen_s)

    def _answer(self, byte: int, seen_s: float) -> None:
        reply = self.peer(byte, seen_s)
        if reply is None:  # a display never answers a mode report
            return
        for i, out in enumerate((reply,) if isinstance(reply, int) else reply):
            # bytes after the first follow it on the wire, one byte time each
            self.pending.append((seen_s + self.delay_s / 2 + i * self.delay_s / 2, out))

    def cycle(self, reading: SensorReading) -> CycleResult:
        """Deliver due replies, run the core, hand the report byte to the peer."""
        t = reading.t_s
        inbox = self.inbox
        while inbox and inbox[0][0] <= t + 1e-12:
            seen, byte = inbox.popleft()
            self._answer(byte, seen)
        due = bytearray()
        pending = self.pending
        while pending and pending[0][0] <= t + 1e-12:
            due.append(pending.popleft()[1])
        conn = self.connection
        valid_before = conn.stats.valid
        events = conn.receive_data(bytes(due), t) if (due or conn.buffered) else []
        res = self.core.cycle(reading, events, heard=conn.stats.valid != valid_before)
        if res.report_byte is not None:
            conn.send_byte(res.report_byte, t)
            if self.peer is not None:
                self._to_peer(res.report_byte, t + self.delay_s / 2)
                if res.mode_report is not None:
                    self._to_peer(res.mode_report, t + self.delay_s / 2)
        self.last = res
        return res

    def __call__(self, reading: SensorReading):
        return self.cycle(reading).command


@dataclass
class LockstepResult:
    """Per-cycle trace of a lockstep run (arrays of equal length, one entry per cycle).

    Attributes:
        t_s, beta_deg, beta_dot_deg_s, drum_deg, gamma_deg, duty: as in
            :class:`~haptic_pc.core.CycleResult` (deg, deg/s, 0..1).
        mode: :data:`MODE_CODES` value per cycle (0 free, 1 hold, 2 force, 3 safe).
        motor_on, watchdog, armed: booleans per cycle.
        report_byte, command_byte: byte sent this cycle / latest command
            byte received (-1 for none).
        probes: extra per-cycle values from the ``probe`` callable (e.g. the
            simulated world's true finger angle).
        events: ``(t_s, message)`` raised by the safety layer.
        invalid_bytes: reply bytes that were not valid commands (dropped).
    """

    t_s: np.ndarray
    beta_deg: np.ndarray
    beta_dot_deg_s: np.ndarray
    drum_deg: np.ndarray
    gamma_deg: np.ndarray
    duty: np.ndarray
    mode: np.ndarray
    motor_on: np.ndarray
    watchdog: np.ndarray
    armed: np.ndarray
    report_byte: np.ndarray
    command_byte: np.ndarray
    probes: dict[str, np.ndarray] = field(default_factory=dict)
    events: list[tuple[float, str]] = field(default_factory=list)
    invalid_bytes: int = 0
    ended_early: str = ""

    def __len__(self) -> int:
        return len(self.t_s)

    def _series(self, key: str | None) -> np.ndarray:
        if key is None:
            return self.beta_deg
        return self.probes[key] if key in self.probes else getattr(self, key)

    def first_contact_index(self, surface_deg: float, key: str | None = None) -> int | None:
        """First cycle at which the finger (``key``, default measured beta) reaches the surface."""
        idx = np.flatnonzero(self._series(key) >= surface_deg)
        return int(idx[0]) if idx.size else None

    def first_contact_deg(self, surface_deg: float, key: str | None = None) -> float | None:
        """Where the finger first stopped at or past ``surface_deg``: the first local maximum.

        The finger's angle at the first cycle after reaching the surface at
        which it stops advancing (beta' <= 0), deg; None if it never reached it.
        """
        x = self._series(key)
        i = self.first_contact_index(surface_deg, key)
        if i is None:
            return None
        d = np.diff(x[i:])
        stop = np.flatnonzero(d <= 0)
        j = i + (int(stop[0]) if stop.size else len(d))
        return float(x[j])

    def peak_penetration_deg(self, surface_deg: float, key: str | None = None) -> float:
        """Largest ``beta - surface`` over the run, deg (0 if never past it)."""
        return float(max(0.0, np.max(self._series(key)) - surface_deg))

    def oscillation_deg(self, last_s: float = 0.5, key: str | None = None) -> float:
        """max - min of the finger angle over the last ``last_s`` seconds, deg."""
        x = self._series(key)
        sel = self.t_s >= self.t_s[-1] - last_s
        return float(np.ptp(x[sel])) if sel.any() else 0.0

    def oscillation_last_reports_deg(self, n: int = 10) -> float:
        """max - min of the last ``n`` betas sent (the source's oscillation measure), deg."""
        sent = self.report_byte[(self.report_byte >= 0) & (self.report_byte <= 180)]
        return float(np.ptp(sent[-n:])) if sent.size else 0.0

    def mode_fraction(self, mode: str) -> float:
        """Fraction of cycles spent in ``mode`` ("free", "hold", "force", "safe")."""
        return float(np.mean(self.mode == MODE_CODES[mode])) if len(self) else 0.0


class TraceRecorder:
    """Collects one :class:`LockstepResult` cycle by cycle (at most ``capacity`` cycles).

    The one place a cycle becomes a trace row: :func:`run_lockstep` and the hand
    runner (:mod:`lockstep.hand`, one recorder per finger) both record through it.
    """

    def __init__(self, capacity: int) -> None:
        n = capacity
        self._cols = {
            k: np.zeros(n)
            for k in ("t_s", "beta_deg", "beta_dot_deg_s", "drum_deg", "gamma_deg", "duty")
        }
        self._ints = {
            k: np.full(n, -1, dtype=np.int16) for k in ("mode", "report_byte", "command_byte")
        }
        self._bools = {k: np.zeros(n, dtype=bool) for k in ("motor_on", "watchdog", "armed")}
        self._probes: dict[str, list[float]] = collections.defaultdict(list)
        self._events: list[tuple[float, str]] = []
        self.count = 0

    def record(self, t_s: float, res: CycleResult, probes: dict[str, float] | None) -> None:
        """One cycle at ``t_s`` (s): the core's result and the probe's values (or None)."""
        k = self.count
        cols, ints, bools = self._cols, self._ints, self._bools
        if probes is not None:
            for key, val in probes.items():
                self._probes[key].append(val)
        cols["t_s"][k] = res.t_s
        cols["beta_deg"][k] = res.beta_deg
        cols["beta_dot_deg_s"][k] = res.beta_dot_deg_s
        cols["drum_deg"][k] = res.drum_deg
        cols["gamma_deg"][k] = res.gamma_deg
        cols["duty"][k] = res.duty
        ints["mode"][k] = MODE_CODES[res.mode.value]
        ints["report_byte"][k] = -1 if res.report_byte is None else res.report_byte
        ints["command_byte"][k] = -1 if res.last_command_byte is None else res.last_command_byte
        bools["motor_on"][k] = res.command.motor_on
        bools["watchdog"][k] = res.watchdog
        bools["armed"][k] = res.armed
        self._events.extend((t_s, e) for e in res.events)
        self.count = k + 1

    def result(self, *, invalid_bytes: int = 0, ended_early: str = "") -> LockstepResult:
        """The trace so far as a :class:`LockstepResult`."""
        count = self.count
        trim = {k: v[:count] for k, v in {**self._cols, **self._ints, **self._bools}.items()}
        return LockstepResult(
            **trim,
            probes={k: np.asarray(v[:count]) for k, v in self._probes.items()},
            events=self._events,
            invalid_bytes=invalid_bytes,
            ended_early=ended_early,
        )


def run_lockstep(
    core: HapticCore,
    device: Device,
    peer: Peer | None,
    *,
    seconds: float,
    rate_hz: float | None = None,
    t0_s: float = 0.0,
    delay_s: float = DEFAULT_DELAY_S,
    probe: Callable[[Device], dict[str, float]] | None = None,
    reading_filter: Callable[[SensorReading], SensorReading] | None = None,
    on_cycle: Callable[[CycleResult], None] | None = None,
    stop_on_peer_stop: bool = True,
    peer_stalls: Sequence[tuple[float, float]] = (),
) -> LockstepResult:
    """Run ``core`` against ``device`` and ``peer`` for ``seconds`` of simulated time.

    Args:
        core: the haptic core (its config's ``rate_hz`` unless ``rate_hz``).
        device: any :class:`~shared.device.Device`, read at simulated times.
        peer: the display machine's stand-in, or None for a silent link.
        seconds: simulated duration, s.
        t0_s: simulated start time (after a calibration run, for example), s.
        delay_s: reply round-trip delay, s (>= 0).
        probe: called after each write; its values are traced in ``probes``.
        reading_filter: transforms each reading (foot-switch or kill scripts).
        on_cycle: called with each :class:`~haptic_pc.core.CycleResult`.
        stop_on_peer_stop: end the run when the peer sends STOP.
        peer_stalls: ``(start_s, end_s)`` intervals the peer is frozen (see the module).
    """
    rate = rate_hz if rate_hz is not None else core.config.rate_hz
    if not (rate > 0 and seconds >= 0):
        raise ValueError("rate must be > 0 and seconds >= 0")
    n = int(round(seconds * rate))
    dt = 1.0 / rate
    trace = TraceRecorder(n)
    stepper = LockstepStepper(core, peer, delay_s=delay_s, peer_stalls=peer_stalls)
    ended = ""
    for k in range(n):
        t = t0_s + k * dt
        try:
            reading = device.read(t)
        except EndOfInput as exc:
            ended = str(exc) or "device input ended"
            break
        if reading_filter is not None:
            reading = reading_filter(reading)
        res = stepper.cycle(reading)
        device.write(res.command)
        trace.record(t, res, probe(device) if probe is not None else None)
        if on_cycle is not None:
            on_cycle(res)
        if stop_on_peer_stop and res.peer_stopped:
            ended = "peer sent STOP"
            break
    return trace.result(invalid_bytes=stepper.invalid_bytes, ended_early=ended)
