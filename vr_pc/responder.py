"""The serial side of vr_pc: a thread that answers every received beta at once.

Rules of this module: the thread is the only user of the link. It waits on
the port (blocking read with a short timeout, so it can stop), and for each
finger angle that arrives it runs the contact model and writes the reply
before looking at anything else: it never waits for a frame, a lock held by
the renderer, or a clock tick. The renderer only reads :meth:`Responder.status`
(a snapshot) and the :class:`~vr_pc.scene.Trace`.

Several fingers (a :class:`~vr_pc.hand_model.HandModel` of N >= 2, agreed in
the handshake): each report frame is answered by one reply frame with the
same sequence number, slot i from finger i's own contact model, written
before anything else; a surface-class announcement frame follows when any
finger has one due. haptic_pc's per-finger ``MODE_*`` announcement frames
are noted per finger. The finger-count answer (accepted, or refused with the
reason) is logged once per offer; a refusal also shows in the readout
(:attr:`Responder.link_error`); a hand (N >= 2) never answers the refused
session's reports (counted in :attr:`Responder.unanswered_refused`) until a
new ``HELLO`` starts another session: a one-finger haptic_pc facing a hand
display gets no reply it could take for its own finger's. A one-finger
display answers every beta whatever came before, as it always has. A hand whose
fingers come from one object follows the count haptic_pc offers
(:meth:`HandModel.resize`). One finger keeps the single-byte exchange
described next, byte for byte.

The link's state is the endpoint's :class:`protocol.DisplayConnection`:
it answers every ``HELLO`` (``HELLO_ACK``) and haptic_pc's coding
announcement (the model's coding follows it unless the user fixed it with
``--coding``; then a mismatch is refused with ``CODING_REFUSED`` and said in
the log and the readout), and turns the bytes into events. This module
acts on them: a beta is answered, a ``MODE_*`` announcement noted, the
first ``STOP`` of a run logged once (repeats are only counted), and the
connection's own watchdog — no valid byte for ``watchdog_s`` — shows as
"peer silent" in the readout and the log.

Reply latency is measured from the moment the read returned the byte to the
moment the write of the reply returned (``time.perf_counter``). That is the
part vr_pc is responsible for; the OS, the pty or the USB adapter add to it
(``bench/vr_reply_latency.py`` measures the whole round trip from the peer).
Bytes that arrive together in one read share one arrival time (see the
contact model's velocity estimate for what that means).
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from protocol import (
    Announcement,
    AnnouncementFrame,
    CodingAnnounced,
    FingerAngle,
    FingersOffered,
    LinkError,
    PeerBack,
    PeerHello,
    PeerSilent,
    PeerStopped,
    PeriodAnnounced,
    ReportFrame,
)
from shared.app import request_realtime_priority
from shared.endpoint import Endpoint
from shared.latency import percentile
from shared.link import LinkLost

from .contact_model import ContactModel
from .display_state import LinkStatus, Trace
from .exchange_log import ExchangeLog
from .hand_model import HandModel

__all__ = ["LatencySummary", "Responder"]

log = logging.getLogger("vr_pc.responder")


@dataclass(frozen=True, slots=True)
class LatencySummary:
    """Reply latencies (s) over the last ``n`` exchanges (``count`` in all)."""

    n: int
    count: int
    median_s: float | None
    p99_s: float | None
    max_s: float | None

    def as_dict(self) -> dict[str, float | int | None]:
        return {
            "n": self.n,
            "count": self.count,
            "median_s": self.median_s,
            "p99_s": self.p99_s,
            "max_s": self.max_s,
        }


#: Betas before the display law's verdict: the exchange rate is measured by then.
_JUDGE_AFTER_BETAS = 30


class Responder:
    """Answers betas on ``endpoint`` with ``model`` on its own thread.

    Args:
        endpoint: the link, decoding reports (``protocol.decode_report``) with
            ``auto_ack=True``.
        model: the contact model (its ``surface``/``params`` may be replaced
            from another thread at any time), or a :class:`HandModel` for
            several fingers (finger i answers slot i of each report frame).
        trace: where to append (t, beta, F%) for the scrolling trace, or None.
        poll_s: longest wait on the port before checking for :meth:`stop`.
        latency_window: how many recent latencies the summary covers.
        clock: monotonic seconds for arrival times (the model's t).
        realtime_priority: ask for SCHED_FIFO at this priority for the
            responder thread (needs root or CAP_SYS_NICE; refused quietly
            otherwise, see :attr:`scheduling`). None: normal scheduling.
        exchange_log: a :class:`~vr_pc.exchange_log.ExchangeLog` each answered
            exchange is queued to (after its reply), or None.
        finger_traces: one :class:`~vr_pc.display_state.Trace` per finger (finger i's
            beta and F% of each frame, after the reply), for the hand view; None: none.
    """

    def __init__(
        self,
        endpoint: Endpoint,
        model: ContactModel | HandModel,
        *,
        trace: Trace | None = None,
        poll_s: float = 0.05,
        latency_window: int = 4096,
        clock: Callable[[], float] = time.perf_counter,
        realtime_priority: int | None = None,
        exchange_log: ExchangeLog | None = None,
        finger_traces: Sequence[Trace] | None = None,
    ) -> None:
        self.endpoint = endpoint
        self.exchange_log = exchange_log
        self.finger_traces = tuple(finger_traces or ())
        self.realtime_priority = realtime_priority
        #: What scheduling the thread got (set when it starts).
        self.scheduling = "not started"
        self._started = threading.Event()
        self.hand = model if isinstance(model, HandModel) else HandModel.of(model)
        self.trace = trace
        self.poll_s = poll_s
        self._clock = clock
        self._latencies: collections.deque[float] = collections.deque(maxlen=latency_window)
        self._arrivals: collections.deque[float] = collections.deque(maxlen=4096)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.betas = 0
        #: Report frames answered (several fingers; each is also counted in ``betas``
        #: once per finger).
        self.frames = 0
        self.replies = 0
        self.latency_count = 0
        self.latency_max_s = 0.0
        self.peer_stopped = False
        #: vr_pc's watchdog: no valid byte for the connection's ``watchdog_s``.
        self.peer_silent = False
        #: The last finger-count answer's one-line message (accepted or refused), or None.
        self.fingers_message: str | None = None
        self._refused_fingers: str | None = None
        #: This session's finger count was refused: its reports are not answered
        #: (until the next HELLO starts a new session).
        self.refused = False
        #: Reports (betas or frames) left unanswered because the count was refused.
        self.unanswered_refused = 0
        #: Why the link cannot go on (echo, refused coding or finger count), or None.
        self.link_error: str | None = None
        #: The coding haptic_pc's controller announced and vr_pc follows, or None.
        self.coding_locked_to: str | None = None
        #: haptic_pc's controller announced force codes only (either coding works).
        self.peer_force_only = False
        #: The exchange period haptic_pc announced, ms (None: none announced).
        self.peer_period_ms: int | None = None
        #: The local coding's rendering (``shared.render_guard.Rendering``), or, under the
        #: source's codings, the display law's limit cycle once said; None otherwise.
        self.rendering = None
        self._judged: tuple | None = None
        #: Why the link failed (LinkLost message), or None.
        self.lost: str | None = None
        #: Set when the thread has ended (stop, link lost, or an error).
        self.finished = threading.Event()
        self.error: BaseException | None = None

    @property
    def model(self) -> ContactModel:
        """Finger 1's contact model (the only one with one finger)."""
        return self.hand.models[0]

    # -- thread control ------------------------------------------------------------

    def start(self) -> Responder:
        if self._thread is not None:
            raise RuntimeError("responder already started")
        # the stability guard's numerics (scipy) loaded and the surface's local rendering
        # computed beside the responder, so a local coding's first reply does not wait
        threading.Thread(target=self._warm_guard, name="vr_pc-guard", daemon=True).start()
        self._thread = threading.Thread(target=self._run, name="vr_pc-responder", daemon=True)
        self._thread.start()
        self._started.wait(2.0)
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Ask the thread to end and wait for it (at most ``timeout_s``)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _set_scheduling(self) -> None:
        # the calling thread: this one (the serial responder), not the renderer
        self.scheduling = request_realtime_priority(self.realtime_priority)

    def _run(self) -> None:
        self._set_scheduling()
        self._started.set()
        try:
            while not self._stop.is_set():
                self.service(self.poll_s)
        except LinkLost as exc:
            self.lost = str(exc)
            # the CLI reports it (once, with the exit code); here only for -v
            log.debug("responder: link lost: %s", exc)
        except BaseException as exc:  # reported by the CLI, never swallowed
            self.error = exc
            log.exception("responder failed")
        finally:
            self.finished.set()

    # -- the work --------------------------------------------------------------------

    def service(self, timeout_s: float = 0.0) -> int:
        """Read what has arrived (waiting up to ``timeout_s``) and answer it; betas answered.

        The thread calls this in a loop; tests may call it directly instead of
        starting the thread. Raises :class:`~shared.link.LinkLost`.
        """
        events = self.endpoint.poll(timeout_s)
        if not events:
            return 0
        t_arrival = self._clock()
        answered = 0
        for ev in events:
            if isinstance(ev, FingerAngle) and self.hand.fingers != 1:
                if self.hand.follows:  # a following hand facing a one-finger haptic_pc
                    self.hand.resize(1)
                elif not self.refused:  # a fixed hand never takes a lone beta for a finger's
                    self.refused = True
                    log.error(
                        "a one-finger beta reached a display of %d fingers: not answered "
                        "(start haptic-pc with --fingers %d)",
                        self.hand.fingers,
                        self.hand.fingers,
                    )
            if self.refused and isinstance(ev, (FingerAngle, ReportFrame)):
                self.unanswered_refused += 1  # this session was refused: never answered
                continue
            if isinstance(ev, FingerAngle):
                state = self.model.update(ev.beta_deg, t_arrival)
                self.endpoint.write(bytes((state.reply_byte,)))
                done = self._clock()
                if state.announcement is not None:  # after the reply: never delays it
                    self.endpoint.send(state.announcement)
                if state.impedance:  # the local coding's K and B, after the class
                    self.endpoint.write(state.impedance)
                    self._note_rendering()
                elif self.betas >= _JUDGE_AFTER_BETAS:
                    self._judge_display_law(t_arrival)
                if state.notice:
                    log.warning("%s", state.notice)
                answered += 1
                self._record(t_arrival, done - t_arrival)
                if self.exchange_log is not None:
                    self.exchange_log.add(t_arrival, state)
                if self.trace is not None:
                    self.trace.add(t_arrival, state.beta_deg, state.force_percent)
                if self.finger_traces:  # a hand that agreed on one finger
                    self.finger_traces[0].add(t_arrival, state.beta_deg, state.force_percent)
            elif isinstance(ev, ReportFrame):
                self._answer_frame(ev, t_arrival)
                answered += 1
            elif isinstance(ev, Announcement):
                self.model.handle_status(ev.message.code)
            elif isinstance(ev, AnnouncementFrame):
                self.hand.handle_modes(ev.messages)
            else:
                self._on_link_event(ev)
        return answered

    def _answer_frame(self, ev: ReportFrame, t_arrival: float) -> None:
        hand = self.hand
        if hand.fingers != len(ev.betas):  # the agreed count changed under a following hand
            hand.resize(len(ev.betas))
        states = hand.update([b.beta_deg for b in ev.betas], t_arrival)
        conn = self.endpoint.connection
        self.endpoint.write(conn.send_frame([s.command for s in states], ev.seq))
        done = self._clock()
        slots = hand.announcement(states)
        if slots is not None:  # after the reply: never delays it
            self.endpoint.write(conn.send_announcement_frame(slots))
            # the log shows what each slot carried, due for that finger or not
            states = tuple(
                dataclasses.replace(s, announcement=int(a.code))
                for s, a in zip(states, slots, strict=True)
            )
        for s in states:
            if s.notice:
                log.warning("%s", s.notice)
        self._record(t_arrival, done - t_arrival, len(states))
        with self._lock:
            self.frames += 1
        if self.exchange_log is not None:
            self.exchange_log.add_frame(t_arrival, ev.seq, states)
        if self.trace is not None:
            self.trace.add(t_arrival, states[0].beta_deg, states[0].force_percent)
        for tr, s in zip(self.finger_traces, states, strict=False):
            tr.add(t_arrival, s.beta_deg, s.force_percent)

    def _on_fingers(self, ev: FingersOffered) -> None:
        self.fingers_message = ev.message
        if not ev.accepted:
            # a hand never answers the refused session: a reply could only be another
            # finger's; a one-finger display answers every beta, as it always has
            self.refused = self.hand.fingers > 1 and not self.hand.follows
            self.link_error = self._refused_fingers = ev.message
            log.error("finger count refused: %s", ev.message)
            return
        if self.link_error is not None and self.link_error == self._refused_fingers:
            self.link_error = None  # a haptic_pc with the right count came back
        if self.hand.follows and self.hand.resize(ev.offered):
            log.info("the hand now shows %d finger(s), from its object", ev.offered)
        log.info("%s", ev.message)

    def _on_link_event(self, ev: object) -> None:
        if isinstance(ev, FingersOffered):
            self._on_fingers(ev)
        elif isinstance(ev, PeerStopped):
            self.peer_stopped = True
            self.hand.reset()  # the next beta must not be differenced across the pause
            log.info("haptic_pc sent STOP: a clean stop")
        elif isinstance(ev, PeerHello):
            self.peer_stopped = False
            self.refused = False  # a new session: its own offer decides
            log.info("HELLO from haptic_pc: acknowledged")
        elif isinstance(ev, CodingAnnounced):
            self._on_coding(ev)
        elif isinstance(ev, PeriodAnnounced):
            self.peer_period_ms = ev.period_ms
            self.hand.params = self.hand.params.with_exchange_period(ev.period_ms)
            log.info(
                "haptic_pc's exchange period: %d ms (DECAFF-B zone braking term %.1f deg)",
                ev.period_ms,
                self.hand.params.zone_brake_deg,
            )
        elif isinstance(ev, PeerSilent):
            self.peer_silent = True
            if not self.peer_stopped:  # after a deliberate STOP, silence is expected
                log.warning("peer silent: no valid byte from haptic_pc for %.2f s", ev.silent_s)
        elif isinstance(ev, PeerBack):
            self.peer_silent = False
            self.hand.reset()
            log.info("peer back: valid bytes again after %.2f s of silence", ev.silent_s)
        elif isinstance(ev, LinkError):
            self.link_error = ev.reason
            log.error("link error: %s", ev.reason)

    def _note_rendering(self) -> None:
        """The local coding's rendering, said once in the log per surface (HUD and STATS
        read :attr:`rendering`)."""
        r = self.model.rendering
        if r is not None and r != self.rendering:
            self.rendering = r
            (log.warning if r.changed else log.info)("rendering: %s", r.line())

    def _warm_guard(self) -> None:
        from .contact_model import local_rendering

        s, p = self.model.surface, dataclasses.replace(self.model.params, coding="local")
        local_rendering(s.stiffness_n_per_m, s.damping_n_s_per_m, p)

    def _judge_display_law(self, now_s: float) -> None:
        """The source's codings: the display's own law renders a soft surface once an
        exchange. Once per surface, at the measured exchange rate, the exact model's verdict
        (:func:`shared.render_guard.worst_radius`); a loop that limit-cycles is said once in
        the log and STATS (rendered as asked: the source's coding is not replaced)."""
        m = self.model
        if not isinstance(m, ContactModel):  # another display's model (robot-pc's robot)
            return
        s = m.surface
        key = (s.stiffness_n_per_m, s.damping_n_s_per_m, m.params.coding)
        if key == self._judged or m.params.coding == "local":
            return
        hz = self.exchange_hz(now_s)
        if not hz > 0.0:
            return
        self._judged = key
        if m.rigid:
            return
        period = max(1, round(1000.0 / hz)) / 1000.0  # whole ms, as haptic_pc's own period
        # the model's numerics (scipy) run beside the responder: no reply waits for them
        threading.Thread(
            target=self._say_display_law,
            args=(s.stiffness_n_per_m, s.damping_n_s_per_m, period),
            name="vr_pc-display-law",
            daemon=True,
        ).start()

    def _say_display_law(self, k: float, b: float, period: float) -> None:
        from shared.render_guard import RHO_MARGIN, Rendering, worst_radius

        rho = worst_radius(k, b, period)
        if rho < 1.0 - RHO_MARGIN:
            return
        why = (
            f"the display's law at the measured {1.0 / period:.3g} Hz limit-cycles on it "
            f"(model rho {rho:.3f}); rendered as asked (the source's coding is not replaced): "
            "haptic-pc --rendering local renders it at the device's loop"
        )
        self.rendering = Rendering(k, b, k, b, "display", rho, rho, why)
        log.warning("rendering: %s", self.rendering.line())

    def _on_coding(self, ev: CodingAnnounced) -> None:
        p = self.model.params
        if not ev.accepted:
            self.coding_locked_to = None
            self.link_error = (
                f"refused haptic_pc's coding {ev.coding} (vr-pc --coding {p.coding})"
            )
            log.error(
                "haptic_pc's controller needs the %s coding but vr-pc was started with "
                "--coding %s: refused (restart vr-pc without --coding to follow it)",
                ev.coding,
                p.coding,
            )
            return
        self.link_error = None
        self.coding_locked_to = ev.coding
        self.peer_force_only = ev.coding is None
        if ev.coding is None:
            log.info("haptic_pc's controller uses force codes only: either coding works")
        elif ev.coding != p.coding:
            self.hand.params = dataclasses.replace(p, coding=ev.coding)
            log.info("coding %s, as haptic_pc's controller needs", ev.coding.upper())
        else:
            log.info("coding %s agreed with haptic_pc", ev.coding.upper())

    def _record(self, t_arrival: float, latency_s: float, betas: int = 1) -> None:
        with self._lock:
            self.betas += betas
            self.replies += 1
            self.peer_stopped = False
            self._latencies.append(latency_s)
            self._arrivals.append(t_arrival)
            self.latency_count += 1
            if latency_s > self.latency_max_s:
                self.latency_max_s = latency_s

    # -- what the renderer and the CLI read -------------------------------------------

    def latency(self) -> LatencySummary:
        """Median, p99 and max of the recent reply latencies (sorts: call a few times a second)."""
        with self._lock:
            values = sorted(self._latencies)
            count, mx = self.latency_count, self.latency_max_s
        if not values:
            return LatencySummary(0, count, None, None, None)
        return LatencySummary(
            len(values), count, percentile(values, 50), percentile(values, 99), mx
        )

    def latencies_s(self) -> list[float]:
        """The recent latencies themselves, oldest first."""
        with self._lock:
            return list(self._latencies)

    def exchange_hz(self, now_s: float | None = None, window_s: float = 1.0) -> float:
        """Betas per second over the last ``window_s`` (0 if fewer than two)."""
        now = self._clock() if now_s is None else now_s
        with self._lock:
            recent = [t for t in self._arrivals if t >= now - window_s]
        if len(recent) < 2:
            return 0.0
        span = recent[-1] - recent[0]
        return (len(recent) - 1) / span if span > 0 else 0.0

    def status(self, latency: LatencySummary | None = None) -> LinkStatus:
        """A snapshot for the readout (``latency`` from a recent :meth:`latency` call)."""
        ep = self.endpoint
        lat = latency if latency is not None else LatencySummary(0, 0, None, None, None)
        return LinkStatus(
            port=ep.link.name,
            handshaken=ep.stats.hellos_received > 0,
            peer_stopped=self.peer_stopped,
            lost=self.lost,
            seconds_since_byte=ep.link.counters.seconds_since_receive(),
            betas=self.betas,
            invalid=ep.stats.invalid,
            exchange_hz=self.exchange_hz(),
            latency_median_s=lat.median_s,
            latency_p99_s=lat.p99_s,
            haptic_mode=self.model.haptic_mode,
            peer_silent=self.peer_silent,
            link_error=self.link_error,
            peer_force_only=self.peer_force_only,
            peer_period_ms=self.peer_period_ms,
        )
