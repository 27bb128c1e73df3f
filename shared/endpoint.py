"""A link plus a decoder: protocol messages in, counted, and the start-up handshake.

Rules of this module: it knows the protocol's reserved hello / acknowledge
codes and nothing else about meaning. Which direction it decodes is given by
the caller (``protocol.decode_report`` on vr_pc, ``protocol.decode_command``
on haptic_pc). Invalid bytes are counted (by value) and dropped here, so no
caller can act on one by mistake.

Handshake: pyserial's ``open()`` flushes the input buffer, so bytes sent
before the peer opened its port are lost. The initiator therefore repeats
``HELLO`` every ``interval_s`` until it receives ``HELLO_ACK``; a responder
answers every ``HELLO`` it ever receives with ``HELLO_ACK`` (also later, so a
restarted peer can handshake again without either side restarting).
"""

from __future__ import annotations

import collections
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from protocol import Invalid, Status, StatusCode

from .link import Link, LinkLost

__all__ = ["Endpoint", "EndpointStats", "HandshakeTimeout"]


class HandshakeTimeout(TimeoutError):
    """No acknowledge (or no hello) arrived within the handshake timeout."""


@dataclass
class EndpointStats:
    """Message-level counters of one end."""

    received: int = 0
    valid: int = 0
    invalid: int = 0
    invalid_by_byte: collections.Counter[int] = field(default_factory=collections.Counter)
    hellos_received: int = 0
    acks_received: int = 0
    #: ``clock()`` time of the last valid message, or None.
    last_valid_s: float | None = None


class Endpoint:
    """Decodes what a :class:`Link` receives and sends raw protocol bytes.

    Args:
        link: the byte link.
        decode: ``protocol.decode_report`` or ``protocol.decode_command``.
        clock: monotonic seconds (injectable for tests).
        auto_ack: answer every received ``HELLO`` with ``HELLO_ACK`` at once.
    """

    def __init__(
        self,
        link: Link,
        decode: Callable[[int], object],
        *,
        clock: Callable[[], float] = time.monotonic,
        auto_ack: bool = True,
    ) -> None:
        self.link = link
        self._decode = decode
        self._clock = clock
        self.auto_ack = auto_ack
        self.stats = EndpointStats()
        self.handshaken = False

    # -- receiving ---------------------------------------------------------

    def poll(self, timeout_s: float = 0.0) -> list[object]:
        """Valid messages received since the last call (invalid ones counted, dropped).

        Waits up to ``timeout_s`` for the first byte. ``HELLO`` and
        ``HELLO_ACK`` are handled here (answered / noted) and also returned.
        Raises :class:`~shared.link.LinkLost` if the link is gone.
        """
        data = self.link.receive(timeout_s)
        out: list[object] = []
        for byte in data:
            msg = self._decode(byte)
            self.stats.received += 1
            if isinstance(msg, Invalid):
                self.stats.invalid += 1
                self.stats.invalid_by_byte[byte] += 1
                continue
            self.stats.valid += 1
            self.stats.last_valid_s = self._clock()
            if isinstance(msg, Status):
                if msg.code is StatusCode.HELLO:
                    self.stats.hellos_received += 1
                    if self.auto_ack:
                        self.link.send(int(StatusCode.HELLO_ACK))
                        self.handshaken = True  # as the responder: the peer's hello answered
                elif msg.code is StatusCode.HELLO_ACK:
                    self.stats.acks_received += 1
                    self.handshaken = True
            out.append(msg)
        return out

    def seconds_since_valid(self, now_s: float | None = None) -> float:
        """Seconds since the last valid message (inf if none yet)."""
        if self.stats.last_valid_s is None:
            return float("inf")
        return (self._clock() if now_s is None else now_s) - self.stats.last_valid_s

    # -- sending -----------------------------------------------------------

    def send(self, byte: int) -> None:
        self.link.send(byte)

    # -- handshake ---------------------------------------------------------

    def initiate_handshake(self, timeout_s: float = 5.0, interval_s: float = 0.05) -> list[object]:
        """Send ``HELLO`` every ``interval_s`` until ``HELLO_ACK`` arrives.

        Returns the other messages that arrived meanwhile (usually none).
        Raises :class:`HandshakeTimeout` after ``timeout_s``.
        """
        deadline = self._clock() + timeout_s
        others: list[object] = []
        while True:
            self.link.send(int(StatusCode.HELLO))
            end = min(self._clock() + interval_s, deadline)
            while True:
                for msg in self.poll(max(0.0, end - self._clock())):
                    if msg == Status(StatusCode.HELLO_ACK):
                        self.handshaken = True
                        return others
                    if msg != Status(StatusCode.HELLO):
                        others.append(msg)
                if self._clock() >= end:
                    break
            if self._clock() >= deadline:
                raise HandshakeTimeout(
                    f"no HELLO_ACK on {self.link.name} within {timeout_s:g} s: "
                    "is the peer program running on the other end?"
                )

    def await_handshake(self, timeout_s: float | None = None) -> None:
        """Wait until a ``HELLO`` arrives (answered automatically).

        ``timeout_s=None`` waits forever. Raises :class:`HandshakeTimeout`.
        """
        if not self.auto_ack:
            raise RuntimeError("await_handshake needs auto_ack=True")
        start = self._clock()
        seen = self.stats.hellos_received
        while self.stats.hellos_received == seen:
            if timeout_s is not None and self._clock() - start >= timeout_s:
                raise HandshakeTimeout(
                    f"no HELLO on {self.link.name} within {timeout_s:g} s: "
                    "is the peer program running on the other end?"
                )
            self.poll(0.05)
        self.handshaken = True


__all__ += ["LinkLost"]
