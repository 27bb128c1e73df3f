"""The serial link: one byte at a time between haptic_pc and vr_pc.

Rules of this module: it moves raw bytes and counts them; it does not know
what they mean (that is :mod:`protocol`) nor which side it is on. Every
failure of the port surfaces as one of two exceptions:

* :class:`PortUnavailable` when a port cannot be opened (missing, busy, no
  permission) — the message names the port and the likely fix. Busy
  includes a device some other process holds open *without* a lock (a
  ``cat /dev/pts/5``, a terminal program): on Linux :func:`port_holders`
  finds it in ``/proc`` and the open is refused, naming its pid and
  command, because two readers of one tty split its bytes between them;
* :class:`LinkLost` when an open port goes away (socat killed, cable pulled,
  EIO) — never a raw ``OSError`` or ``SerialException`` traceback.

Transports: :func:`open_link` takes anything ``serial.serial_for_url``
takes (a device path such as ``/dev/ttyUSB0`` or ``/dev/pts/5``,
``socket://host:port``, ``spy:///dev/pts/5?file=log``, ``loop://``).
:func:`memory_link_pair` is the in-process test double. :class:`PacedLink`
spends the real wire time per byte, because ptys ignore the baud rate.
"""

from __future__ import annotations

import abc
import collections
import os
import re
import select
import threading
import time
from dataclasses import dataclass

from .spec import LINK

__all__ = [
    "BITS_PER_BYTE",
    "DEFAULT_BAUD",
    "Link",
    "LinkCounters",
    "LinkError",
    "LinkLost",
    "MemoryLink",
    "PacedLink",
    "PortUnavailable",
    "SerialLink",
    "memory_link_pair",
    "open_link",
    "port_holders",
    "wire_time_s",
]

#: 9600 baud, 8 data bits, no parity, 1 stop bit: the source's RS-232 setting.
DEFAULT_BAUD = LINK.baud
#: One start bit, 8 data bits, one stop bit.
BITS_PER_BYTE = LINK.bits_per_byte


def wire_time_s(baudrate: float, n_bytes: int = 1) -> float:
    """Seconds ``n_bytes`` take on an 8N1 wire at ``baudrate`` (1.04 ms at 9600)."""
    if baudrate <= 0:
        raise ValueError(f"baud rate must be positive, got {baudrate}")
    return n_bytes * BITS_PER_BYTE / baudrate


class LinkError(Exception):
    """Base class of link failures."""


class PortUnavailable(LinkError):
    """The port could not be opened. The message names the port and a fix."""


class LinkLost(LinkError):
    """An open link went away (peer gone, pty closed, I/O error)."""


@dataclass
class LinkCounters:
    """Raw byte counters of one end of a link."""

    bytes_sent: int = 0
    bytes_received: int = 0
    #: ``time.monotonic()`` of the last byte received, or None.
    last_receive_s: float | None = None

    def seconds_since_receive(self, now_s: float | None = None) -> float:
        if self.last_receive_s is None:
            return float("inf")
        return (time.monotonic() if now_s is None else now_s) - self.last_receive_s


class Link(abc.ABC):
    """One end of a byte link.

    ``send`` writes one byte; ``receive`` returns the bytes that have arrived
    (waiting at most ``timeout_s`` for the first one; 0 = do not wait). Both
    raise :class:`LinkLost` once the link is gone; after ``close`` they raise
    :class:`LinkLost` too.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self.counters = LinkCounters()
        self._closed = False

    def send(self, byte: int) -> None:
        """Send one byte (an int 0..255)."""
        if isinstance(byte, bool) or not isinstance(byte, int) or not 0 <= byte <= 255:
            raise ValueError(f"a byte must be an int in 0..255, got {byte!r}")
        if self._closed:
            raise LinkLost(f"{self.name}: link is closed")
        self._send(bytes((byte,)))
        self.counters.bytes_sent += 1

    def send_bytes(self, data: bytes) -> None:
        """Send ``data`` in one write (back to back on the wire, as from a UART's FIFO).

        A :class:`PacedLink` spends the wire time of all of ``data`` in one wait,
        so a frame's last byte arrives when the real wire would deliver it.
        """
        if not isinstance(data, (bytes, bytearray)):
            raise ValueError(f"data must be bytes, got {type(data).__name__}")
        if self._closed:
            raise LinkLost(f"{self.name}: link is closed")
        if data:
            self._send(bytes(data))
            self.counters.bytes_sent += len(data)

    def receive(self, timeout_s: float = 0.0) -> bytes:
        """All bytes received so far; waits up to ``timeout_s`` for the first."""
        if self._closed:
            raise LinkLost(f"{self.name}: link is closed")
        data = self._receive(timeout_s)
        if data:
            self.counters.bytes_received += len(data)
            self.counters.last_receive_s = time.monotonic()
        return data

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._close()

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}>"

    # -- hooks for transports ------------------------------------------------

    @abc.abstractmethod
    def _send(self, data: bytes) -> None: ...

    @abc.abstractmethod
    def _receive(self, timeout_s: float) -> bytes: ...

    @abc.abstractmethod
    def _close(self) -> None: ...


# -- pyserial --------------------------------------------------------------


class SerialLink(Link):
    """A link over a pyserial port (device path or URL)."""

    def __init__(self, port: str, baudrate: int = DEFAULT_BAUD) -> None:
        import serial  # lazy: the protocol and unit tests never need it

        super().__init__(port)
        self._serial_mod = serial
        try:
            self._port = serial.serial_for_url(
                port,
                baudrate=baudrate,
                bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE,
                stopbits=serial.STOPBITS_ONE,
                timeout=0,
                write_timeout=2.0,
                exclusive=True if not _is_url(port) else None,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise PortUnavailable(_explain_open_failure(port, exc)) from exc
        if not _is_url(port):
            # pyserial's lock only keeps out programs that lock too: a `cat` or
            # a terminal program holding the device would silently take bytes.
            holders = port_holders(port)
            if holders:
                self._port.close()
                raise PortUnavailable(_explain_holders(port, holders))
        self.baudrate = baudrate
        try:
            self._fd: int | None = self._port.fileno()
        except Exception:  # noqa: BLE001 - URL transports without a file descriptor
            self._fd = None

    def _send(self, data: bytes) -> None:
        try:
            self._port.write(data)
        except (self._serial_mod.SerialException, OSError) as exc:
            raise LinkLost(
                f"{self.name}: write failed ({exc}); is the peer or socat gone?"
            ) from exc

    def _receive(self, timeout_s: float) -> bytes:
        try:
            waiting = self._port.in_waiting
            if waiting:
                return self._port.read(waiting)
            if timeout_s <= 0:
                return b""
            if self._fd is not None:
                # select() on the fd: changing pyserial's timeout would
                # reconfigure the port (tcsetattr) on every call.
                ready, _, _ = select.select([self._fd], [], [], timeout_s)
                if not ready:
                    return b""
                waiting = self._port.in_waiting
                if not waiting:
                    raise LinkLost(f"{self.name}: port readable but returned no data (peer gone?)")
                return self._port.read(waiting)
            self._port.timeout = timeout_s
            try:
                first = self._port.read(1)
            finally:
                self._port.timeout = 0
            if not first:
                return b""
            more = self._port.in_waiting
            return first + (self._port.read(more) if more else b"")
        except (self._serial_mod.SerialException, OSError, TypeError, ValueError) as exc:
            # pyserial raises SerialException("device reports readiness to read
            # but returned no data") when the pty's other side is gone; a closed
            # fd surfaces as ValueError/TypeError inside select().
            raise LinkLost(f"{self.name}: read failed ({exc}); is the peer or socat gone?") from exc

    def _close(self) -> None:
        try:
            self._port.close()
        except Exception:  # noqa: BLE001 - closing a dead port must not raise
            pass


def port_holders(path: str, proc: str = "/proc") -> list[tuple[int, str]]:
    """Other processes holding the device at ``path`` open, as ``(pid, command)``.

    Linux only (reads ``/proc/*/fd``; elsewhere, or for processes this user
    may not inspect, nothing is reported). This process is left out, and so
    is whoever holds the master side of a pty (socat: it owns the cable, and
    keeps the slave open itself): ``/proc/PID/fdinfo`` of a ``/dev/ptmx``
    descriptor names its pty by ``tty-index``.
    """
    try:
        real = os.path.realpath(path)
        pids = sorted(int(d) for d in os.listdir(proc) if d.isdigit())
    except OSError:
        return []
    m = re.fullmatch(r"/dev/pts/(\d+)", real)
    pty_index = m.group(1) if m else None
    me = os.getpid()
    found: list[tuple[int, str]] = []
    for pid in pids:
        if pid == me:
            continue
        fd_dir = f"{proc}/{pid}/fd"
        try:
            fds = os.listdir(fd_dir)
        except OSError:  # gone, or not ours to inspect
            continue
        holds = master = False
        for fd in fds:
            try:
                target = os.readlink(f"{fd_dir}/{fd}")
            except OSError:
                continue
            if target == real:
                holds = True
            elif pty_index is not None and target in ("/dev/ptmx", "/dev/pts/ptmx"):
                index = _tty_index(f"{proc}/{pid}/fdinfo/{fd}")
                master = master or index is None or index == pty_index
        if holds and not master:
            found.append((pid, _command(proc, pid)))
    return found


def _tty_index(fdinfo: str) -> str | None:
    try:
        with open(fdinfo) as fh:
            for line in fh:
                if line.startswith("tty-index:"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None  # an older kernel: any pty master counts as the cable's owner


def _command(proc: str, pid: int) -> str:
    try:
        with open(f"{proc}/{pid}/cmdline", "rb") as fh:
            text = fh.read().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        text = ""
    if not text:
        try:
            with open(f"{proc}/{pid}/comm") as fh:
                text = fh.read().strip()
        except OSError:
            text = "?"
    return text if len(text) <= 160 else text[:157] + "..."


def _explain_holders(port: str, holders: list[tuple[int, str]]) -> str:
    who = ", ".join(f"pid {pid} ({cmd})" for pid, cmd in holders)
    return (
        f"cannot open serial port {port!r}: the port is busy: held open without a lock by "
        f"{who}; it would take bytes meant for this program. Stop it (kill "
        f"{' '.join(str(pid) for pid, _ in holders)}) and try again"
    )


def _is_url(port: str) -> bool:
    return "://" in port


def _explain_open_failure(port: str, exc: BaseException) -> str:
    text = str(exc)
    if "No such file" in text or ("could not open port" in text and "2]" in text):
        hint = (
            "the port does not exist. For a virtual pair start `decaff-cable A B` "
            "(in a clone also `tools/socat_pair.sh A B`) and pass one of the printed "
            "paths; for a "
            "USB adapter check `ls /dev/ttyUSB* /dev/ttyS*`"
        )
    elif "busy" in text.lower() or "exclusive" in text.lower() or "Resource temporarily" in text:
        hint = "the port is busy: another program has it open (close it, or check `fuser PORT`)"
    elif "Permission denied" in text:
        hint = "permission denied: run as root or add your user to the `dialout` group"
    elif _is_url(port):
        hint = "check the URL scheme (pyserial knows loop://, socket://, spy://, rfc2217://)"
    else:
        hint = "check the path and that nothing else holds the port"
    return f"cannot open serial port {port!r}: {hint} ({text})"


def open_link(
    port: str, baudrate: int = DEFAULT_BAUD, *, pace: bool = False, pace_lead_s: float = 0.0
) -> Link:
    """Open ``port`` (device path or pyserial URL) at ``baudrate``, 8N1.

    With ``pace=True`` the link spends the real wire time per byte (see
    :class:`PacedLink`); ptys and sockets otherwise move bytes as fast as the
    OS does, whatever the baud rate.
    """
    link: Link = SerialLink(port, baudrate)
    return PacedLink(link, baudrate, pace_lead_s) if pace else link


# -- in-memory pair (the unit-test double) ---------------------------------


class _Pipe:
    def __init__(self) -> None:
        self.queue: collections.deque[int] = collections.deque()
        self.cond = threading.Condition()
        self.closed = False


class MemoryLink(Link):
    """One end of an in-process link pair.

    What it does not model: wire time (bytes arrive instantly), the baud
    rate, the input flush pyserial does on ``open()``, and electrical noise.
    Use :class:`PacedLink` around it for wire time, and socat ptys for real
    OS behaviour.
    """

    def __init__(self, name: str, tx: _Pipe, rx: _Pipe) -> None:
        super().__init__(name)
        self._tx = tx
        self._rx = rx

    def _send(self, data: bytes) -> None:
        with self._tx.cond:
            if self._tx.closed:
                raise LinkLost(f"{self.name}: peer closed")
            self._tx.queue.extend(data)
            self._tx.cond.notify_all()

    def _receive(self, timeout_s: float) -> bytes:
        with self._rx.cond:
            if not self._rx.queue and timeout_s > 0 and not self._rx.closed:
                self._rx.cond.wait_for(lambda: self._rx.queue or self._rx.closed, timeout_s)
            if self._rx.queue:
                data = bytes(self._rx.queue)
                self._rx.queue.clear()
                return data
            if self._rx.closed:
                raise LinkLost(f"{self.name}: peer closed")
            return b""

    def _close(self) -> None:
        for pipe in (self._tx, self._rx):
            with pipe.cond:
                pipe.closed = True
                pipe.cond.notify_all()


def memory_link_pair(names: tuple[str, str] = ("mem-a", "mem-b")) -> tuple[MemoryLink, MemoryLink]:
    """Two connected in-memory links: what one sends, the other receives."""
    ab, ba = _Pipe(), _Pipe()
    return MemoryLink(names[0], ab, ba), MemoryLink(names[1], ba, ab)


# -- wire-time pacing ------------------------------------------------------


class PacedLink(Link):
    """Wraps a link so each byte spends its real wire time (10 bits / baud).

    A byte handed to ``send`` is written to the inner link when it would have
    finished crossing an 8N1 wire that was idle or busy with the previous
    byte: back-to-back sends are spaced by 1.04 ms at 9600 baud, and ``send``
    blocks for that time (a UART with a one-byte buffer). Receiving is not
    delayed again (the sender already paid).

    ``lead_s`` compensates a medium that has latency of its own: a socat pty
    hop takes about 0.07 ms (two process wake-ups), which a real wire does
    not add on top of its bit time. With ``lead_s`` set to the medium's
    measured one-way transit, the byte is written that much before the end
    of its wire time, so it *arrives* when the real wire would deliver it.
    The default 0 never delivers early. Waiting is ``time.sleep`` for
    the bulk and a short spin for the last 0.5 ms (sleep overshoots by
    50-100 us here).
    """

    def __init__(self, inner: Link, baudrate: float = DEFAULT_BAUD, lead_s: float = 0.0) -> None:
        super().__init__(f"paced({inner.name}@{baudrate:g})")
        self.inner = inner
        self.baudrate = baudrate
        self.byte_time_s = wire_time_s(baudrate)
        if not 0.0 <= lead_s < self.byte_time_s:
            raise ValueError(f"lead_s must be in [0, {self.byte_time_s:g}) s, got {lead_s!r}")
        self.lead_s = lead_s
        self._wire_free_s = 0.0

    def _send(self, data: bytes) -> None:
        now = time.perf_counter()
        done = max(now, self._wire_free_s) + self.byte_time_s * len(data)
        _sleep_until(done - self.lead_s)
        for b in data:
            self.inner.send(b)
        self._wire_free_s = done

    def _receive(self, timeout_s: float) -> bytes:
        return self.inner.receive(timeout_s)

    def _close(self) -> None:
        self.inner.close()


def _sleep_until(deadline_s: float, spin_s: float = 5e-4) -> None:
    while True:
        left = deadline_s - time.perf_counter()
        if left <= 0:
            return
        if left > spin_s:
            time.sleep(left - spin_s)
