"""A scripted haptic_pc of a mechanism, for talking to a real ``vr-pc --mechanism``.

Run as a script (``python tests/vr_pc/vr_mechanism_peer.py --port B --mechanism rrr
--from 40,-20,0 --to 40,-40,0 --frames 60``), never imported by the tests. It
handshakes with ``HapticConnection(mechanism=M, coding=C)``, waits for the
mechanism answer, then sends ``--frames`` report frames of joint positions
walking from ``--from`` to ``--to`` (mm for prismatic joints, deg for revolute
ones; ``--hold`` more frames at the end), one at a time: each is written
(whole, or ``--trickle``: one byte per write), and its reply frame awaited
(paired by the connection) before the next, for at most ``--reply-timeout``
seconds (then the frame counts as missing and the next one goes out). Each reply is one JSON line in
``--replies``: the frame's index, the positions sent (SI), the reply's bytes.

It prints one JSON line at the end: what was agreed (or the refusal), frames
sent, replies paired, stale and unpaired replies, and the exit is 0 when
every frame got its reply (3 when the mechanism was refused, 1 otherwise).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import protocol
from protocol import FingersAgreed, FrameReply, MechanismRefused
from shared.endpoint import Endpoint, HandshakeRefused
from shared.link import open_link


def _values(text: str, mech: str) -> tuple[float, ...]:
    codes = protocol.joint_codes(mech)
    vals = [float(v) for v in text.split(",")]
    if len(vals) != len(codes):
        raise SystemExit(f"{mech} takes {len(codes)} value(s), got {text!r}")
    return tuple(
        1e-3 * v if c.unit == "m" else math.radians(v) for c, v in zip(codes, vals, strict=True)
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--port", required=True)
    p.add_argument("--mechanism", required=True)
    p.add_argument("--coding", default="decaff-a", choices=("decaff-a", "decaff-b", "either"))
    p.add_argument("--from", dest="start", required=True)
    p.add_argument("--to", dest="end", required=True)
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--hold", type=int, default=0)
    p.add_argument("--period", type=float, default=0.0, help="s between frames")
    p.add_argument("--trickle", action="store_true", help="one byte per write")
    p.add_argument("--replies")
    p.add_argument("--timeout", type=float, default=20.0)
    p.add_argument(
        "--reply-timeout",
        type=float,
        default=0.2,
        help="s to wait for each reply, then go on (below haptic_pc's 0.25 s watchdog: "
        "there the first reply after a longer silence is stale)",
    )
    a = p.parse_args(argv)
    mech = a.mechanism
    q0, q1 = _values(a.start, mech), _values(a.end, mech)
    coding = None if a.coding == "either" else a.coding
    link = open_link(a.port)
    ep = Endpoint(link, protocol.HapticConnection(coding=coding, mechanism=mech))
    conn = ep.connection
    deadline = time.monotonic() + a.timeout
    summary: dict = {"mechanism": mech, "agreed": None, "refused": None}
    try:
        events = ep.initiate_handshake(timeout_s=a.timeout)
    except HandshakeRefused as exc:  # the refusal arrived with the acknowledge
        summary["refused"] = str(exc)
        events = []
    while summary["agreed"] is None and summary["refused"] is None:
        for ev in events:
            if isinstance(ev, MechanismRefused):
                summary["refused"] = ev.reason
            elif isinstance(ev, FingersAgreed):
                summary["agreed"] = conn.mechanism
        if summary["agreed"] is None and summary["refused"] is None:
            assert time.monotonic() < deadline, "no answer to the mechanism offer"
            events = ep.poll(0.05) + conn.check(ep.now())
    if summary["refused"] is not None:
        print(json.dumps(summary), flush=True)
        link.close()
        return 3
    out = open(a.replies, "w") if a.replies else None  # noqa: SIM115
    sent = paired = missing = 0
    n = a.frames + a.hold
    for k in range(n):
        f = min(1.0, k / max(1, a.frames - 1))
        q = tuple(x0 + (x1 - x0) * f for x0, x1 in zip(q0, q1, strict=True))
        data = conn.send_frame(protocol.encode_positions(mech, q), ep.now())
        if a.trickle:
            for b in data:
                link.send(b)
                time.sleep(0.002)
        else:
            link.send_bytes(data)
        sent += 1
        got = None
        wait_until = min(deadline, time.monotonic() + a.reply_timeout)
        while got is None and time.monotonic() < wait_until:
            for ev in ep.poll(0.01):
                if isinstance(ev, FrameReply):
                    got = ev
        if got is None:
            missing += 1
            if time.monotonic() >= deadline:
                break
            continue
        paired += 1
        if out is not None:
            codes = [protocol.encode_command(c) for c in got.commands]
            out.write(json.dumps({"k": k, "q": q, "codes": codes}) + "\n")
        if a.period > 0:
            time.sleep(a.period)
    if out is not None:
        out.close()
    link.send(int(protocol.StatusCode.STOP))
    st = conn.stats
    summary.update(
        frames=sent,
        replies=paired,
        missing=missing,
        stale=st.stale_replies,
        unpaired=st.unpaired_replies,
        invalid=st.invalid,
    )
    print(json.dumps(summary), flush=True)
    link.close()
    return 0 if paired == n else 1


if __name__ == "__main__":
    sys.exit(main())
