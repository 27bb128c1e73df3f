"""A hand in lockstep: N fingers, N haptic cores, one framed link, N contact models.

Rules of this module: the same simulated time as :mod:`lockstep.runner` (cycle
``k`` at ``k / rate``; no port, no thread, no sleep) for N = 1..5 fingers, each
finger a full single-finger stack built by :func:`lockstep.build_lockstep` (its
own :class:`~haptic_pc.core.HapticCore`, controller, safety layer, PWM and
device, and its own :class:`~vr_pc.contact_model.ContactModel`), joined by one
link:

* **one** :class:`protocol.HapticConnection` with N fingers offered and **one**
  :class:`protocol.DisplayConnection`, handshaken in-process before the first
  cycle (``HELLO``, coding, ``OFFER_FINGERS_N`` -> ``HELLO_ACK``,
  ``CODING_ACCEPTED``, ``FINGERS_ACCEPTED``); N = 1 makes no offer and sends
  single bytes, exactly as :func:`lockstep.run_lockstep` against
  :class:`~vr_pc.display_peer.DisplayPeer`;
* on an exchange cycle every core's beta goes out in one report frame
  (:meth:`~protocol.HapticConnection.send_frame`); the display answers each
  finger from its own model in one reply frame, paired by the connection with
  the report frame it answers; each finger's core gets its own
  :class:`~protocol.Reply` (its command and the beta it answers). A mode
  change of any finger sends an announcement frame of every finger's mode after
  the report frame; a surface-class announcement of any finger, one of every
  finger's class after the reply frame.

The wire (:class:`HandWire`): an 8N1 byte takes ``10 / baud`` s and a frame
``frame_bytes(N)`` bytes. The display reads a report frame when its last byte
has arrived, ``frame_s`` after it was sent; byte ``j`` of what it sends back
arrives ``(j + 1)`` byte times after that, so a reply frame is complete
``round_trip_s = 2 * frame_s`` after its report (N = 1: 2.08 ms at 9600 baud,
:data:`lockstep.DEFAULT_DELAY_S`). Replies are handed to the haptic connection
byte by byte as they arrive, so a frame spanning several cycles is assembled
across them. The exchange period is a whole number of loop cycles, no shorter
than the round trip (the paced rate): ``every = ceil(rate_hz * round_trip_s)``
(:func:`paced_exchange_every`), or that of a slower requested rate.

No cross-talk: nothing one finger does reaches another finger's core or model;
the fingers share only the exchange period and the wire delay. So finger i of
an N-finger hand runs exactly as a lone finger with that period and
``delay_s = round_trip_s`` (a test pins this, trace for trace): what a finger
costs the others is the rate it takes from them, and nothing else.

A finger whose reading is invalid this cycle (its core reports a ``KEEPALIVE``
instead of a beta) keeps its slot with the last beta it sent (0 before any),
and the reply in that slot is not handed to it: its core goes safe on its own
(its safety layer sees the invalid finger), the others run on.

Not modelled here: peer stalls (:func:`lockstep.run_lockstep` has them for
one finger) and the announcement frames' own wire time in the exchange budget
(they are sent on changes only; the ceiling counts exchange frames, as
:func:`protocol.exchange_ceiling_hz`).
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from haptic_pc.calibration import Calibration
from haptic_pc.controllers import Controller, make_controller
from haptic_pc.core import CycleResult
from haptic_pc.pwm import Modulator
from haptic_pc.safety import SafetyConfig
from protocol import (
    Announcement,
    AnnouncementFrame,
    CodingAnnounced,
    DisplayConnection,
    FrameReply,
    HapticConnection,
    PeerBack,
    PeerStopped,
    Reply,
    ReportFrame,
    Status,
    StatusCode,
    exchange_ceiling_hz,
    frame_bytes,
)
from shared.device import Device, EndOfInput
from shared.spec import LINK
from vr_pc.contact_model import ContactModel, ContactParams, Surface
from vr_pc.display_peer import DisplayPeer

from .builder import LockstepRig, build_lockstep
from .runner import LockstepResult, TraceRecorder

__all__ = [
    "HandDisplay",
    "HandResult",
    "HandRig",
    "HandWire",
    "build_hand",
    "hand_wire",
    "paced_exchange_every",
]

_MODE_CODE = {
    "free": StatusCode.MODE_FREE,
    "hold": StatusCode.MODE_HOLD,
    "force": StatusCode.MODE_FORCE,
    "safe": StatusCode.MODE_SAFE,
}
_EPS = 1e-12


@dataclass(frozen=True, slots=True)
class HandWire:
    """The wire's timing for ``fingers`` fingers at ``baud`` (8N1, 10 bits a byte).

    Attributes:
        fingers: N, 1..5.
        baud: line rate, bits/s.
        byte_s: one byte's wire time, s.
        frame_bytes: bytes of one report (or reply) frame: 1 for N = 1, N + 2 above.
        frame_s: one frame's wire time, s.
        round_trip_s: a report frame out and its reply frame back, s.
        ceiling_hz: ``protocol.exchange_ceiling_hz(N, baud)`` = 1 / round_trip_s.
    """

    fingers: int
    baud: float
    byte_s: float
    frame_bytes: int
    frame_s: float
    round_trip_s: float
    ceiling_hz: float


def hand_wire(fingers: int, baud: float) -> HandWire:
    """The :class:`HandWire` of ``fingers`` (1..5) at ``baud`` (finite, > 0)."""
    ceiling = exchange_ceiling_hz(fingers, baud)  # validates both
    nbytes = frame_bytes(fingers)
    byte_s = LINK.bits_per_byte / float(baud)  # 8N1: 10 bits, as exchange_ceiling_hz
    return HandWire(
        fingers, float(baud), byte_s, nbytes, nbytes * byte_s, 2 * nbytes * byte_s, ceiling
    )


def paced_exchange_every(
    rate_hz: float, wire: HandWire, exchange_hz: float | None = None
) -> int:
    """Loop cycles between exchanges: the paced rate, or a slower requested one.

    The paced rate is the fastest whole number of cycles no shorter than the
    round trip, ``ceil(rate_hz * round_trip_s)``; ``exchange_hz`` (Hz) asks for
    ``round(rate_hz / exchange_hz)`` cycles instead, and must not exceed the
    wire's ceiling (ValueError naming it).
    """
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise ValueError(f"rate_hz must be a finite number > 0, got {rate_hz!r}")
    paced = max(1, math.ceil(rate_hz * wire.round_trip_s - 1e-9))
    if exchange_hz is None:
        return paced
    if not (exchange_hz > 0 and math.isfinite(exchange_hz)):
        raise ValueError(f"exchange_hz must be a finite number > 0, got {exchange_hz!r}")
    if exchange_hz > wire.ceiling_hz * (1 + 1e-9):
        raise ValueError(
            f"exchange_hz {exchange_hz:g} exceeds the wire's ceiling for {wire.fingers} "
            f"finger(s) at {wire.baud:g} baud ({wire.ceiling_hz:.1f} Hz)"
        )
    return max(paced, round(rate_hz / exchange_hz))


class HandDisplay:
    """vr_pc's side of an N-finger lockstep link (N >= 2): one connection, N models.

    ``display(data, t_s) -> bytes``: the bytes that arrived at ``t_s`` in, the
    bytes to send back out (the connection's own first, then reply and
    announcement frames). Each finger's beta is answered by its own model only.
    """

    def __init__(self, models: Sequence[ContactModel], *, watchdog_s: float = 0.5) -> None:
        self.models = tuple(models)
        self.connection = DisplayConnection(
            coding=self.models[0].params.coding, watchdog_s=watchdog_s, fingers=len(self.models)
        )

    @property
    def invalid_bytes(self) -> int:
        return self.connection.stats.invalid

    def __call__(self, data: bytes, t_s: float) -> bytes:
        conn = self.connection
        out = bytearray()
        for ev in conn.receive_data(data, t_s):
            if isinstance(ev, ReportFrame):
                pairs = zip(self.models, ev.betas, strict=True)
                states = [m.update(b.beta_deg, t_s) for m, b in pairs]
                out += conn.send_frame([s.command for s in states], ev.seq)
                if any(s.announcement is not None for s in states):
                    classes = [
                        Status(StatusCode.SURFACE_RIGID if s.rigid else StatusCode.SURFACE_SOFT)
                        for s in states
                    ]
                    out += conn.send_announcement_frame(classes, t_s)
            elif isinstance(ev, AnnouncementFrame):
                for m, msg in zip(self.models, ev.messages, strict=True):
                    m.handle_status(msg.code)  # haptic_pc's MODE_* per finger
            elif isinstance(ev, (PeerStopped, PeerBack)):
                for m in self.models:
                    m.reset()
            elif isinstance(ev, CodingAnnounced) and ev.accepted and ev.coding is not None:
                for m in self.models:
                    m.params = dataclasses.replace(m.params, coding=ev.coding)
        return bytes(conn.data_to_send()) + bytes(out)


@dataclass
class HandResult:
    """An N-finger lockstep run: one :class:`~lockstep.runner.LockstepResult` per finger.

    Attributes:
        fingers: finger i's trace (``fingers[i]``), as a lone run's.
        wire: the link's timing.
        exchange_every: loop cycles between exchanges.
        exchange_hz: the exchange rate run, Hz (``rate_hz / exchange_every``).
        frames_sent, replies, frames_lost, invalid_bytes, unpaired_replies,
        stale_replies: the haptic connection's counts (``frames_sent``: report
            and announcement frames; N = 1: the betas sent, single bytes).
        finger_replies: replies handed to each finger's core (a finger's slot
            that held an old beta gets none).
    """

    fingers: tuple[LockstepResult, ...]
    wire: HandWire
    exchange_every: int
    exchange_hz: float
    frames_sent: int
    replies: int
    frames_lost: int
    invalid_bytes: int
    unpaired_replies: int
    stale_replies: int
    finger_replies: tuple[int, ...] = ()


@dataclass
class HandRig:
    """N single-finger rigs (core, device, controller, model) on one link.

    ``rigs[i]`` is finger i's :class:`~lockstep.builder.LockstepRig`; its
    ``display`` (a one-finger :class:`DisplayPeer`) answers only when N = 1.
    """

    rigs: tuple[LockstepRig, ...]
    wire: HandWire
    rate_hz: float

    @property
    def n(self) -> int:
        return len(self.rigs)

    @property
    def exchange_every(self) -> int:
        return self.rigs[0].core.config.exchange_every

    def run(
        self,
        seconds: float,
        *,
        probe: Callable[[Device], dict[str, float]] | None = None,
    ) -> HandResult:
        """Run the hand for ``seconds`` of simulated time; ``probe(device)`` per finger."""
        return _HandLoop(self).run(seconds, probe)


def build_hand(
    controller: str | Controller | Callable[[], Controller],
    surfaces: Sequence[Surface],
    devices: Sequence[Device],
    *,
    baud: float = 9600,
    exchange_hz: float | None = None,
    rate_hz: float = 1000.0,
    calibration: Calibration | None = None,
    safety: SafetyConfig | None = None,
    pwm: Callable[[], Modulator] | None = None,
    contact_params: ContactParams | None = None,
) -> HandRig:
    """N fingers (one surface and one device each, N = 1..5) on one link at ``baud``.

    Args:
        controller: a name, or a zero-argument factory (each finger gets its own
            controller; one instance cannot serve two fingers).
        surfaces, devices: finger i's virtual surface and device.
        baud: the line rate, bits/s (paced: 10 bits a byte).
        exchange_hz: None for the paced rate, or a slower rate (Hz).
        rate_hz: every core's loop rate, Hz.
        pwm: a zero-argument factory of each finger's modulator (default: the core's).
        calibration, safety, contact_params: as :func:`lockstep.build_lockstep`,
            the same for every finger.
    """
    surfaces, devices = tuple(surfaces), tuple(devices)
    if len(surfaces) != len(devices):
        raise ValueError(
            f"one surface per device: {len(surfaces)} surfaces, {len(devices)} devices"
        )
    wire = hand_wire(len(devices), baud)
    every = paced_exchange_every(rate_hz, wire, exchange_hz)
    if isinstance(controller, Controller):
        raise ValueError("controller: give a name or a factory (one controller per finger)")
    rigs = []
    for surface, dev in zip(surfaces, devices, strict=True):
        ctl = make_controller(controller) if isinstance(controller, str) else controller()
        rigs.append(
            build_lockstep(
                ctl,
                surface,
                dev,
                exchange_hz=rate_hz / every,
                rate_hz=rate_hz,
                calibration=calibration,
                safety=safety,
                pwm=pwm() if pwm is not None else None,
                contact_params=contact_params,
            )
        )
    assert all(r.core.config.exchange_every == every for r in rigs)
    return HandRig(tuple(rigs), wire, float(rate_hz))


class _HandLoop:
    """One run of a :class:`HandRig` (the state of the link during it)."""

    def __init__(self, rig: HandRig) -> None:
        self.rig = rig
        self.n = rig.n
        self.wire = rig.wire
        core0 = rig.rigs[0].core
        self.conn = HapticConnection(
            coding=core0.controller.needs_coding,
            watchdog_s=core0.config.safety.watchdog_s,
            fingers=self.n,
        )
        #: bytes on their way back: (arrival time, byte), in order
        self.pending: collections.deque[tuple[float, int]] = collections.deque()
        self.last_beta = [0] * self.n
        self.finger_replies = [0] * self.n
        #: frame sequence number -> which fingers' slots held an old beta
        self.stale: dict[int, tuple[bool, ...]] = {}
        if self.n == 1:
            self.display: Callable[[bytes, float], bytes] = self._one_finger_display
        else:
            hand = HandDisplay([r.model for r in rig.rigs])
            # the handshake the lockstep assumes done before the first cycle
            self.conn.receive_data(hand(self.conn.hello(0.0), 0.0), 0.0)
            if self.conn.fingers != self.n:
                raise RuntimeError(f"the hand's handshake agreed {self.conn.fingers} fingers")
            self.display = hand

    def _one_finger_display(self, data: bytes, t_s: float) -> bytes:
        peer: DisplayPeer = self.rig.rigs[0].display
        out = bytearray()
        for b in data:
            out += bytes(peer(b, t_s))
        return bytes(out)

    def _to_display(self, data: bytes, seen: float) -> None:
        """``data`` read by the display at ``seen`` (s); its answer queued byte by byte."""
        back = self.display(data, seen)
        for j, b in enumerate(back):
            self.pending.append((seen + (j + 1) * self.wire.byte_s, b))

    def _events(self, t: float) -> tuple[list[list], bool]:
        """Due bytes into the connection; each finger's events, and whether a valid byte came."""
        due = bytearray()
        pending = self.pending
        while pending and pending[0][0] <= t + _EPS:
            due.append(pending.popleft()[1])
        conn = self.conn
        per: list[list] = [[] for _ in range(self.n)]
        valid_before = conn.stats.valid
        events = conn.receive_data(bytes(due), t) if (due or conn.buffered) else []
        for ev in events:
            if isinstance(ev, Reply):
                self.finger_replies[0] += 1
            if isinstance(ev, FrameReply):
                stale = self.stale.get(ev.seq, ())
                for i, (cmd, beta) in enumerate(zip(ev.commands, ev.betas_deg, strict=True)):
                    if not (stale and stale[i]):
                        per[i].append(Reply(cmd, beta, ev.sent_s))
                        self.finger_replies[i] += 1
            elif isinstance(ev, AnnouncementFrame):
                for i, msg in enumerate(ev.messages):
                    per[i].append(Announcement(msg))
            else:
                for p in per:
                    p.append(ev)
        return per, conn.stats.valid != valid_before

    def _send(self, results: list[CycleResult], t: float) -> None:
        conn = self.conn
        if self.n == 1:
            res = results[0]
            if res.report_byte is None:
                return
            conn.send_byte(res.report_byte, t)
            self._to_display(bytes((res.report_byte,)), t + self.wire.frame_s)
            if res.mode_report is not None:
                self._to_display(bytes((res.mode_report,)), t + self.wire.frame_s)
            return
        if all(r.report_byte is None for r in results):
            return
        betas = []
        for i, r in enumerate(results):
            b = r.report_byte
            if b is not None and 0 <= b <= 180:
                self.last_beta[i] = b
            betas.append(self.last_beta[i])
        frame = conn.send_frame(betas, t)
        # a finger without a fresh beta must not act on the reply to its old slot
        self.stale[conn.outstanding_frames[-1][0]] = tuple(
            r.report_byte is None or not 0 <= r.report_byte <= 180 for r in results
        )
        out = frame
        if any(r.mode_report is not None for r in results):
            modes = [Status(_MODE_CODE[r.mode.value]) for r in results]
            out += conn.send_announcement_frame(modes, t)
        # the display reads the report frame once its last byte is in; an
        # announcement frame right behind it is read with it (as one finger's mode byte)
        self._to_display(out, t + self.wire.frame_s)

    def run(self, seconds: float, probe) -> HandResult:
        rig = self.rig
        rate = rig.rate_hz
        if not (seconds >= 0 and math.isfinite(seconds)):
            raise ValueError(f"seconds must be a finite number >= 0, got {seconds!r}")
        total = int(round(seconds * rate))
        dt = 1.0 / rate
        traces = [TraceRecorder(total) for _ in range(self.n)]
        ended = ""
        for k in range(total):
            t = k * dt
            try:
                readings = [r.device.read(t) for r in rig.rigs]
            except EndOfInput as exc:
                ended = str(exc) or "device input ended"
                break
            per, heard = self._events(t)
            results = []
            for i, r in enumerate(rig.rigs):
                res = r.core.cycle(readings[i], per[i], heard=heard)
                r.device.write(res.command)
                traces[i].record(t, res, probe(r.device) if probe is not None else None)
                results.append(res)
            self._send(results, t)
            if any(res.peer_stopped for res in results):
                ended = "peer sent STOP"
                break
        st = self.conn.stats
        invalid = st.invalid
        return HandResult(
            fingers=tuple(tr.result(invalid_bytes=invalid, ended_early=ended) for tr in traces),
            wire=self.wire,
            exchange_every=rig.exchange_every,
            exchange_hz=rate / rig.exchange_every,
            frames_sent=st.frames_sent if self.n > 1 else st.reports_sent,
            replies=st.replies,
            frames_lost=st.frames_lost if self.n > 1 else 0,
            invalid_bytes=invalid,
            unpaired_replies=st.unpaired_replies,
            stale_replies=st.stale_replies,
            finger_replies=tuple(self.finger_replies),
        )
