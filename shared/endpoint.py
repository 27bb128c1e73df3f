"""A link plus a protocol connection: the I/O around :mod:`protocol`'s pure state.

Rules of this module: it moves bytes and reads the clock, nothing more. What
the bytes mean — the handshake, STOP, keep-alive, invalid counts, self-echo,
the pairing of replies with reports — is decided by the connection object
(:class:`protocol.HapticConnection` on haptic_pc, :class:`protocol.DisplayConnection`
on vr_pc); this module only feeds it what arrived, with the time, and writes
what it returns.

Bounded work: :meth:`Endpoint.poll` hands the connection what the link has,
and the connection handles at most ``max_bytes_per_call`` bytes per call
(the rest waits, in order, for the next call). While more than
``max_backlog`` bytes wait, the endpoint stops reading the port, so a flood
fills the OS buffer and stalls the sender instead of the loop; nothing is
dropped and every byte is still counted. haptic_pc bounds its backlog by
time instead (:meth:`Endpoint.bound_backlog`: what the wire carries in the
watchdog time), and its connection takes the invalid bytes out as they
arrive: it reads everything waiting every cycle, so a valid reply never
waits in the OS buffer behind noise; what a flood of valid-looking bytes
leaves beyond the bound is dropped as an overrun, the newest bytes kept.

Handshake: pyserial's ``open()`` flushes the input buffer, so bytes sent
before the peer opened its port are lost. The initiator therefore repeats
``HELLO`` (and its coding announcement) every ``interval_s`` until
``HELLO_ACK`` arrives; vr_pc's connection answers every ``HELLO`` it ever
receives (also later, so a restarted haptic_pc can handshake again).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import protocol
from protocol import (
    CodingAnnounced,
    ConnectionState,
    ConnectionStats,
    DisplayConnection,
    HandshakeDone,
    HapticConnection,
    LinkError,
    PeerHello,
)

from .link import DEFAULT_BAUD, Link, LinkLost, wire_time_s

__all__ = ["Endpoint", "EndpointStats", "HandshakeRefused", "HandshakeTimeout", "LinkLost"]

#: The connection's counters (kept under the old name for callers).
EndpointStats = ConnectionStats


class HandshakeTimeout(TimeoutError):
    """No acknowledge (or no hello) arrived within the handshake timeout."""


class HandshakeRefused(RuntimeError):
    """The handshake cannot succeed: the peer refused it or the link echoes our bytes."""


Connection = HapticConnection | DisplayConnection


def _histogram(data: bytes) -> list[tuple[int, int]]:
    """``(value, count)`` of each byte value in ``data`` (numpy: about 2 ns a byte)."""
    import numpy as np  # lazy: a unit test of the endpoint alone need not load it

    counts = np.bincount(np.frombuffer(data, dtype=np.uint8), minlength=256)
    return [(int(v), int(counts[v])) for v in np.flatnonzero(counts)]


def _connection_for(decode: Callable[[int], object]) -> Connection:
    if decode is protocol.decode_command:
        return HapticConnection()
    if decode is protocol.decode_report:
        return DisplayConnection()
    raise ValueError("pass a protocol connection (or protocol.decode_command / decode_report)")


class Endpoint:
    """Feeds a :class:`Link`'s bytes to a connection and writes what it answers.

    Args:
        link: the byte link.
        connection: a :class:`protocol.HapticConnection` or
            :class:`protocol.DisplayConnection` (``protocol.decode_command`` /
            ``decode_report`` stand for a default one of that side).
        clock: monotonic seconds (injectable for tests): the connection's time.
        max_backlog: stop reading the port while this many bytes wait.
        auto_ack: write vr_pc's automatic answers (``HELLO_ACK``, coding);
            False keeps a test's stand-in silent.
    """

    def __init__(
        self,
        link: Link,
        connection: Connection | Callable[[int], object],
        *,
        clock: Callable[[], float] = time.monotonic,
        max_backlog: int = 4096,
        auto_ack: bool = True,
    ) -> None:
        self.link = link
        if not isinstance(connection, (HapticConnection, DisplayConnection)):
            connection = _connection_for(connection)
        self.connection: Connection = connection
        if connection.tally is None:
            connection.tally = _histogram
        self._clock = clock
        self.max_backlog = max_backlog
        self.auto_ack = auto_ack

    def bound_backlog(self, seconds: float) -> int:
        """Bound the connection's backlog to what the wire carries in ``seconds``
        (at the link's baud rate, 9600 when it has none): older bytes are an overrun.
        Returns the bound, bytes."""
        baud = getattr(self.link, "baudrate", None) or DEFAULT_BAUD
        limit = max(self.connection.max_bytes_per_call, math.ceil(seconds / wire_time_s(baud)))
        self.connection.max_backlog_bytes = limit
        return limit

    def now(self) -> float:
        """The endpoint's clock (the connection's time), s."""
        return self._clock()

    @property
    def stats(self) -> ConnectionStats:
        return self.connection.stats

    @property
    def handshaken(self) -> bool:
        c = self.connection
        if isinstance(c, HapticConnection):
            return c.stats.acks_received > 0 and c.state is not ConnectionState.ERROR
        return c.stats.hellos_received > 0

    # -- receiving ---------------------------------------------------------

    def poll(self, timeout_s: float = 0.0) -> list:
        """The connection's events for what arrived (waiting up to ``timeout_s`` for a byte).

        Automatic answers (vr_pc's ``HELLO_ACK`` and coding answers) are
        written before returning. Raises :class:`~shared.link.LinkLost`.
        """
        c = self.connection
        if c.max_backlog_bytes is not None or c.buffered < self.max_backlog:
            # (a backlog bounded by time: everything waiting is read, noise never queues)
            data = self.link.receive(0.0 if c.buffered else timeout_s)
        else:
            data = b""  # a flood: let the OS buffer fill (the sender stalls), not the loop
        now = self._clock()
        events = c.receive_data(data, now) if (data or c.buffered) else []
        answers = c.data_to_send()
        if answers and self.auto_ack:
            self._write(answers)
        events += c.check(now)
        return events

    def seconds_since_valid(self, now_s: float | None = None) -> float:
        """Seconds since the last valid byte (inf if none yet)."""
        return self.connection.seconds_since_valid(self._clock() if now_s is None else now_s)

    # -- sending -----------------------------------------------------------

    def prepare(self, msg: object, now_s: float | None = None) -> bytes:
        """The bytes for ``msg`` (a message, or a raw byte), registered with the connection.

        For a caller that writes on another thread (:meth:`write`): the
        connection is touched here, on the caller's thread, only.
        """
        now = self._clock() if now_s is None else now_s
        c = self.connection
        if isinstance(c, HapticConnection):
            if isinstance(msg, int) and not isinstance(msg, bool):
                return c.send_byte(msg, now)
            return c.send(msg, now)
        if isinstance(msg, int) and not isinstance(msg, bool):
            msg = protocol.decode_command(msg)
        return c.send(msg, now)

    def prepare_frame(self, betas, now_s: float | None = None) -> bytes:
        """haptic_pc, N >= 2 fingers agreed: the bytes of a report frame (one beta per
        finger), registered with the connection (its reply frame's FIFO slot)."""
        c = self.connection
        if not isinstance(c, HapticConnection):
            raise RuntimeError("report frames are haptic_pc's (a HapticConnection)")
        return c.send_frame(betas, self._clock() if now_s is None else now_s)

    def prepare_announcement_frame(self, messages) -> bytes:
        """The bytes of an announcement frame (one status message per finger)."""
        return self.connection.send_announcement_frame(messages)

    def write(self, data: bytes) -> None:
        """Write bytes prepared by :meth:`prepare`. Raises :class:`LinkLost`."""
        self._write(data)

    def _write(self, data: bytes) -> None:
        for b in data:
            self.link.send(b)

    def send(self, msg: object, now_s: float | None = None) -> None:
        """Prepare and write ``msg`` (a message or a raw byte)."""
        self._write(self.prepare(msg, now_s))

    # -- handshake ---------------------------------------------------------

    def initiate_handshake(
        self, timeout_s: float = 5.0, interval_s: float = 0.05, coding_wait_s: float = 0.3
    ) -> list:
        """haptic_pc: send ``HELLO`` + coding every ``interval_s`` until ``HELLO_ACK`` arrives.

        Then waits up to ``coding_wait_s`` for vr_pc's answer to the coding
        announcement (an older peer may not answer; that is allowed). Returns
        the other events that arrived meanwhile. Raises :class:`HandshakeTimeout`
        after ``timeout_s`` or :class:`HandshakeRefused` when the peer refuses
        the coding or the link echoes our own bytes.
        """
        c = self.connection
        if not isinstance(c, HapticConnection):
            raise RuntimeError("initiate_handshake is haptic_pc's (a HapticConnection)")
        deadline = self._clock() + timeout_s
        others: list = []
        done = False
        while not done:
            self._write(c.hello(self._clock()))
            end = min(self._clock() + interval_s, deadline)
            while not done:
                for ev in self.poll(max(0.0, end - self._clock())):
                    if isinstance(ev, LinkError):
                        raise HandshakeRefused(ev.reason)
                    if isinstance(ev, HandshakeDone):
                        done = True
                    else:
                        others.append(ev)
                if done or self._clock() >= end:
                    break
            if not done and self._clock() >= deadline:
                raise HandshakeTimeout(
                    f"no HELLO_ACK on {self.link.name} within {timeout_s:g} s: "
                    "is the peer program running on the other end?"
                )
        end = self._clock() + coding_wait_s
        while not c.coding_accepted and self._clock() < end:
            for ev in self.poll(max(0.0, min(0.02, end - self._clock()))):
                if isinstance(ev, LinkError):
                    raise HandshakeRefused(ev.reason)
                others.append(ev)
        return others

    def await_handshake(self, timeout_s: float | None = None, coding_wait_s: float = 0.3) -> None:
        """vr_pc: wait until a ``HELLO`` arrives (answered by the connection).

        Then waits up to ``coding_wait_s`` for the coding announcement that
        follows it (answered too). ``timeout_s=None`` waits forever. Raises
        :class:`HandshakeTimeout`.
        """
        if not isinstance(self.connection, DisplayConnection):
            raise RuntimeError("await_handshake is vr_pc's (a DisplayConnection)")
        start = self._clock()
        while True:
            events = self.poll(0.05)
            if any(isinstance(ev, PeerHello) for ev in events):
                end = self._clock() + coding_wait_s
                while not any(isinstance(ev, CodingAnnounced) for ev in events):
                    if self._clock() >= end:
                        return
                    events = self.poll(max(0.0, min(0.02, end - self._clock())))
                return
            if timeout_s is not None and self._clock() - start >= timeout_s:
                raise HandshakeTimeout(
                    f"no HELLO on {self.link.name} within {timeout_s:g} s: "
                    "is the peer program running on the other end?"
                )
