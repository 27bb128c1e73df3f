"""What the responder thread hands the renderer: the link's status and the recent trace.

Rules of this module: no pyglet, no port. :class:`LinkStatus` is a frozen
snapshot; :class:`Trace` is written by the responder thread and read by the
renderer under a lock.
"""

from __future__ import annotations

import collections
import math
import threading
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class LinkStatus:
    """What the responder knows about the link, for the readout."""

    port: str = ""
    #: A HELLO has been received and answered.
    handshaken: bool = False
    #: The peer sent STOP (and no beta since).
    peer_stopped: bool = False
    #: Why the link failed, or None while it is up.
    lost: str | None = None
    seconds_since_byte: float = math.inf
    betas: int = 0
    invalid: int = 0
    exchange_hz: float = 0.0
    latency_median_s: float | None = None
    latency_p99_s: float | None = None
    haptic_mode: str | None = None
    #: vr_pc's own watchdog: no valid byte from haptic_pc for longer than its limit.
    peer_silent: bool = False
    #: Why the link cannot go on (echo, refused coding), or None.
    link_error: str | None = None
    #: haptic_pc's controller announced force codes only (traditional): no
    #: pre-contact coding is in use, whatever vr_pc's own coding setting.
    peer_force_only: bool = False
    #: The exchange period haptic_pc announced in the handshake, ms (None: none).
    peer_period_ms: int | None = None

    #: Seconds without a byte after which the link is shown as stale.
    STALE_S = 0.5


@dataclass(frozen=True, slots=True)
class TraceBucket:
    """Min and max of beta and F% over one time bucket of a :class:`Trace`."""

    index: int
    beta_min: float
    beta_max: float
    force_min: float
    force_max: float


class Trace:
    """The last ``span_s`` seconds of (beta, F%), as min/max per time bucket.

    Written by the responder thread (:meth:`add`, O(1), a few hundred ns),
    read by the renderer (:meth:`window`). The span is cut into ``buckets``
    equal slices and each keeps the min and max of what arrived in it, like
    an oscilloscope's peak-detect mode: a one-sample force spike stays
    visible however fast the peer exchanges, and the renderer's cost does not
    grow with the exchange rate.
    """

    def __init__(self, span_s: float = 5.0, buckets: int = 400) -> None:
        if span_s <= 0 or buckets < 2:
            raise ValueError("a trace needs span_s > 0 and at least 2 buckets")
        self.span_s = span_s
        self.buckets = buckets
        self.bucket_s = span_s / buckets
        self._data: collections.deque[list[float]] = collections.deque(maxlen=buckets + 2)
        self._lock = threading.Lock()
        self.samples = 0

    def add(self, t_s: float, beta_deg: float, force_percent: float) -> None:
        idx = int(t_s // self.bucket_s)
        with self._lock:
            self.samples += 1
            if self._data and self._data[-1][0] == idx:
                b = self._data[-1]
                if beta_deg < b[1]:
                    b[1] = beta_deg
                if beta_deg > b[2]:
                    b[2] = beta_deg
                if force_percent < b[3]:
                    b[3] = force_percent
                if force_percent > b[4]:
                    b[4] = force_percent
            elif not self._data or idx > self._data[-1][0]:
                self._data.append([idx, beta_deg, beta_deg, force_percent, force_percent])
            # a sample older than the newest bucket (clock went back) is dropped

    def window(self, now_s: float) -> list[TraceBucket]:
        """Buckets within ``span_s`` before ``now_s``, oldest first."""
        lo = int((now_s - self.span_s) // self.bucket_s)
        with self._lock:
            rows = [list(r) for r in self._data if r[0] >= lo]
        return [TraceBucket(int(r[0]), r[1], r[2], r[3], r[4]) for r in rows]
