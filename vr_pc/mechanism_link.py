"""The serial side of ``vr-pc --mechanism``: a thread that answers every report frame at once.

Rules of this module: the thread is the only user of the link (as
:mod:`vr_pc.responder`'s): it waits on the port, and for each report frame
it runs the :class:`~vr_pc.mechanism_responder.MechanismResponder` and
writes the reply frame (same sequence number) before anything else. The
renderer reads :meth:`MechanismLink.status` (a snapshot under a lock).

The link's state is the endpoint's :class:`protocol.DisplayConnection`
built with ``mechanism=M``: it answers ``HELLO``, the coding and the
mechanism offer, and turns the bytes into events. This module acts on them:

* the offer's answer (:class:`protocol.FingersOffered`): accepted, logged
  once; refused (haptic_pc drives fingers, one finger, or another
  mechanism), its one line logged as an error and shown in the readout, and
  nothing of that session is answered (counted in ``unanswered_refused``)
  until a new ``HELLO`` starts another one, as the hand display does;
* haptic_pc's coding announcement sets the responder's coding: DECAFF-A or
  DECAFF-B as announced, ``traditional`` when its controller uses force
  codes only (it announces "either"); the exchange period, when announced,
  is the traditional law's differencing interval;
* ``STOP``, the connection's watchdog (no valid byte for ``watchdog_s``,
  "peer silent") and a new ``HELLO`` reset the responder, so no depth rate
  is differenced across a pause. Replies that arrive late at haptic_pc (a
  display frozen and resumed answers its backlog) are discarded there: the
  haptic connection pairs each reply by sequence number and drops those
  older than its watchdog.

Reply latency is measured from the read that returned the frame's last byte
to the return of the reply's write.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable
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

from .mechanism_log import MechanismLog
from .mechanism_responder import MechanismReply, MechanismResponder

__all__ = ["MechanismLink", "MechanismStatus"]

log = logging.getLogger("vr_pc.mechanism")


@dataclass(frozen=True, slots=True)
class MechanismStatus:
    """A snapshot for the readout."""

    port: str
    handshaken: bool
    accepted: bool
    peer_stopped: bool
    peer_silent: bool
    lost: str | None
    link_error: str | None
    frames: int
    invalid: int
    exchange_hz: float
    latency_median_s: float | None
    coding: str
    last: MechanismReply | None

    def state(self) -> str:
        """The link in a few words: what the HUD shows."""
        if self.lost is not None:
            return f"LOST: {self.lost}"
        if self.link_error is not None:
            return f"REFUSED: {self.link_error}"
        if not self.handshaken:
            return f"waiting for haptic_pc on {self.port}"
        if self.peer_stopped:
            return "haptic_pc stopped"
        if self.peer_silent:
            return "peer silent"
        if not self.accepted:
            return "handshake: waiting for the mechanism offer"
        return "exchanging"


class MechanismLink:
    """Answers report frames on ``endpoint`` with ``responder`` on its own thread.

    Args:
        endpoint: the link with a :class:`protocol.DisplayConnection` of the mechanism.
        responder: the pure responder (its coding follows haptic_pc's announcement
            unless ``follow_coding`` is False).
        exchange_log: a :class:`~vr_pc.mechanism_log.MechanismLog` each answered
            exchange is queued to (after its reply), or None.
        poll_s: longest wait on the port before checking for :meth:`stop`.
        clock: monotonic seconds (arrival times).
        realtime_priority: SCHED_FIFO priority for the thread, or None.
    """

    def __init__(
        self,
        endpoint: Endpoint,
        responder: MechanismResponder,
        *,
        exchange_log: MechanismLog | None = None,
        poll_s: float = 0.05,
        clock: Callable[[], float] = time.perf_counter,
        realtime_priority: int | None = None,
    ) -> None:
        self.endpoint = endpoint
        self.responder = responder
        self.exchange_log = exchange_log
        self.poll_s = poll_s
        self._clock = clock
        self.realtime_priority = realtime_priority
        self.scheduling = "not started"
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._started = threading.Event()
        self._thread: threading.Thread | None = None
        self.finished = threading.Event()
        self._latencies: collections.deque[float] = collections.deque(maxlen=4096)
        self._arrivals: collections.deque[float] = collections.deque(maxlen=256)
        self.frames = 0
        self.latency_count = 0
        self.latency_max_s = 0.0
        #: Reports (frames or lone betas) of a refused session, never answered.
        self.unanswered_refused = 0
        #: haptic_pc's MODE_* announcements received (noted, not acted on).
        self.announcements = 0
        self.accepted = False
        self.refused = False
        self.peer_stopped = False
        self.peer_silent = False
        self.link_error: str | None = None
        self.lost: str | None = None
        self.error: BaseException | None = None
        self.last: MechanismReply | None = None

    # -- thread control -----------------------------------------------------------------

    def start(self) -> MechanismLink:
        if self._thread is not None:
            raise RuntimeError("the mechanism link is already started")
        self._thread = threading.Thread(target=self._run, name="vr_pc-mechanism", daemon=True)
        self._thread.start()
        self._started.wait(2.0)
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    def _run(self) -> None:
        self.scheduling = request_realtime_priority(self.realtime_priority)
        self._started.set()
        try:
            while not self._stop.is_set():
                self.service(self.poll_s)
        except LinkLost as exc:
            self.lost = str(exc)
            log.debug("link lost: %s", exc)
        except BaseException as exc:  # reported by the CLI, never swallowed
            self.error = exc
            log.exception("the mechanism responder failed")
        finally:
            self.finished.set()

    # -- the work ----------------------------------------------------------------------

    def service(self, timeout_s: float = 0.0) -> int:
        """Read what arrived (waiting up to ``timeout_s``) and answer it; frames answered."""
        events = self.endpoint.poll(timeout_s)
        if not events:
            return 0
        t_arrival = self._clock()
        answered = 0
        for ev in events:
            if isinstance(ev, ReportFrame):
                if self.refused or not self.accepted:
                    self.unanswered_refused += 1
                    continue
                self._answer(ev, t_arrival)
                answered += 1
            elif isinstance(ev, FingerAngle):
                # a one-finger haptic_pc: its hello was refused (no offer), never answered
                self.unanswered_refused += 1
            elif isinstance(ev, Announcement | AnnouncementFrame):
                self.announcements += 1
            else:
                self._on_link_event(ev)
        return answered

    def _answer(self, ev: ReportFrame, t_arrival: float) -> None:
        reply = self.responder.reply(ev.betas, t_arrival)
        self.endpoint.write(self.endpoint.connection.send_frame(reply.commands, ev.seq))
        done = self._clock()
        with self._lock:
            self.frames += 1
            self.last = reply
            self.peer_stopped = False
            latency = done - t_arrival
            self._latencies.append(latency)
            self._arrivals.append(t_arrival)
            self.latency_count += 1
            self.latency_max_s = max(self.latency_max_s, latency)
        if self.exchange_log is not None:
            self.exchange_log.add(t_arrival, ev.seq, reply)

    def _on_link_event(self, ev: object) -> None:
        r = self.responder
        if isinstance(ev, FingersOffered):
            if ev.accepted:
                self.accepted, self.refused, self.link_error = True, False, None
                log.info("%s", ev.message)
            else:
                self.accepted, self.refused = False, True
                self.link_error = ev.message
                log.error("%s", ev.message)
        elif isinstance(ev, PeerHello):
            # a new session: its own offer decides
            self.accepted = self.refused = self.peer_stopped = False
            r.reset()
            log.info("HELLO from haptic_pc: acknowledged")
        elif isinstance(ev, CodingAnnounced):
            if not ev.accepted:
                self.link_error = (
                    f"refused haptic_pc's coding {ev.coding} (vr-pc --coding {r.coding})"
                )
                log.error(
                    "haptic_pc's controller needs the %s coding but vr-pc was started with "
                    "--coding %s: refused (restart vr-pc without --coding to follow it)",
                    ev.coding,
                    r.coding,
                )
                return
            r.coding = "traditional" if ev.coding is None else ev.coding
            log.info("coding %s, as haptic_pc's controller needs", r.coding)
        elif isinstance(ev, PeriodAnnounced):
            r.period_s = ev.period_ms / 1000.0
            log.info("haptic_pc's exchange period: %d ms", ev.period_ms)
        elif isinstance(ev, PeerStopped):
            self.peer_stopped = True
            r.reset()
            log.info("haptic_pc sent STOP")
        elif isinstance(ev, PeerSilent):
            self.peer_silent = True
            r.reset()
            log.warning("peer silent: no valid byte from haptic_pc for %.2f s", ev.silent_s)
        elif isinstance(ev, PeerBack):
            self.peer_silent = False
            r.reset()
            log.info("peer back: valid bytes again after %.2f s of silence", ev.silent_s)
        elif isinstance(ev, LinkError):
            self.link_error = ev.reason
            log.error("link error: %s", ev.reason)

    # -- what the renderer and the CLI read ------------------------------------------------

    def latency_summary(self) -> dict[str, float | int | None]:
        with self._lock:
            values = sorted(self._latencies)
            count, mx = self.latency_count, self.latency_max_s
        if not values:
            return {"n": 0, "count": count, "median_s": None, "p99_s": None, "max_s": None}
        return {
            "n": len(values),
            "count": count,
            "median_s": percentile(values, 50),
            "p99_s": percentile(values, 99),
            "max_s": mx,
        }

    def exchange_hz(self, window_s: float = 1.0) -> float:
        now = self._clock()
        with self._lock:
            recent = [t for t in self._arrivals if t >= now - window_s]
        if len(recent) < 2:
            return 0.0
        span = recent[-1] - recent[0]
        return (len(recent) - 1) / span if span > 0 else 0.0

    def status(self) -> MechanismStatus:
        ep = self.endpoint
        with self._lock:
            last, frames = self.last, self.frames
            median = percentile(sorted(self._latencies), 50) if self._latencies else None
        return MechanismStatus(
            port=ep.link.name,
            handshaken=ep.stats.hellos_received > 0,
            accepted=self.accepted,
            peer_stopped=self.peer_stopped,
            peer_silent=self.peer_silent,
            lost=self.lost,
            link_error=self.link_error,
            frames=frames,
            invalid=ep.stats.invalid,
            exchange_hz=self.exchange_hz(),
            latency_median_s=median,
            coding=self.responder.coding,
            last=last,
        )
