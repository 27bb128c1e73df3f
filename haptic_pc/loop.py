"""The fixed-rate real-time loop: the core, a wall clock, the serial endpoint and the log.

Rules of this module: everything that knows about real time lives here and
nothing else does. Per cycle ``k`` (period ``P = 1 / rate``, deadline
``t0 + (k + 1) P``):

1. poll the endpoint without waiting: its :class:`protocol.HapticConnection`
   turns what arrived into events (each reply paired with the report it
   answers; invalid bytes counted and dropped; at most a bounded number of
   bytes handled per cycle, the rest waiting in order for the next);
2. read the device at the cycle's scheduled time ``k P`` (a real DAQ stamps
   its own samples; a simulated world advances on a uniform grid), apply the
   input overrides (foot switch / kill from the terminal or a script);
3. :meth:`HapticCore.cycle`, write the checked command, register the report
   byte (exchange cycles) with the connection (it opens the reply's FIFO
   slot) and hand the bytes to the sender thread (:class:`ReportSender`: a
   pty write's p99 is ~1 ms), log the row;
4. wait for the deadline: ``time.sleep`` for all but the last ``spin_s``,
   then spin on ``perf_counter`` (sleep alone overshoots by 50–100 us).

The run lasts ``seconds`` of monotonic wall time (not a count of cycles).
When it ends, the safe command is written to the device and, as the last
row, to the cycle log.

A cycle whose work ends after its deadline is a *missed deadline*. When the
loop falls more than one whole period behind it does not try to catch up with
a burst of back-to-back cycles: it skips to the next slot (counted in
``skipped``). Achieved rate, cycle-time p50 / p99 (the work, not the wait)
and missed deadlines are reported every ``report_every_s`` and at the end;
each progress line also summarises the interval's cycles (contact entries,
beta's range, the largest force code, the share of each mode:
:mod:`haptic_pc.progress`) instead of sampling the state at the moment it is
printed, which aliases with a tapping finger's rhythm.
"""

from __future__ import annotations

import math
import queue
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TextIO

import numpy as np

from protocol import LinkError
from shared.app import SECONDS_RANGE, ExitCode, freeze_garbage, unfreeze_garbage
from shared.device import Device, DeviceError, EndOfInput, SensorReading, safe_command
from shared.link import LinkLost

from .controllers import ControlMode
from .core import CycleResult, HapticCore
from .cycle_log import CycleLog
from .hand import ChannelCheck
from .progress import IntervalSummary

__all__ = [
    "InputOverrides",
    "LoopOutcome",
    "LoopStats",
    "RealTimeLoop",
    "ReportSender",
    "TimingRecorder",
    "parse_foot_switch_script",
]


@dataclass
class InputOverrides:
    """Inputs forced from outside the device (the terminal, a script).

    The terminal thread writes single attributes and the loop reads them; each
    assignment is atomic under the GIL, and a change acts on the next cycle.

    The foot switch used is the device's AND this one (either can release
    it); kill is the device's OR this one. ``foot_switch_script`` is a list of
    ``(t_s, pressed)`` changes applied at those loop times (simulation).
    """

    foot_switch_pressed: bool = True
    kill: bool = False
    foot_switch_script: list[tuple[float, bool]] = field(default_factory=list)

    def apply(self, reading: SensorReading) -> SensorReading:
        """``reading`` with the overrides applied (the same object when none acts)."""
        foot = self.foot_switch_pressed and (
            not self.foot_switch_script or self._scripted(reading.t_s)
        )
        if foot and not self.kill:
            return reading
        return replace(
            reading,
            foot_switch_pressed=reading.foot_switch_pressed and foot,
            kill=reading.kill or self.kill,
        )

    def _scripted(self, t_s: float) -> bool:
        state = True
        for t, pressed in self.foot_switch_script:
            if t_s >= t:
                state = pressed
        return state


def parse_foot_switch_script(
    text: str, run_s: float | None = None
) -> list[tuple[float, bool]]:
    """``"2.0:up,3.5:down"`` -> ``[(2.0, False), (3.5, True)]`` (times in s).

    Each time is a finite number of seconds >= 0 and within a run of ``run_s``
    seconds (None: until stopped, then within ``--seconds``' own limit): an event
    the run never reaches is a typo, not a plan (``1e308:up`` used to be taken).
    """
    out = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        t, _, state = part.partition(":")
        state = state.strip().lower()
        if state not in ("up", "down", "released", "pressed"):
            raise ValueError(f"foot switch event {part!r}: use TIME:up or TIME:down")
        try:
            ts = float(t)
        except ValueError:
            raise ValueError(f"foot switch event {part!r}: {t!r} is not a time in s") from None
        if not (math.isfinite(ts) and ts >= 0):
            raise ValueError(f"foot switch event {part!r}: time must be a finite number >= 0 s")
        end = SECONDS_RANGE.hi if run_s is None else run_s
        if ts > end:
            raise ValueError(
                f"foot switch event {part!r}: {ts:g} s is after the run's end "
                + (f"(--seconds {run_s:g})" if run_s is not None else f"(at most {end:g} s)")
            )
        out.append((ts, state in ("down", "pressed")))
    return sorted(out)


class ReportSender(threading.Thread):
    """Writes report bytes on its own thread, so a slow ``write`` never delays a cycle.

    A pty write usually takes ~10 us but its p99 is ~1 ms on a busy machine
    (the write wakes the peer); done inline, every exchange cycle risked a
    missed deadline. The control thread only enqueues; the syscall releases
    the GIL. A failure (:class:`~shared.link.LinkLost`) is kept in ``error``
    and re-raised by the loop on its next cycle.
    """

    def __init__(self, endpoint: object) -> None:
        super().__init__(name="haptic-pc-sender", daemon=True)
        self.endpoint = endpoint
        self.q: queue.SimpleQueue[bytes | None] = queue.SimpleQueue()
        self.error: BaseException | None = None
        self.sent = 0

    def send(self, data: bytes) -> None:
        """Queue bytes prepared by the endpoint (``Endpoint.prepare``) for writing."""
        self.q.put(data)

    def run(self) -> None:
        while True:
            data = self.q.get()
            if data is None:
                return
            try:
                self.endpoint.write(data)
                self.sent += len(data)
            except BaseException as exc:  # noqa: BLE001 - handed to the loop
                self.error = exc
                return

    def close(self, timeout_s: float = 1.0) -> None:
        """Send what is queued, then stop the thread."""
        self.q.put(None)
        self.join(timeout_s)


class TimingRecorder:
    """Per-cycle work times in a fixed ring, plus whole-run counts: bounded memory.

    The ring holds the last ``capacity`` work times (s); percentiles of a long
    run are over that many recent cycles (65,536 by default: 65 s at 1 kHz),
    while ``n``, ``missed``, ``skipped`` and ``max_s`` cover the whole run. Nothing
    is allocated per cycle, so a run of any length (``--seconds 0``) keeps a
    constant footprint (about 0.5 MB).
    """

    def __init__(self, capacity: int = 1 << 16) -> None:
        self.capacity = max(int(capacity), 1)
        self._ring = np.zeros(self.capacity)
        self.n = 0
        self.missed = 0
        self.skipped = 0
        self.max_s = 0.0

    def add(self, work_s: float, missed: bool) -> None:
        self._ring[self.n % self.capacity] = work_s
        self.n += 1
        if work_s > self.max_s:
            self.max_s = work_s
        if missed:
            self.missed += 1

    def since(self, start_n: int) -> np.ndarray:
        """The work times of cycles ``start_n .. n - 1`` still in the ring, oldest first."""
        start = max(start_n, self.n - self.capacity, 0)
        if start >= self.n:
            return self._ring[:0].copy()
        i, j = start % self.capacity, self.n % self.capacity
        if i < j:
            return self._ring[i:j].copy()
        return np.concatenate([self._ring[i:], self._ring[:j]])

    @property
    def work_s(self) -> np.ndarray:
        """The work times still held (the last ``capacity`` cycles), oldest first."""
        return self.since(0)


@dataclass(frozen=True)
class LoopStats:
    """Timing figures of a run (or of one reporting window).

    Attributes:
        cycles: cycles run.
        elapsed_s: wall time, s.
        achieved_hz: cycles / elapsed, Hz.
        work_p50_s, work_p99_s, work_max_s: per-cycle work time, s.
        missed: cycles whose work ended after their deadline.
        skipped: whole periods skipped after falling behind.
    """

    cycles: int
    elapsed_s: float
    achieved_hz: float
    work_p50_s: float
    work_p99_s: float
    work_max_s: float
    missed: int
    skipped: int

    @property
    def missed_fraction(self) -> float:
        return self.missed / self.cycles if self.cycles else 0.0

    @classmethod
    def from_samples(
        cls,
        work_s: np.ndarray,
        elapsed_s: float,
        missed: int,
        skipped: int,
        *,
        cycles: int | None = None,
        max_s: float | None = None,
    ) -> LoopStats:
        """Figures from work-time samples (s); ``cycles`` and ``max_s`` default to theirs."""
        n = len(work_s) if cycles is None else cycles
        if len(work_s):
            p50, p99 = np.percentile(work_s, [50, 99])
            mx = float(np.max(work_s))
        else:
            p50 = p99 = mx = 0.0
        if max_s is not None:
            mx = max(mx, max_s)
        hz = n / elapsed_s if elapsed_s > 0 else 0.0
        return cls(n, elapsed_s, hz, float(p50), float(p99), mx, missed, skipped)

    def summary(self) -> str:
        return (
            f"rate {self.achieved_hz:.1f} Hz over {self.elapsed_s:.2f} s, "
            f"cycle p50 {self.work_p50_s * 1e6:.0f} us p99 {self.work_p99_s * 1e6:.0f} us "
            f"max {self.work_max_s * 1e6:.0f} us, missed {self.missed} "
            f"({100 * self.missed_fraction:.2f} %), skipped {self.skipped}"
        )

    def to_dict(self) -> dict:
        return {
            "cycles": self.cycles,
            "elapsed_s": self.elapsed_s,
            "achieved_hz": self.achieved_hz,
            "work_p50_s": self.work_p50_s,
            "work_p99_s": self.work_p99_s,
            "work_max_s": self.work_max_s,
            "missed": self.missed,
            "missed_fraction": self.missed_fraction,
            "skipped": self.skipped,
        }


@dataclass(frozen=True)
class LoopOutcome:
    """How a run ended: ``reason``, the exit code and the timing figures."""

    reason: str
    exit_code: int
    stats: LoopStats
    last: CycleResult | None = None


class RealTimeLoop:
    """Runs ``core`` against ``device`` and ``endpoint`` at ``core.config.rate_hz``.

    Args:
        core: the per-cycle core.
        device: the device backend.
        endpoint: the serial endpoint (``None``: no link; the watchdog never
            feeds, useful for a bench test of the loop alone).
        seconds: run length, s (None: until stopped).
        log: the CSV cycle log, or None.
        overrides: terminal / scripted inputs.
        report_every_s: period of the progress line, s (0: never).
        out: where progress and events go (stderr), as ``haptic-pc: ...`` lines.
        say: or this takes each message instead (haptic-pc: its logger).
        spin_s: the last part of each wait spent spinning, s.
        on_cycle: called with each result (tests, benchmarks).
    """

    def __init__(
        self,
        core: HapticCore,
        device: Device,
        endpoint: object | None,
        *,
        seconds: float | None = None,
        log: CycleLog | None = None,
        overrides: InputOverrides | None = None,
        report_every_s: float = 1.0,
        out: TextIO = sys.stderr,
        say: Callable[[str], None] | None = None,
        spin_s: float = 3e-4,
        on_cycle: Callable[[CycleResult], None] | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.core = core
        self.device = device
        self.endpoint = endpoint
        conn = getattr(endpoint, "connection", None)
        if conn is not None:
            # one watchdog: the safety layer's limit also decides which replies are stale
            conn.watchdog_s = core.config.safety.watchdog_s
            if hasattr(endpoint, "bound_backlog"):
                # ... and how old a backlog may grow: beyond it, an overrun
                endpoint.bound_backlog(conn.watchdog_s)
        self.seconds = seconds
        self.log = log
        self.overrides = overrides or InputOverrides()
        self.report_every_s = report_every_s
        self.out = out
        self._say_to = say
        self.spin_s = spin_s
        self.on_cycle = on_cycle
        self.clock = clock
        self.period_s = 1.0 / core.config.rate_hz
        self.stop_requested = threading.Event()
        self.stop_reason = "stopped"
        self.timing = TimingRecorder()
        # the one-finger channel's plausibility check (a hand checks each finger itself)
        self._check = ChannelCheck(core.calibration) if hasattr(core, "calibration") else None
        self._fault = ""
        self._last_result: CycleResult | None = None

    def request_stop(self, reason: str = "stopped") -> None:
        self.stop_reason = reason
        self.stop_requested.set()

    def _say(self, text: str) -> None:
        if self._say_to is not None:
            self._say_to(text)
        else:
            print(f"haptic-pc: {text}", file=self.out, flush=True)

    def _wait_until(self, deadline: float) -> None:
        clock = self.clock
        left = deadline - clock()
        if left > self.spin_s:
            time.sleep(left - self.spin_s)
        while clock() < deadline:
            pass

    # -- the per-cycle steps a hand of several fingers replaces (haptic_pc.hand_loop) --

    def _read(self, t_s: float) -> SensorReading:
        """The device's reading at loop time ``t_s`` with the overrides applied."""
        return self.overrides.apply(self.device.read(t_s))

    def _step(self, reading: SensorReading, received: list, heard: bool) -> CycleResult:
        """The core's cycle, its command written to the device.

        The channel's plausibility check (:class:`haptic_pc.hand.ChannelCheck`, the
        hand's per-finger check) runs first: a pot beyond its calibrated span (a broken
        wire reads the rail, which the calibration would clamp to a plausible 0 or 180
        deg) or a stuck drum encoder makes the core see NaN volts, so the finger goes
        safe instead of being driven from a made-up angle. The log keeps the volts read.
        """
        check = self._check
        why = (
            check.fault(reading.t_s, reading.finger_pot_v, reading.drum_pot_v, self._last_result)
            if check is not None
            else ""
        )
        seen = reading
        if why:
            seen = replace(reading, finger_pot_v=math.nan, drum_pot_v=math.nan)
        res = self.core.cycle(seen, received, heard=heard)
        if bool(why) != bool(self._fault):
            note = f"channel fault: {why}; the finger goes safe" if why else "channel fault cleared"
            res = replace(res, events=(*res.events, note))
        self._fault = why
        self._last_result = res
        self.device.write(res.command)
        return res

    def _outgoing(self, res: CycleResult) -> bytes:
        """The bytes this cycle sends (registered with the connection), b"" for none."""
        if res.report_byte is None:
            return b""
        ep = self.endpoint
        data = ep.prepare(res.report_byte)
        if res.mode_report is not None:
            data += ep.prepare(res.mode_report)
        return data

    def _new_summary(self) -> IntervalSummary:
        return IntervalSummary()

    def _summarise(self, summary: IntervalSummary, res: CycleResult) -> None:
        summary.add(res.mode, res.beta_deg, res.force_percent)

    def _write_safe(self, last: CycleResult | None) -> object:
        """Write the safe command (drive off) to the device; returns what was written."""
        v = self.device.servo_max_v if last is None else last.command.servo_target_v
        cmd = safe_command(v)
        self.device.write(cmd)
        return cmd

    def _safe_row(self, last: CycleResult, reason: str) -> CycleResult:
        """``last`` as the log's final row: the safe command the device was left with."""
        return replace(
            last,
            t_s=last.t_s + self.period_s,
            mode=ControlMode.SAFE,
            duty=0.0,
            command=safe_command(last.command.servo_target_v),
            report_byte=None,
            mode_report=None,
            safe_reason=f"end of run: {reason}",
            events=(),
        )

    def _go_safe(
        self, last: CycleResult | None, reading: SensorReading | None, reason: str
    ) -> None:
        try:
            self._write_safe(last)
        except Exception as exc:  # noqa: BLE001 - best effort on the way down
            self._say(f"could not write the safe command: {exc}")
        else:
            self._say("safe state: motor off (drive off written to the device)")
        if self.log is not None and last is not None and reading is not None:
            # the command the device was left with is the log's last row
            final = self._safe_row(last, reason)
            try:
                self.log.write(replace(reading, t_s=final.t_s), final)
            except (OSError, ValueError) as exc:
                self._say(f"could not log the safe command: {exc}")

    def run(self) -> LoopOutcome:
        """Run until ``seconds``, a stop request, the peer's STOP, or a failure."""
        ep = self.endpoint
        period = self.period_s
        clock = self.clock
        k = 0
        last: CycleResult | None = None
        reading: SensorReading | None = None
        reason, code = "finished", ExitCode.OK
        timing = self.timing
        sender = ReportSender(ep) if ep is not None else None
        if sender is not None:
            sender.start()
        # Objects alive now (modules, calibration, ...) move to a permanent generation,
        # so a full collection during the run has little to scan.
        freeze_garbage()
        conn = getattr(ep, "connection", None)
        if conn is not None:
            conn.expect_from(ep.now())  # the gap since the handshake is no silence
        # the run's time starts after that set-up (a collection in a big process can take
        # longer than a short run: cycle 0 must not start behind its slot)
        t0 = clock()
        next_report = t0 + self.report_every_s if self.report_every_s > 0 else math.inf
        win_start_n, win_start_t, win_missed = 0, t0, 0
        interval = self._new_summary()  # what happened since the last progress line
        try:
            # run length is wall time (monotonic), not a count of cycles: a loop that
            # skips slots, or a rate it cannot reach, still ends on time
            t_end = math.inf if self.seconds is None else t0 + self.seconds
            while clock() < t_end:
                if self.stop_requested.is_set():
                    reason = self.stop_reason
                    break
                start = clock()
                if ep is not None:
                    valid_before = ep.stats.valid
                    received = ep.poll(0.0)
                    heard = ep.stats.valid != valid_before
                else:
                    received, heard = [], False
                # the device is read at the cycle's scheduled time: a real DAQ stamps its
                # own samples; the simulated world then advances on a uniform grid
                reading = self._read(k * period)
                res = self._step(reading, received, heard)
                if sender is not None:
                    if sender.error is not None:
                        raise sender.error
                    data = self._outgoing(res)
                    if data:
                        sender.send(data)
                if self.log is not None:
                    self.log.write(reading, res)
                if self.on_cycle is not None:
                    self.on_cycle(res)
                last = res
                self._summarise(interval, res)
                for e in res.events:
                    self._say(e)
                end = clock()
                deadline = t0 + (k + 1) * period
                timing.add(end - start, end > deadline)
                if res.peer_stopped:
                    reason = "the display machine sent STOP"
                    break
                fault = next((e for e in received if isinstance(e, LinkError)), None)
                if fault is not None:
                    reason, code = f"link error: {fault.reason}", ExitCode.LINK_LOST
                    break
                if end >= next_report:
                    w = timing.since(win_start_n)
                    st = LoopStats.from_samples(
                        w, end - win_start_t, timing.missed - win_missed, timing.skipped,
                        cycles=timing.n - win_start_n,
                    )  # fmt: skip
                    self._say(f"{st.summary()}; {interval.line()}")
                    win_start_n, win_start_t, win_missed = timing.n, end, timing.missed
                    next_report = end + self.report_every_s
                k += 1
                behind = clock() - (t0 + k * period)
                if behind > period:
                    skip = int(behind // period)
                    timing.skipped += skip
                    k += skip
                self._wait_until(t0 + k * period)
        except EndOfInput as exc:
            reason = str(exc) or "device input ended"
        except LinkLost as exc:
            reason, code = f"link lost: {exc}", ExitCode.LINK_LOST
        except DeviceError as exc:
            reason, code = f"device failed: {exc}", ExitCode.DEVICE
        finally:
            self._go_safe(last, reading, reason)
            unfreeze_garbage()
            if sender is not None:
                sender.close()
                if sender.error is not None and code == ExitCode.OK:
                    reason, code = f"link lost: {sender.error}", ExitCode.LINK_LOST
        elapsed = clock() - t0
        stats = LoopStats.from_samples(
            timing.work_s, elapsed, timing.missed, timing.skipped,
            cycles=timing.n, max_s=timing.max_s,
        )  # fmt: skip
        return LoopOutcome(reason, code, stats, last)


class KeyboardControl(threading.Thread):
    """Reads terminal commands on a daemon thread: ``f`` toggles the foot switch,
    ``k`` toggles kill, ``q`` stops the run (each followed by Enter)."""

    HELP = "keys (then Enter): f = foot switch toggle, k = kill toggle, q = quit"

    def __init__(self, loop: RealTimeLoop, stream: TextIO = sys.stdin) -> None:
        super().__init__(name="haptic-pc-keys", daemon=True)
        self.loop = loop
        self.stream = stream

    def run(self) -> None:
        ov = self.loop.overrides
        for line in self.stream:
            cmd = line.strip().lower()
            if cmd == "f":
                ov.foot_switch_pressed = not ov.foot_switch_pressed
                state = "pressed" if ov.foot_switch_pressed else "released"
                self.loop._say(f"foot switch {state} (terminal)")
            elif cmd == "k":
                ov.kill = not ov.kill
                self.loop._say(f"kill {'ON' if ov.kill else 'off'} (terminal)")
            elif cmd == "q":
                self.loop.request_stop("stopped from the terminal")
                return
            elif cmd:
                self.loop._say(self.HELP)
