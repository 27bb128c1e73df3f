"""The link's whole state, one object per side: bytes in, events out; messages in, bytes out.

Rules of this module: everything that changes the link's state lives here,
and nothing here reads a port or a clock. Time comes in as an argument
(``now_s``, any monotonic seconds the caller uses consistently); bytes to
write come back as return values (and, for automatic answers such as
``HELLO_ACK``, from :meth:`DisplayConnection.data_to_send`). The byte roles
(which codes are exchanges, announcements or link control) come from
:data:`protocol._table.STATUS_ROLE`, so a new code slots in by a table entry.

What it guarantees, however the bytes are grouped into calls:

* every byte is handled in order by the same per-byte rule, so the events
  and counters are the same whether the bytes arrive in one call, one at a
  time or split anywhere (:meth:`receive_data` may leave bytes beyond
  ``max_bytes_per_call`` for the next call; nothing is dropped unless
  ``max_backlog_bytes`` is set, below);
* every byte invalid in its direction is counted (by value) and ignored; on
  haptic_pc's side, once one finger is agreed and the session is open, the
  invalid bytes of each call are taken out as the call arrives (one C-speed
  ``bytes.translate``, never decoded byte by byte), so noise never waits in
  the backlog in front of a valid reply;
* ``max_backlog_bytes`` (None: no bound) bounds the backlog by age: the
  caller sets it to what the wire carries in the longest a reply may wait
  (haptic_pc: the watchdog). Bytes beyond it are older than any reply that
  could still be fresh; the oldest are dropped as an *overrun* (counted in
  ``overrun_bytes``), the newest kept. A STOP among them is still honoured,
  and each exchange byte among them takes its report's FIFO slot with it, so
  the pairing of the replies that follow is kept;
* ``STOP`` is honoured wherever it falls (the first of a run gives one
  :class:`PeerStopped`; repeats are only counted);
* haptic_pc's side pairs each reply with the report it answers, first-in
  first-out; a reply to a report sent more than ``watchdog_s`` before it
  arrived, or before a silence longer than ``watchdog_s`` ended, is
  discarded and counted (``stale_replies``); a reply with no report
  outstanding is discarded and counted (``unpaired_replies``);
* a ``HELLO`` from vr_pc mid-session is not a new session by itself: haptic_pc
  answers it (``HELLO_ACK`` and the coding) and resets nothing until vr_pc's
  ``CODING_ACCEPTED`` completes the handshake within ``coding_window_s``
  (then :class:`PeerHello`); a HELLO with no such answer is a
  :class:`StrayHello`, counted in ``stray_hellos``. vr_pc answers a coding only
  after a HELLO it received or the HELLO_ACK to a HELLO it sent, never after a
  HELLO_ACK nobody asked for, so a stray HELLO on haptic_pc's line is never
  confirmed by an open display;
* a link that echoes our own bytes (``loop://``, a loopback plug) is an
  error state, not a handshake;
* several fingers (see :mod:`protocol._frames`): haptic_pc offers N >= 2
  fingers right after its coding announcement, vr_pc accepts
  (``FINGERS_ACCEPTED``) or refuses naming its own count
  (``FINGERS_REFUSED_k``); a haptic_pc whose offer is never answered (an
  older display) uses one finger. With N agreed, every exchange and
  announcement travels in frames, assembled by
  :data:`protocol._frames.FRAME_TRANSITIONS`; a reply frame is paired with the
  outstanding report frame of the same sequence number (older ones are
  dropped as unanswered), so one lost reply frame never shifts the pairing.
  One finger sends no offer and no frame: today's exchange, byte for byte.
* a mechanism (see :mod:`protocol._joints`): haptic_pc offers it
  (``OFFER_MECHANISM_*``) in place of a finger count; vr_pc showing the same
  mechanism accepts (``MECHANISM_ACCEPTED``) and both frame 2 J slots; any
  other display refuses (``MECHANISM_REFUSED``), and so does a mechanism
  display offered fingers or nothing. An unanswered mechanism offer is an
  error: a mechanism has no one-finger fallback.

States (the transitions are the table :data:`TRANSITIONS`)::

    haptic_pc:  IDLE --send HELLO--> HANDSHAKING --HELLO_ACK--> OPEN
                (a HELLO once OPEN is answered with HELLO_ACK: a restarted peer)
    vr_pc:      IDLE --HELLO--> OPEN; or, started while haptic_pc runs: a beta in
                IDLE sends HELLO (a new session), haptic_pc's HELLO_ACK --> OPEN
    both:       any --STOP--> STOPPED --HELLO(_ACK) or an exchange--> OPEN
                any --echo / coding refused--> ERROR (final)
"""

from __future__ import annotations

import collections
import enum
from dataclasses import dataclass, field

from ._codec import decode_command, decode_report, encode_command, encode_report
from ._events import (
    Announcement,
    AnnouncementFrame,
    CodingAnnounced,
    CodingAnswer,
    Event,
    FingersAgreed,
    FingersOffered,
    FingersRefused,
    FrameReply,
    HandshakeDone,
    LinkError,
    MechanismRefused,
    PeerBack,
    PeerHello,
    PeerSilent,
    PeerStopped,
    PeriodAnnounced,
    Reply,
    ReportFrame,
    StrayHello,
)
from ._frames import FrameAssembler, FrameDone, FramePhase, check_fingers, encode_frame
from ._joints import mechanism_slots
from ._messages import FingerAngle, Force, Invalid, PreContact, Status
from ._table import (
    CODING_CODES,
    CODING_NAMES,
    FRAME_SEQUENCE,
    MAX_SLOTS,
    MECHANISM_CODES,
    OFFER_CODES,
    OFFER_FINGERS,
    OFFER_MECHANISMS,
    PERIOD_HIGH,
    PERIOD_LOW,
    REFUSED_CODES,
    REFUSED_FINGERS,
    STATUS_DIRECTIONS,
    STATUS_ROLE,
    Direction,
    Role,
    StatusCode,
    period_codes,
)

_OFFER_BYTES = frozenset(int(code) for code in (*OFFER_FINGERS, *OFFER_MECHANISMS))
_MECHANISM_ANSWERS = (StatusCode.MECHANISM_ACCEPTED, StatusCode.MECHANISM_REFUSED)
_PERIOD_HIGH_OF = {int(code): h for h, code in enumerate(PERIOD_HIGH)}
_PERIOD_LOW_OF = {int(code): low for low, code in enumerate(PERIOD_LOW)}
#: Bytes that keep the handshake's announcement window open on vr_pc's side.
_HANDSHAKE_TAIL = _OFFER_BYTES | set(_PERIOD_HIGH_OF) | set(_PERIOD_LOW_OF)
#: What vr_pc remembers as the previous byte after a HELLO_ACK it never asked for.
_NOT_A_SESSION_START = -1

__all__ = [
    "TRANSITIONS",
    "ConnectionState",
    "ConnectionStats",
    "DisplayConnection",
    "HapticConnection",
    "Side",
]


class ConnectionState(enum.Enum):
    IDLE = "idle"
    HANDSHAKING = "handshaking"
    OPEN = "open"
    STOPPED = "stopped"
    ERROR = "error"


class Side(enum.Enum):
    HAPTIC = "haptic_pc"
    DISPLAY = "vr_pc"


class _Input(enum.Enum):
    SEND_HELLO = "send HELLO"
    HELLO = "HELLO received"
    HELLO_ACK = "HELLO_ACK received"
    STOP = "STOP received"
    EXCHANGE = "exchange byte received"
    FAULT = "echo or refusal"


_S, _I = ConnectionState, _Input
_NOT_ERROR = (_S.IDLE, _S.HANDSHAKING, _S.OPEN, _S.STOPPED)

#: ``TRANSITIONS[side][(state, input)] -> new state``; a pair not listed keeps the state.
TRANSITIONS: dict[Side, dict[tuple[ConnectionState, _Input], ConnectionState]] = {
    Side.HAPTIC: {
        **{(s, _I.SEND_HELLO): _S.HANDSHAKING for s in _NOT_ERROR},
        (_S.HANDSHAKING, _I.HELLO_ACK): _S.OPEN,
        (_S.STOPPED, _I.HELLO_ACK): _S.OPEN,
        (_S.STOPPED, _I.EXCHANGE): _S.OPEN,
        **{(s, _I.STOP): _S.STOPPED for s in _NOT_ERROR},
        **{(s, _I.FAULT): _S.ERROR for s in _NOT_ERROR},
    },
    Side.DISPLAY: {
        **{(s, _I.HELLO): _S.OPEN for s in _NOT_ERROR},
        (_S.IDLE, _I.HELLO_ACK): _S.OPEN,
        (_S.STOPPED, _I.EXCHANGE): _S.OPEN,
        **{(s, _I.STOP): _S.STOPPED for s in _NOT_ERROR},
        **{(s, _I.FAULT): _S.ERROR for s in _NOT_ERROR},
    },
}


@dataclass
class ConnectionStats:
    """Counters of one side (every received byte lands in exactly one of valid / invalid)."""

    received: int = 0
    valid: int = 0
    invalid: int = 0
    invalid_by_byte: collections.Counter[int] = field(default_factory=collections.Counter)
    hellos_received: int = 0
    acks_received: int = 0
    #: every STOP byte; ``stop_runs`` counts the runs (one PeerStopped each).
    stops_received: int = 0
    stop_runs: int = 0
    keepalives_received: int = 0
    announcements: int = 0
    #: link-control bytes out of place (a coding answer or announcement nobody
    #: asked for): counted, ignored.
    unexpected: int = 0
    #: haptic_pc: betas sent (each opens a FIFO slot) and how their replies fared.
    reports_sent: int = 0
    replies: int = 0
    stale_replies: int = 0
    unpaired_replies: int = 0
    #: reports dropped from a full FIFO (the peer answered none of them).
    unanswered_dropped: int = 0
    #: vr_pc: betas received (each asks for one reply), and HELLOs it sent to ask
    #: a running haptic_pc for a new session.
    betas_received: int = 0
    hellos_sent: int = 0
    #: calls that left bytes for later (the per-call bound) and bytes so deferred.
    deferred_calls: int = 0
    deferred_bytes: int = 0
    #: bytes dropped from a backlog older than ``max_backlog_bytes`` allows, and
    #: the calls that dropped some (each keeps the newest bytes).
    overrun_bytes: int = 0
    overruns: int = 0
    #: haptic_pc: HELLOs mid-session that no handshake followed (nothing reset).
    stray_hellos: int = 0
    #: silences longer than the watchdog that ended (valid bytes again).
    silences: int = 0
    #: the caller's time of the last valid byte, s (None: none yet).
    last_valid_s: float | None = None
    #: several fingers: frames sent, complete frames received (exchange frames;
    #: announcement frames apart), frames discarded (by reason) and slot / end
    #: bytes that arrived outside any frame.
    frames_sent: int = 0
    frames_received: int = 0
    announcement_frames: int = 0
    frames_discarded: int = 0
    frame_discards: collections.Counter[str] = field(default_factory=collections.Counter)
    out_of_frame: int = 0
    #: runs of out-of-frame bytes not following a discard (frames whose start was lost).
    stray_runs: int = 0

    @property
    def frames_lost(self) -> int:
        """Frames the received stream lost: discarded ones plus ones whose start was lost."""
        return self.frames_discarded + self.stray_runs


class _Connection:
    side: Side

    def __init__(
        self,
        *,
        watchdog_s: float,
        max_bytes_per_call: int,
        decode,
        max_backlog_bytes: int | None = None,
    ) -> None:
        if not (watchdog_s > 0 and watchdog_s < float("inf")):
            raise ValueError(f"watchdog_s must be a finite number > 0, got {watchdog_s!r}")
        if not (isinstance(max_bytes_per_call, int) and max_bytes_per_call >= 1):
            raise ValueError(
                f"max_bytes_per_call must be a whole number >= 1, got {max_bytes_per_call!r}"
            )
        self.watchdog_s = float(watchdog_s)
        self.max_bytes_per_call = max_bytes_per_call
        self.max_backlog_bytes = max_backlog_bytes
        #: counts invalid bytes by value: ``tally(data) -> [(value, count), ...]``;
        #: None uses ``collections.Counter`` (about 40 ns a byte; an I/O layer with
        #: numpy may plug in a histogram ~20 times faster for a flood).
        self.tally = None
        self.state = ConnectionState.IDLE
        #: Why the state is ERROR ("" otherwise).
        self.error = ""
        self.stats = ConnectionStats()
        self._buf = bytearray()
        self._silent_flagged = False
        #: (first, second): receiving these two bytes in a row while handshaking
        #: means the link returns what we send (our own HELLO and announcement).
        self._echo_pair: tuple[int, int] | None = None
        self._prev = -1
        self._before_prev = -1
        self._out = bytearray()
        self._transitions = TRANSITIONS[self.side]
        # one decoded message and role per byte value: no decoding work per byte
        self._msg = tuple(decode(b) for b in range(256))
        self._role = tuple(_role(m) for m in self._msg)
        self._invalid_values = bytes(b for b in range(256) if self._role[b] is None)
        self._valid_values = bytes(b for b in range(256) if self._role[b] is not None)
        self._not_exchange = bytes(b for b in range(256) if self._role[b] is not Role.EXCHANGE)
        #: The finger count in use (1: unframed, today's exchange); for a mechanism, the
        #: slots of each frame (two a joint).
        self.fingers = 1
        #: The mechanism agreed (None: fingers).
        self.mechanism: str | None = None
        self._framer: FrameAssembler | None = None
        #: vr_pc: the byte after a coding announcement may be haptic_pc's offer.
        self._offer_pending = False
        #: vr_pc: the bytes right after the coding (and offer) may announce the period.
        self._period_window = False
        self._period_high: int | None = None
        #: vr_pc with no session yet: slots of a frame left to skip (never acted on).
        self._skip_slots = 0

    # -- state ---------------------------------------------------------------------

    def _go(self, inp: _Input) -> ConnectionState:
        old = self.state
        self.state = self._transitions.get((old, inp), old)
        return old

    def _fault(self, reason: str, remote: bool, out: list) -> None:
        if self.state is ConnectionState.ERROR:
            return
        self._go(_Input.FAULT)
        self.error = reason
        out.append(LinkError(reason, remote))

    def data_to_send(self) -> bytes:
        """Automatic answers queued by :meth:`receive_data` (``HELLO_ACK``, coding answers)."""
        out = bytes(self._out)
        self._out.clear()
        return out

    @property
    def in_frame(self) -> bool:
        """True while a frame is partly received (its start came, its end not yet)."""
        return self._framer is not None and self._framer.phase is not FramePhase.BETWEEN

    @property
    def buffered(self) -> int:
        """Bytes received but not yet handled (left by the per-call bound)."""
        return len(self._buf)

    def seconds_since_valid(self, now_s: float) -> float:
        """Seconds from the last valid byte to ``now_s`` (inf if none yet)."""
        last = self.stats.last_valid_s
        return float("inf") if last is None else now_s - last

    def expect_from(self, now_s: float) -> None:
        """Count silence from ``now_s`` (e.g. the start of the exchanges after a
        handshake): a quiet gap before it is nobody's fault."""
        last = self.stats.last_valid_s
        if last is not None and last < now_s:
            self.stats.last_valid_s = now_s

    def check(self, now_s: float) -> list[Event]:
        """Timers: a :class:`PeerSilent` once when no valid byte came for ``watchdog_s``."""
        last = self.stats.last_valid_s
        if last is None or self._silent_flagged or self.state is ConnectionState.ERROR:
            return []
        if now_s - last > self.watchdog_s:
            self._silent_flagged = True
            return [PeerSilent(now_s - last)]
        return []

    # -- receiving -----------------------------------------------------------------

    def receive_data(self, data: bytes, now_s: float) -> list[Event]:
        """Handle ``data`` (after any bytes left from earlier calls); the events, in order.

        At most ``max_bytes_per_call`` bytes are handled; the rest wait in
        :attr:`buffered` for the next call (counted in ``deferred_*``).
        """
        buf = self._buf
        out: list[Event] = []
        if data:
            if self._strips_invalid():
                data = self._take_invalid(data)
            buf += data
            limit = self.max_backlog_bytes
            if limit is not None and len(buf) > limit:
                self._overrun(len(buf) - limit, out)
        if not buf:
            return out
        n = min(len(buf), self.max_bytes_per_call)
        chunk = bytes(buf[:n])
        del buf[:n]
        if buf:
            self.stats.deferred_calls += 1
            self.stats.deferred_bytes += min(len(buf), len(data))
        st = self.stats
        msgs, roles = self._msg, self._role
        st.received += n
        echo = self._echo_pair
        for b in chunk:
            if echo is not None and self._prev == echo[0] and b == echo[1]:
                if self.state is ConnectionState.HANDSHAKING:
                    self._fault(
                        f"the link returns what {self.side.value} sends (its own HELLO and "
                        "coding came back): loop://, a loopback plug, or a port wired to itself",
                        False,
                        out,
                    )
            self._before_prev, self._prev = self._prev, b
            if self._offer_pending and b not in _OFFER_BYTES:
                self._offer_pending = False
                self._no_offer(out)
            if self._period_window and b not in _HANDSHAKE_TAIL:
                self._period_window = False  # the announcements are over
                self._period_high = None
            role = roles[b]
            if role is None:
                st.invalid += 1
                st.invalid_by_byte[b] += 1
                if self._framer is not None and self.state is not ConnectionState.ERROR:
                    self._framer.push(b, None)  # inside a frame: the frame is lost
                continue
            st.valid += 1
            last = st.last_valid_s
            if last is not None and now_s - last > self.watchdog_s:
                self._silence_ended(now_s, now_s - last, out)
            st.last_valid_s = now_s
            if self.state is ConnectionState.ERROR:
                continue  # a fault is final: counted, never acted on
            msg = msgs[b]
            if self._framer is not None and role is not Role.LINK:
                self._frame_byte(b, role, now_s, out)
            elif self._skip_slots and role is not Role.LINK and role is not Role.FRAME:
                self._skip_slots -= 1
                st.unexpected += 1
            elif role is Role.EXCHANGE:
                self._exchange(msg, now_s, out)
            elif role is Role.ANNOUNCEMENT:
                st.announcements += 1
                out.append(Announcement(msg))
            elif role is Role.FRAME:
                self._frame_unexpected(b, now_s)
            else:
                self._link(msg.code, now_s, out)
        return out

    def _strips_invalid(self) -> bool:
        """Whether invalid bytes may be taken out as a call arrives (see the module
        docstring): only where no per-byte rule looks at them."""
        return False

    def _take_invalid(self, data: bytes) -> bytes:
        """Count ``data``'s invalid bytes (by value) and return the rest, in order."""
        valid = data.translate(None, self._invalid_values)
        bad = len(data) - len(valid)
        if bad:
            st = self.stats
            st.received += bad
            st.invalid += bad
            junk = data.translate(None, self._valid_values)
            if self.tally is None:
                st.invalid_by_byte.update(junk)
            else:
                for value, count in self.tally(junk):
                    st.invalid_by_byte[value] += count
        return valid

    def _overrun(self, n: int, out: list) -> None:
        """Drop the oldest ``n`` bytes of the backlog (an overrun), keep the newest."""
        dropped = bytes(self._buf[:n])
        del self._buf[:n]
        st = self.stats
        st.received += n
        st.overrun_bytes += n
        st.overruns += 1
        if self._framer is None:
            exchanges = len(dropped.translate(None, self._not_exchange))
            self._dropped_exchanges(exchanges)
        if int(StatusCode.STOP) in dropped and self.state is not ConnectionState.ERROR:
            self._stop(out)  # STOP is honoured wherever it falls

    def _dropped_exchanges(self, n: int) -> None:
        """``n`` exchange bytes were dropped unread (an overrun)."""

    # -- frames (several fingers) --------------------------------------------------

    def _set_fingers(self, fingers: int) -> None:
        self.fingers = fingers
        self._framer = FrameAssembler(fingers, self.stats) if fingers > 1 else None

    def _frame_byte(self, b: int, role: Role, now_s: float, out: list) -> None:
        assert self._framer is not None
        done = self._framer.push(b, role)
        if done is None:
            return
        if done.seq is None:
            self.stats.announcement_frames += 1
            out.append(AnnouncementFrame(tuple(self._msg[x] for x in done.slots)))
        else:
            self.stats.frames_received += 1
            self._exchange_frame(done, now_s, out)

    def _frame_unexpected(self, b: int, now_s: float) -> None:
        self.stats.unexpected += 1  # a frame code with one finger agreed: ignored

    def _no_offer(self, out: list) -> None:
        pass

    def _exchange_frame(self, done: FrameDone, now_s: float, out: list) -> None:  # pragma: no cover
        raise NotImplementedError

    def _check_slots(self, kind: str, messages, direction: Direction, role: Role) -> tuple:
        if self.fingers < 2:
            raise ValueError(
                f"{kind} need an agreed finger count of 2 or more (agreed: {self.fingers}); "
                "one finger sends single bytes"
            )
        messages = tuple(messages)
        if len(messages) != self.fingers:
            raise ValueError(
                f"{kind} carry one slot per finger: {self.fingers} agreed, got {len(messages)}"
            )
        for i, m in enumerate(messages):
            ok = isinstance(m, Status) and direction in STATUS_DIRECTIONS[m.code]
            if role is Role.ANNOUNCEMENT and not (ok and STATUS_ROLE[m.code] is role):
                raise ValueError(f"{kind}: finger {i + 1}'s slot {m!r} is not an announcement")
            if (
                role is Role.EXCHANGE
                and isinstance(m, Status)
                and not (ok and STATUS_ROLE[m.code] is role)
            ):
                raise ValueError(f"{kind}: finger {i + 1}'s slot {m!r} is not an exchange code")
        return messages

    def _unframed_only(self, msg: object) -> None:
        """With N >= 2 fingers agreed, a lone beta, reply or announcement is a caller's bug."""
        if self.fingers < 2:
            return
        if isinstance(msg, Status) and STATUS_ROLE[msg.code] is Role.LINK:
            return
        raise ValueError(
            f"{self.fingers} fingers agreed: {msg!r} travels in a frame (send_frame / "
            "send_announcement_frame), never as a lone byte"
        )

    def _announcement_frame(self, messages, direction: Direction) -> bytes:
        slots = self._check_slots("announcement frames", messages, direction, Role.ANNOUNCEMENT)
        self.stats.frames_sent += 1
        return encode_frame(StatusCode.FRAME_ANNOUNCE, tuple(int(m.code) for m in slots))

    def _silence_ended(self, now_s: float, silent_s: float, out: list) -> None:
        self._silent_flagged = False
        self.stats.silences += 1
        self._after_silence(now_s, out)
        out.append(PeerBack(silent_s))

    def _after_silence(self, now_s: float, out: list) -> None:
        pass

    def _stop(self, out: list) -> None:
        self.stats.stops_received += 1
        if self._framer is not None:
            self._framer.push(int(StatusCode.STOP), Role.LINK)  # ends the frame in progress
        if self._go(_Input.STOP) is not ConnectionState.STOPPED:
            self.stats.stop_runs += 1
            out.append(PeerStopped())

    def _exchange(self, msg, now_s: float, out: list) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _link(self, code: StatusCode, now_s: float, out: list) -> None:  # pragma: no cover
        raise NotImplementedError


def _role(msg: object) -> Role | None:
    if isinstance(msg, Invalid):
        return None
    if isinstance(msg, Status):
        return STATUS_ROLE[msg.code]
    return Role.EXCHANGE


class HapticConnection(_Connection):
    """haptic_pc's side of the link (the initiator).

    Args:
        coding: the controller's coding (``"decaff-a"``, ``"decaff-b"``, or
            None for either), announced after every ``HELLO``.
        watchdog_s: replies to reports older than this are stale, s; so is
            every report outstanding when a silence longer than this ends.
        max_outstanding: reports awaiting a reply at most (older ones are
            dropped, counted in ``unanswered_dropped``).
        max_bytes_per_call: bytes handled per :meth:`receive_data` call (64:
            at 1 kHz that is 64,000 bytes/s, 67 times what 9600 baud carries,
            and about 60 us of work a cycle).
        coding_window_s: how long after a HELLO a coding answer counts, s (and
            the finger-count answer: none within it means a one-finger display).
        fingers: the fingers this side drives (1..5). N >= 2 is offered after
            the coding; frames start once :class:`FingersAgreed` says N. 1 sends
            no offer: today's one-byte exchange.
        exchange_period_ms: the exchange period to announce after the coding
            (and offer), whole ms 1..95 (:func:`protocol.period_codes`), or None
            to announce none (today's handshake; only a controller whose display
            rule needs T announces it).
        mechanism: a mechanism to offer in place of fingers (``prismatic``,
            ``revolute``, ``3p``, ``rrr``; ``fingers`` must then be 1): frames of
            two slots a joint once :class:`FingersAgreed` says so.
    """

    side = Side.HAPTIC

    def __init__(
        self,
        *,
        coding: str | None = "decaff-a",
        watchdog_s: float = 0.25,
        max_outstanding: int = 256,
        max_bytes_per_call: int = 64,
        coding_window_s: float = 1.0,
        fingers: int = 1,
        exchange_period_ms: int | None = None,
        mechanism: str | None = None,
        max_backlog_bytes: int | None = None,
    ) -> None:
        check_fingers("fingers", fingers)
        if mechanism is not None:
            slots = mechanism_slots(mechanism)  # ValueError for an unknown mechanism
            if fingers != 1:
                raise ValueError("a mechanism is offered in place of fingers: fingers must be 1")
            fingers = slots
        #: The period announcement's two bytes (b"" when none is announced).
        self._period_bytes = b"" if exchange_period_ms is None else period_codes(exchange_period_ms)
        self.exchange_period_ms = exchange_period_ms
        if coding not in CODING_CODES:
            raise ValueError(
                f"coding must be decaff-a, decaff-b, local or None (either), got {coding!r}"
            )
        super().__init__(
            watchdog_s=watchdog_s,
            max_bytes_per_call=max_bytes_per_call,
            decode=decode_command,
            max_backlog_bytes=max_backlog_bytes,
        )
        self.coding = coding
        self.coding_code = CODING_CODES[coding]
        #: (beta byte, sent time) of each report awaiting its reply, oldest first.
        self.outstanding: collections.deque[tuple[int, float]] = collections.deque(
            maxlen=max_outstanding
        )
        self._fresh_after_s = float("-inf")
        self._echo_pair = (int(StatusCode.HELLO), int(self.coding_code))
        #: True once vr_pc answered the coding announcement with CODING_ACCEPTED.
        self.coding_accepted = False
        #: A coding answer counts only this long after a HELLO was sent, s (a
        #: stray 227 in a noisy stream later on must not end the run).
        self.coding_window_s = coding_window_s
        self._hello_s = float("-inf")
        #: The finger count offered (a mechanism's slot count); :attr:`fingers` is the
        #: one agreed (1 until then).
        self.fingers_offered = fingers
        #: The mechanism offered (None: fingers).
        self.mechanism_offered = mechanism
        #: True once the finger count is decided (at once for one finger).
        self.fingers_settled = fingers == 1
        self._fingers_answered = False
        #: (sequence number, beta bytes, sent time) of each report frame awaiting
        #: its reply frame, oldest first.
        self.outstanding_frames: collections.deque[tuple[int, tuple[int, ...], float]] = (
            collections.deque(maxlen=max_outstanding)
        )
        self._next_seq = 0
        #: when a HELLO mid-session arrived whose handshake is not complete yet (None:
        #: none pending), s.
        self._restart_hello_s: float | None = None

    # -- sending -------------------------------------------------------------------

    def hello(self, now_s: float) -> bytes:
        """The start-up bytes: ``HELLO``, the coding, the finger offer (N >= 2) and the
        exchange period (when announced); repeat until acknowledged."""
        if self.state is ConnectionState.ERROR:
            raise RuntimeError(f"the connection is in its error state: {self.error}")
        self._go(_Input.SEND_HELLO)
        self._hello_s = now_s
        head = bytes((int(StatusCode.HELLO), int(self.coding_code)))
        return head + self._offer() + self._period_bytes

    def _offer(self) -> bytes:
        if self.mechanism_offered is not None:
            return bytes((int(MECHANISM_CODES[self.mechanism_offered]),))
        if self.fingers_offered == 1:
            return b""
        return bytes((int(OFFER_CODES[self.fingers_offered]),))

    def check(self, now_s: float) -> list[Event]:
        """Timers: :class:`PeerSilent` (see the base class), and for N >= 2 fingers
        :class:`FingersAgreed` with one finger when the display, once it acknowledged
        our HELLO, left the offer unanswered for ``coding_window_s``."""
        out = super().check(now_s)
        hello = self._restart_hello_s
        if hello is not None and now_s - hello > self.coding_window_s:
            # no CODING_ACCEPTED followed: not a restarted display (noise, a stray byte)
            self._restart_hello_s = None
            self.stats.stray_hellos += 1
            out.append(StrayHello(self.stats.stray_hellos))
        if (
            not self.fingers_settled
            and self.state is ConnectionState.OPEN
            and now_s - self._hello_s > self.coding_window_s
        ):
            self._fingers_answered = True
            if self.mechanism_offered is not None:
                self._mechanism_refused(
                    f"vr_pc left the offer of the {self.mechanism_offered} mechanism unanswered "
                    f"for {self.coding_window_s:g} s (a display that predates mechanisms): "
                    f"start vr-pc with --mechanism {self.mechanism_offered}",
                    out,
                )
                return out
            self._agree(
                1,
                f"vr_pc left the offer of {self.fingers_offered} fingers unanswered for "
                f"{self.coding_window_s:g} s (a display that predates frames): one finger, "
                "unframed",
                out,
            )
        return out

    def _agree(self, fingers: int, message: str, out: list) -> None:
        self.fingers_settled = True
        self._set_fingers(fingers)
        out.append(FingersAgreed(fingers, self.fingers_offered, message))

    def send_frame(self, betas, now_s: float) -> bytes:
        """The bytes of a report frame: one beta per finger (:class:`FingerAngle` or deg).

        Opens one FIFO slot for the reply frame (which echoes this frame's
        sequence number). Needs N >= 2 fingers agreed and exactly N betas.
        """
        betas = self._check_slots("report frames", betas, Direction.REPORT, Role.EXCHANGE)
        if any(isinstance(b, Status) for b in betas):
            raise ValueError("report frames carry betas only (a status code is not a beta)")
        codes = tuple(encode_report(b) for b in betas)
        seq = self._next_seq
        self._next_seq = (seq + 1) % len(FRAME_SEQUENCE)
        if len(self.outstanding_frames) == self.outstanding_frames.maxlen:
            self.stats.unanswered_dropped += 1
        self.outstanding_frames.append((seq, codes, now_s))
        self.stats.frames_sent += 1
        return encode_frame(FRAME_SEQUENCE[seq], codes)

    def send_announcement_frame(self, modes, now_s: float | None = None) -> bytes:
        """The bytes of an announcement frame: one ``MODE_*`` :class:`Status` per finger."""
        return self._announcement_frame(modes, Direction.REPORT)

    def send(self, msg: FingerAngle | Status | float | int, now_s: float) -> bytes:
        """The bytes for a report: a beta (a :class:`FingerAngle` or deg) or a status code.

        A beta opens a FIFO slot for its reply. ``HELLO`` goes through :meth:`hello`.
        """
        if isinstance(msg, Status):
            if msg.code is StatusCode.HELLO:
                return self.hello(now_s)
            self._unframed_only(msg)
            return bytes((encode_report(msg),))
        self._unframed_only(msg)
        byte = encode_report(msg)
        if len(self.outstanding) == self.outstanding.maxlen:
            self.stats.unanswered_dropped += 1
        self.outstanding.append((byte, now_s))
        self.stats.reports_sent += 1
        return bytes((byte,))

    def send_byte(self, byte: int, now_s: float) -> bytes:
        """A raw report byte, classified like any other (a beta opens a FIFO slot)."""
        msg = decode_report(byte)
        if isinstance(msg, Invalid):
            raise ValueError(f"{byte} is not a valid report byte (haptic_pc -> vr_pc)")
        return self.send(msg, now_s)

    def forget_outstanding(self, now_s: float) -> None:
        """Make every report sent before ``now_s`` stale (their replies will be discarded)."""
        self._fresh_after_s = now_s

    def _after_silence(self, now_s: float, out: list) -> None:
        self._fresh_after_s = now_s
        # a HELLO before the silence was not the display that speaks now (a restarted
        # vr_pc is silent while it starts): that HELLO's window ends here, counted as a
        # stray, and the next HELLO opens the new display's own window. Without this a
        # new vr_pc's CODING_ACCEPTED could land just past the old HELLO's window: no
        # session, the reports of the gap never dropped, every reply paired stale.
        if self._restart_hello_s is not None:
            self._restart_hello_s = None
            self.stats.stray_hellos += 1
            out.append(StrayHello(self.stats.stray_hellos))

    def _strips_invalid(self) -> bool:
        # one finger agreed for good (no frame assembler will ever look at a byte) and
        # the handshake over (the echo check reads consecutive bytes while it runs)
        return (
            self.fingers == 1
            and self.fingers_settled
            and self.state in (ConnectionState.OPEN, ConnectionState.STOPPED, ConnectionState.ERROR)
        )

    def _dropped_exchanges(self, n: int) -> None:
        # each reply dropped unread answers the oldest report: its slot goes too, so the
        # replies after the overrun still pair with their own reports
        q = self.outstanding
        for _ in range(min(n, len(q))):
            q.popleft()
            self.stats.stale_replies += 1

    def _restart_confirmed(self, out: list) -> None:
        """vr_pc's CODING_ACCEPTED after its HELLO mid-session: a new display session."""
        hello = self._restart_hello_s
        self._restart_hello_s = None
        st = self.stats
        # the reports sent before its HELLO arrived went to the old display: no reply
        # will come; the ones sent since pair with the new display's replies
        for q in (self.outstanding, self.outstanding_frames):
            while q and q[0][-1] < hello:
                q.popleft()
                st.unanswered_dropped += 1
        out.append(PeerHello())

    # -- receiving -----------------------------------------------------------------

    def _exchange_frame(self, done: FrameDone, now_s: float, out: list) -> None:
        st = self.stats
        self._go(_Input.EXCHANGE)
        q = self.outstanding_frames
        at = next((i for i, entry in enumerate(q) if entry[0] == done.seq), None)
        if at is None:
            st.unpaired_replies += 1
            return
        for _ in range(at):  # older report frames whose replies were lost
            q.popleft()
            st.unanswered_dropped += 1
        seq, betas, sent = q.popleft()
        if sent < self._fresh_after_s or now_s - sent > self.watchdog_s:
            st.stale_replies += 1
            return
        st.replies += 1
        commands = tuple(self._msg[x] for x in done.slots)
        out.append(FrameReply(commands, betas, sent, seq))

    def _mechanism_refused(self, reason: str, out: list) -> None:
        self.fingers_settled = True
        self._go(_Input.FAULT)
        self.error = reason
        out.append(MechanismRefused(reason, True, self.fingers_offered, 0))

    def _mechanism_answer(self, code: StatusCode, now_s: float, out: list) -> None:
        """MECHANISM_ACCEPTED / MECHANISM_REFUSED: the answer to our mechanism offer, or
        (refused) a mechanism display's answer to our finger offer."""
        late = now_s - self._hello_s > self.coding_window_s or self._fingers_answered
        m = self.mechanism_offered
        if (
            late
            or self.fingers_offered == 1
            or (m is None and code is StatusCode.MECHANISM_ACCEPTED)
        ):
            self.stats.unexpected += 1  # nobody asked (one finger never faults on these)
            return
        self._fingers_answered = True
        if code is StatusCode.MECHANISM_ACCEPTED:
            self.mechanism = m
            self._agree(
                self.fingers_offered,
                f"vr_pc accepts the {m} mechanism: framed exchange, {self.fingers_offered} "
                "slots (two a joint)",
                out,
            )
            return
        if m is None:
            reason = (
                f"vr_pc shows a mechanism and refuses the {self.fingers_offered} fingers this "
                "haptic_pc drives: start vr-pc with --fingers "
                f"{self.fingers_offered}, or haptic-pc with --mechanism"
            )
        else:
            reason = (
                f"vr_pc refuses the {m} mechanism this haptic_pc drives (it shows another "
                f"mechanism, or fingers): start vr-pc with --mechanism {m}"
            )
        self._mechanism_refused(reason, out)

    def _fingers_answer(self, code: StatusCode, now_s: float, out: list) -> None:
        st = self.stats
        n = self.fingers_offered
        if self.mechanism_offered is not None:
            st.unexpected += 1  # a finger answer to a mechanism offer: noise
            return
        refused = REFUSED_FINGERS.get(code)
        late = now_s - self._hello_s > self.coding_window_s or self._fingers_answered
        if late or n == 1 or refused == n:
            # an answer nobody asked for (or noise): ignored. One finger offers
            # nothing, so it never faults on these codes: its behaviour is today's for
            # any byte stream (a display fixed at k >= 2 fingers reports its refusal
            # itself, FingersOffered(accepted=False)).
            st.unexpected += 1
            return
        self._fingers_answered = True
        if refused is None:
            self._agree(n, f"vr_pc accepts {n} fingers: framed exchange", out)
            return
        reason = (
            f"vr_pc shows {refused} finger(s) and refuses the {n} this haptic_pc drives: "
            f"start vr-pc with --fingers {n} (or with one --object, which follows the count), "
            f"or haptic-pc with --fingers {refused}"
        )
        self.fingers_settled = True
        self._go(_Input.FAULT)
        self.error = reason
        out.append(FingersRefused(reason, True, n, refused))

    def _exchange(self, msg: PreContact | Force | Status, now_s: float, out: list) -> None:
        st = self.stats
        self._go(_Input.EXCHANGE)
        if not self.outstanding:
            st.unpaired_replies += 1
            return
        beta, sent = self.outstanding.popleft()
        if sent < self._fresh_after_s or now_s - sent > self.watchdog_s:
            st.stale_replies += 1
            return
        st.replies += 1
        out.append(Reply(msg, beta, sent))

    def _link(self, code: StatusCode, now_s: float, out: list) -> None:
        st = self.stats
        if code is StatusCode.HELLO_ACK:
            st.acks_received += 1
            if self._go(_Input.HELLO_ACK) is not ConnectionState.OPEN:
                out.append(HandshakeDone())
        elif code is StatusCode.KEEPALIVE:
            st.keepalives_received += 1
        elif code is StatusCode.STOP:
            self._stop(out)
        elif code is StatusCode.HELLO:
            st.hellos_received += 1
            # a restarted vr_pc asks for a new session once ours is done: answer it and
            # announce the coding again, but reset nothing yet: only its CODING_ACCEPTED
            # makes it a new session (a lone 240 on a noisy line must not move the
            # wall). The replies in flight now may answer either display: stale. While
            # our own handshake runs, a HELLO is no answer (an echo is caught above)
            if self.state in (ConnectionState.OPEN, ConnectionState.STOPPED):
                if self._restart_hello_s is None:
                    self._restart_hello_s = now_s
                self._fresh_after_s = max(self._fresh_after_s, now_s)
                self._out += bytes((int(StatusCode.HELLO_ACK), int(self.coding_code)))
                if self.fingers > 1:  # the new peer must learn the agreed count again
                    self._out += self._offer()
                self._out += self._period_bytes  # and the period its zone rule needs
        elif code is StatusCode.FINGERS_ACCEPTED or code in REFUSED_FINGERS:
            self._fingers_answer(code, now_s, out)
        elif code in _MECHANISM_ANSWERS:
            self._mechanism_answer(code, now_s, out)
        elif (
            code is StatusCode.CODING_ACCEPTED
            and self._restart_hello_s is not None
            and now_s - self._restart_hello_s <= self.coding_window_s
        ):
            self._restart_confirmed(out)
        elif now_s - self._hello_s > self.coding_window_s or self.coding_accepted:
            st.unexpected += 1  # a coding answer nobody asked for: ignored
        elif code is StatusCode.CODING_ACCEPTED:
            self.coding_accepted = True
            out.append(CodingAnswer(True))
        elif code is StatusCode.CODING_REFUSED:
            want = self.coding or "either coding"
            self._fault(
                f"vr_pc refuses the coding this controller needs ({want}): start vr-pc "
                f"with --coding {self.coding or 'decaff-a'} or without --coding, or choose "
                "a controller for the display's coding",
                True,
                out,
            )


class DisplayConnection(_Connection):
    """vr_pc's side of the link (the responder).

    Args:
        coding: the display's pre-contact coding (``"decaff-a"`` or ``"decaff-b"``).
        follow_coding: follow haptic_pc's announced coding (True) or refuse a
            mismatch (False: the user fixed the coding).
        watchdog_s: :meth:`check` reports the peer silent after this long, s.
        max_bytes_per_call: bytes handled per :meth:`receive_data` call.
        fingers: the fingers this display shows (1..5), or None to follow
            haptic_pc's offer. An offer of another count is refused with
            ``FINGERS_REFUSED_k`` (k = this count); so is a one-finger
            haptic_pc (no offer) when this display shows k >= 2.
        mechanism: the mechanism this display shows (``prismatic``, ``revolute``,
            ``3p``, ``rrr``), or None (fingers). Only the same mechanism's offer
            is accepted; anything else (another mechanism, fingers, no offer) is
            answered ``MECHANISM_REFUSED``, and so is a mechanism offered to a
            finger display.
    """

    side = Side.DISPLAY

    def __init__(
        self,
        *,
        coding: str = "decaff-a",
        follow_coding: bool = True,
        watchdog_s: float = 0.5,
        max_bytes_per_call: int = 256,
        fingers: int | None = 1,
        mechanism: str | None = None,
    ) -> None:
        if fingers is not None:
            check_fingers("fingers", fingers)
        if mechanism is not None:
            mechanism_slots(mechanism)  # ValueError for an unknown mechanism
        if coding not in ("decaff-a", "decaff-b", "local"):
            raise ValueError(f"coding must be decaff-a, decaff-b or local, got {coding!r}")
        super().__init__(
            watchdog_s=watchdog_s, max_bytes_per_call=max_bytes_per_call, decode=decode_report
        )
        self.coding = coding
        self.follow_coding = follow_coding
        #: The coding haptic_pc announced last (None: either, or none announced yet).
        self.peer_coding: str | None = None
        #: In IDLE, a beta asks for a session (HELLO) at most this often, s.
        self.ask_every_s = 0.25
        self._asked_s = float("-inf")
        #: The fingers this display shows (None: whatever haptic_pc offers).
        self.display_fingers = fingers
        #: The mechanism this display shows (None: fingers).
        self.display_mechanism = mechanism
        #: The exchange period haptic_pc announced last, ms (None: none announced).
        self.peer_period_ms: int | None = None

    def send(self, msg: PreContact | Force | Status, now_s: float | None = None) -> bytes:
        """The byte for a reply (alpha, force, zone) or a command-direction status code."""
        self._unframed_only(msg)
        return bytes((encode_command(msg),))

    def send_frame(self, commands, seq: int) -> bytes:
        """The bytes of a reply frame answering report frame ``seq``: one alpha / force /
        zone code per finger (finger i's reply in slot i)."""
        commands = self._check_slots("reply frames", commands, Direction.COMMAND, Role.EXCHANGE)
        last = len(FRAME_SEQUENCE) - 1
        if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq <= last:
            raise ValueError(f"seq must be a frame number 0..{last}, got {seq!r}")
        codes = tuple(encode_command(c) for c in commands)
        self.stats.frames_sent += 1
        return encode_frame(FRAME_SEQUENCE[seq], codes)

    def send_announcement_frame(self, classes, now_s: float | None = None) -> bytes:
        """The bytes of an announcement frame: one ``SURFACE_*`` :class:`Status` per finger."""
        return self._announcement_frame(classes, Direction.COMMAND)

    def _ask_for_session(self, now_s: float) -> None:
        if self.state is ConnectionState.IDLE and now_s - self._asked_s >= self.ask_every_s:
            # betas from a haptic_pc we never said HELLO to (vr_pc restarted while it
            # ran): ask for a new session, so it forgets reports we never saw
            self._asked_s = now_s
            self.stats.hellos_sent += 1
            self._out.append(int(StatusCode.HELLO))

    def _exchange(self, msg: FingerAngle, now_s: float, out: list) -> None:
        self.stats.betas_received += 1
        self._ask_for_session(now_s)
        self._go(_Input.EXCHANGE)
        out.append(msg)

    def _exchange_frame(self, done: FrameDone, now_s: float, out: list) -> None:
        self.stats.betas_received += len(done.slots)
        self._ask_for_session(now_s)
        self._go(_Input.EXCHANGE)
        out.append(ReportFrame(done.seq, tuple(self._msg[x] for x in done.slots)))

    def _frame_unexpected(self, b: int, now_s: float) -> None:
        self.stats.unexpected += 1
        if b == int(StatusCode.FRAME_END):
            self._skip_slots = 0
        elif self.state is ConnectionState.IDLE:
            # frames from a haptic_pc we have no session with (vr_pc restarted while it
            # ran framed): ask for one, and never take a slot for a one-finger beta
            self._skip_slots = MAX_SLOTS
            self._ask_for_session(now_s)

    def _no_offer(self, out: list) -> None:
        # haptic_pc's hello carried no offer: a one-finger (or older) haptic_pc
        if self.display_mechanism is not None:
            self._refuse_for_mechanism(
                1,
                "haptic_pc drives one finger (its hello carried no offer); this display "
                f"shows the {self.display_mechanism} mechanism: refused (start haptic-pc "
                f"with --mechanism {self.display_mechanism})",
                out,
            )
            return
        shown = self.display_fingers
        if shown is None or shown == 1:
            if self.fingers != 1:
                self._set_fingers(1)
                out.append(
                    FingersOffered(1, 1, True, "haptic_pc offers no frames: one finger, unframed")
                )
            return
        self._refuse(
            1,
            shown,
            f"haptic_pc drives one finger (its hello carried no offer); this display shows "
            f"{shown}: refused (start haptic-pc with --fingers {shown}, or vr-pc with "
            "--fingers 1)",
            out,
        )

    def _refuse(self, offered: int, shown: int, message: str, out: list) -> None:
        """Answer ``FINGERS_REFUSED_<shown>`` and stay one finger, unframed."""
        self._set_fingers(1)
        self._out.append(int(REFUSED_CODES[shown]))
        out.append(FingersOffered(offered, shown, False, message))

    def _refuse_for_mechanism(self, offered: int, message: str, out: list) -> None:
        """Answer ``MECHANISM_REFUSED`` and stay one finger, unframed."""
        self._set_fingers(1)
        self.mechanism = None
        self._out.append(int(StatusCode.MECHANISM_REFUSED))
        out.append(FingersOffered(offered, 0, False, message))

    def _mechanism_offer(self, code: StatusCode, out: list) -> None:
        m = OFFER_MECHANISMS[code]
        slots = mechanism_slots(m)
        shown = self.display_mechanism
        if shown == m:
            self._set_fingers(slots)
            self.mechanism = m
            self._out.append(int(StatusCode.MECHANISM_ACCEPTED))
            out.append(
                FingersOffered(
                    slots,
                    slots,
                    True,
                    f"haptic_pc offers the {m} mechanism: accepted ({slots} slots a frame)",
                )
            )
            return
        here = (
            f"the {shown} mechanism"
            if shown is not None
            else f"{self.display_fingers or 'any number of'} finger(s)"
        )
        fix = (
            f"vr-pc with --mechanism {m}"
            if shown is None
            else (f"vr-pc with --mechanism {m}, or haptic-pc with --mechanism {shown}")
        )
        self._refuse_for_mechanism(
            slots,
            f"haptic_pc offers the {m} mechanism; this display shows {here}: refused (start {fix})",
            out,
        )

    def _offer(self, code: StatusCode, out: list) -> None:
        if not self._offer_pending:
            self.stats.unexpected += 1  # an offer comes right after the coding only
            return
        self._offer_pending = False
        if code in OFFER_MECHANISMS:
            self._mechanism_offer(code, out)
            return
        n = OFFER_FINGERS[code]
        if self.display_mechanism is not None:
            self._refuse_for_mechanism(
                n,
                f"haptic_pc offers {n} fingers; this display shows the "
                f"{self.display_mechanism} mechanism: refused (start haptic-pc with "
                f"--mechanism {self.display_mechanism}, or vr-pc with --fingers {n})",
                out,
            )
            return
        shown = self.display_fingers
        if shown is None or shown == n:
            self._set_fingers(n)
            self._out.append(int(StatusCode.FINGERS_ACCEPTED))
            out.append(FingersOffered(n, n, True, f"haptic_pc offers {n} fingers: accepted"))
            return
        self._refuse(
            n,
            shown,
            f"haptic_pc offers {n} fingers; this display shows {shown}: refused (start "
            f"vr-pc with --fingers {n}, or haptic-pc with --fingers {shown})",
            out,
        )

    @property
    def _hello_just_before(self) -> bool:
        return self._before_prev in (int(StatusCode.HELLO), int(StatusCode.HELLO_ACK))

    def _link(self, code: StatusCode, now_s: float, out: list) -> None:
        st = self.stats
        if code is StatusCode.HELLO:
            st.hellos_received += 1
            self._go(_Input.HELLO)
            self._out.append(int(StatusCode.HELLO_ACK))
            out.append(PeerHello())
        elif code is StatusCode.KEEPALIVE:
            st.keepalives_received += 1
        elif code is StatusCode.STOP:
            self._stop(out)
        elif code in CODING_NAMES:
            if not self._hello_just_before:
                st.unexpected += 1  # haptic_pc announces right after its HELLO only
                return
            want = CODING_NAMES[code]
            accepted = want is None or want == self.coding or self.follow_coding
            if accepted and want is not None:
                self.coding = want
            self.peer_coding = want
            answer = StatusCode.CODING_ACCEPTED if accepted else StatusCode.CODING_REFUSED
            self._out.append(int(answer))
            out.append(CodingAnnounced(code, want, accepted))
            self._offer_pending = True  # the next byte may be the finger-count offer
            self._period_window = True  # ... and the next two the exchange period
            self._period_high = None
        elif code in OFFER_FINGERS or code in OFFER_MECHANISMS:
            self._offer(code, out)
        elif int(code) in _PERIOD_HIGH_OF:
            if not self._period_window:
                st.unexpected += 1  # announced right after the coding (and offer) only
                return
            self._period_high = _PERIOD_HIGH_OF[int(code)]
        elif int(code) in _PERIOD_LOW_OF:
            high, self._period_high = self._period_high, None
            if (
                not self._period_window
                or high is None
                or self._before_prev != int(PERIOD_HIGH[high])
            ):
                st.unexpected += 1  # a second code without its first: ignored
                return
            ms = len(PERIOD_LOW) * high + _PERIOD_LOW_OF[int(code)]
            self._period_window = False
            if ms == 0:
                st.unexpected += 1
                return
            self.peer_period_ms = ms
            out.append(PeriodAnnounced(ms))
        elif code is StatusCode.HELLO_ACK:
            st.acks_received += 1
            if self._go(_Input.HELLO_ACK) is ConnectionState.IDLE:
                out.append(HandshakeDone())  # the session we asked for
            else:
                # nobody asked (haptic_pc answering a stray HELLO on its line): the
                # coding after it is not answered, so that HELLO stays stray
                self._prev = _NOT_A_SESSION_START
