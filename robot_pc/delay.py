"""A transmission delay each way: a :class:`~shared.link.Link` that holds what it receives
and what it sends for ``delay_s`` (tele-operation across distance, ``--link-delay-ms``).

Received bytes are handed on ``delay_s`` after the inner link delivered them, in order;
bytes sent are written ``delay_s`` after the call, in order, by a writer thread (the
caller never waits; what was sent before ``close`` is still written, STOP included).
A link lost under the writer is raised by the next call.
"""

from __future__ import annotations

import collections
import threading
import time

from shared.link import Link, LinkLost

__all__ = ["DelayedLink"]


class DelayedLink(Link):
    """``inner`` with ``delay_s`` (s, >= 0) added to each direction."""

    def __init__(self, inner: Link, delay_s: float, clock=time.monotonic) -> None:
        if not (delay_s >= 0 and delay_s < 10):
            raise ValueError(f"delay_s must be in 0..10 s, got {delay_s!r}")
        super().__init__(inner.name)
        self.inner, self.delay_s, self._clock = inner, float(delay_s), clock
        self._inbox: collections.deque[tuple[float, bytes]] = collections.deque()
        self._outbox: collections.deque[tuple[float, bytes]] = collections.deque()
        self._cv = threading.Condition()
        self._lost: str | None = None
        self._writer = threading.Thread(target=self._write_loop, name="link-delay", daemon=True)
        self._writer.start()

    def _check(self) -> None:
        if self._lost is not None:
            raise LinkLost(self._lost)

    def _send(self, data: bytes) -> None:
        self._check()
        with self._cv:
            self._outbox.append((self._clock() + self.delay_s, data))
            self._cv.notify()

    def _write_loop(self) -> None:
        while True:
            with self._cv:
                while not self._outbox and not self._closed:
                    self._cv.wait()
                if not self._outbox:  # closed, and everything written
                    return
                due, data = self._outbox[0]
                wait = due - self._clock()
                if wait > 0:
                    self._cv.wait(wait)
                    continue
                self._outbox.popleft()
            try:
                self.inner.send_bytes(data)
            except LinkLost as exc:
                self._lost = str(exc)
                return

    def _receive(self, timeout_s: float) -> bytes:
        self._check()
        deadline = self._clock() + timeout_s
        while True:
            now = self._clock()
            got = self.inner.receive(0.0)
            if got:
                self._inbox.append((now + self.delay_s, got))
            out = bytearray()
            while self._inbox and self._inbox[0][0] <= now:
                out += self._inbox.popleft()[1]
            if out or now >= deadline:
                return bytes(out)
            head = self._inbox[0][0] if self._inbox else deadline
            wait = max(0.0, min(head, deadline) - now)
            got = self.inner.receive(min(wait, 0.002))
            if got:
                self._inbox.append((self._clock() + self.delay_s, got))

    def _close(self) -> None:
        with self._cv:
            self._cv.notify_all()
        self._writer.join(self.delay_s + 1.0)  # what was sent before close still goes out
        self.inner.close()
