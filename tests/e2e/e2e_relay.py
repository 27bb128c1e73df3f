"""A fault-injecting relay: a real process between vr-pc's pty pair and haptic-pc's.

Run as a script, never imported by the tests::

    python tests/e2e/e2e_relay.py --display A --device B [--flood-s 5] [--seed 26]

It opens two ptys itself (``os.open`` + raw mode), each the far end of one
socat pair: ``--display`` leads to vr-pc, ``--device`` to haptic-pc. Every
byte is forwarded as it arrives, both ways, so the two programs talk as over
one cable (one more pty hop, about 0.1 ms). On a signal it injects, toward
haptic-pc, as if from the display's side of the cable:

* ``SIGUSR1``: one ``HELLO`` byte (a stray byte on the line mid-session);
* ``SIGUSR2``: a flood of bytes invalid in the command direction, for
  ``--flood-s`` seconds, written in 4096-byte chunks as fast as the pty takes
  them (the forwarded bytes go in between, in order).

Lines on stdout: ``READY relay``, ``HELLO t=...``, ``FLOOD start t=...`` and
``FLOOD end ...`` (monotonic s), and at SIGTERM one JSON line of counts.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import select
import signal
import threading
import time
import tty

import protocol
from protocol import StatusCode

INVALID = bytes(b for b in range(256) if isinstance(protocol.decode_command(b), protocol.Invalid))


def _write_all(fd: int, data: bytes, lock: threading.Lock) -> None:
    view = memoryview(data)
    while view:
        with lock:  # one writer at a time: a flood chunk and a forwarded reply never mix
            n = os.write(fd, view)
        view = view[n:]


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--display", required=True, help="the pty leading to vr-pc")
    p.add_argument("--device", required=True, help="the pty leading to haptic-pc")
    p.add_argument("--flood-s", type=float, default=5.0)
    p.add_argument("--seed", type=int, default=26)
    args = p.parse_args()
    fds = {}
    for name in ("display", "device"):
        fd = os.open(getattr(args, name), os.O_RDWR | os.O_NOCTTY)
        tty.setraw(fd)
        fds[name] = fd
    disp, dev = fds["display"], fds["device"]
    locks = {disp: threading.Lock(), dev: threading.Lock()}
    counts = {"to_device": 0, "to_display": 0, "hellos": 0, "flood_bytes": 0, "flood_s": 0.0}
    hello_now = threading.Event()
    stop = threading.Event()
    rng = random.Random(args.seed)
    noise = bytes(rng.choice(INVALID) for _ in range(1 << 16))

    def flood() -> None:
        t0 = time.monotonic()
        print(f"FLOOD start t={t0:.6f}", flush=True)
        i = 0
        while time.monotonic() - t0 < args.flood_s and not stop.is_set():
            chunk = noise[i : i + 4096]
            i = (i + 4096) % len(noise)
            _write_all(dev, chunk, locks[dev])
            counts["flood_bytes"] += len(chunk)
        counts["flood_s"] = time.monotonic() - t0
        print(f"FLOOD end bytes={counts['flood_bytes']} s={counts['flood_s']:.3f}", flush=True)

    signal.signal(signal.SIGUSR1, lambda *_: hello_now.set())
    signal.signal(
        signal.SIGUSR2, lambda *_: threading.Thread(target=flood, daemon=True).start()
    )
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    print("READY relay", flush=True)
    while not stop.is_set():
        if hello_now.is_set():
            hello_now.clear()
            _write_all(dev, bytes([int(StatusCode.HELLO)]), locks[dev])
            counts["hellos"] += 1
            print(f"HELLO t={time.monotonic():.6f}", flush=True)
        try:
            ready, _, _ = select.select([disp, dev], [], [], 0.05)
        except InterruptedError:
            continue
        for fd in ready:
            try:
                data = os.read(fd, 65536)
            except OSError:
                stop.set()
                break
            if fd == disp:
                _write_all(dev, data, locks[dev])
                counts["to_device"] += len(data)
            else:
                _write_all(disp, data, locks[disp])
                counts["to_display"] += len(data)
    print(json.dumps(counts), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
