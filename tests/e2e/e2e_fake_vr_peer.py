"""A fake vr_pc for fault injection: a real process on a real pty that answers badly.

Run as a script (``python tests/e2e/e2e_fake_vr_peer.py --port A --mode M``),
never imported by the tests. It acknowledges haptic_pc's ``HELLO`` (so the
handshake completes), then answers every finger angle it receives with a
burst of bytes that are *invalid in the command direction*:

* first every invalid command value once, in order (so each one is seen),
* then random invalid values (seeded), ``--burst`` per received angle.

``--mode invalid-only`` sends nothing else. ``--mode alpha-then-invalid``
sends the valid pre-contact code alpha = 50 ("nothing in range") before each
burst, so haptic_pc arms and runs in free motion while the invalid bytes
arrive.

It stops at haptic_pc's ``STOP``, when the link goes, or after ``--timeout``
seconds, and prints one JSON line: bytes sent by kind and by value.
"""

from __future__ import annotations

import argparse
import collections
import json
import random
import sys
import time

import protocol
from protocol import StatusCode
from shared.link import LinkLost, open_link

INVALID_COMMANDS = [
    b for b in range(256) if isinstance(protocol.decode_command(b), protocol.Invalid)
]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--port", required=True)
    p.add_argument("--mode", choices=("invalid-only", "alpha-then-invalid"), required=True)
    p.add_argument("--burst", type=int, default=8)
    p.add_argument("--seed", type=int, default=6)
    p.add_argument("--timeout", type=float, default=30.0)
    args = p.parse_args(argv)
    rng = random.Random(args.seed)
    link = open_link(args.port)
    print(f"READY fake-vr port={args.port}", flush=True)
    pending = list(INVALID_COMMANDS)  # every value once, then random ones
    invalid_by_byte: collections.Counter[int] = collections.Counter()
    valid_sent = 0
    betas = hellos = 0
    stopped = False
    deadline = time.monotonic() + args.timeout
    try:
        while time.monotonic() < deadline and not stopped:
            for byte in link.receive(0.05):
                if byte == StatusCode.HELLO:
                    hellos += 1
                    link.send(int(StatusCode.HELLO_ACK))
                elif byte == StatusCode.STOP:
                    stopped = True
                elif byte <= protocol.BETA_MAX_DEG:
                    betas += 1
                    if args.mode == "alpha-then-invalid":
                        link.send(protocol.ALPHA_MAX_DEG)
                        valid_sent += 1
                    for _ in range(args.burst):
                        b = pending.pop(0) if pending else rng.choice(INVALID_COMMANDS)
                        link.send(b)
                        invalid_by_byte[b] += 1
    except LinkLost:
        pass
    finally:
        link.close()
    print(
        json.dumps(
            {
                "betas_received": betas,
                "hellos_received": hellos,
                "stop_received": stopped,
                "valid_sent": valid_sent,
                "invalid_sent": sum(invalid_by_byte.values()),
                "invalid_by_byte": {str(k): v for k, v in sorted(invalid_by_byte.items())},
                "every_invalid_value_sent": not pending,
            }
        ),
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
