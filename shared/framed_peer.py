"""Two small framed peers: N-finger exchanges over a real serial link, every slot verified.

One process plays haptic_pc (``--role haptic``: the handshake with its finger
offer, then report frames, each answered by a reply frame), the other vr_pc
(``--role display``: answers each report frame at once). Both use the pure
connection objects (:class:`protocol.HapticConnection`,
:class:`protocol.DisplayConnection`) for everything the bytes mean; this
module only moves bytes, reads the clock and checks the figures.

Finger i's beta in frame k is :func:`beta_for`, and the display's answer for
finger i is :func:`reply_for` of that finger and that beta: so a reply in the
wrong slot, or paired with the wrong report, is a mismatch, counted.

Schedules (``--schedule``):

* ``lockstep``: one report frame, wait for its reply, the next (the bench);
* ``mixed``: groups of ``--burst`` frames alternate between a burst (written
  back to back: the display, reading every ``--read-gap-ms``, gets several
  frames in one read) and a trickle (one byte every ``--trickle-ms``: frames
  split across reads). The display counts both kinds of read.

Against a real display (vr-pc, whose answers are its contact models', not
:func:`reply_for`), ``--replies FILE`` (haptic role) writes every reply
received, one JSON line each (``seq``, ``betas``, ``codes``: the command
bytes, finger 1 first), and checks only the pairing (each reply answers the
frame it names, with that frame's betas), not the codes.

Prints ``READY <port>`` once the port is open and one JSON line at the end.
Exit codes: 0 done, 1 a mismatch or lost frame, 2 bad arguments or port,
3 timeout, 4 the peer refused the finger count (or the link echoes).

    python -m shared.framed_peer --port /tmp/a --role display &
    python -m shared.framed_peer --port /tmp/b --role haptic --fingers 3 --frames 500
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import protocol
from protocol import (
    DisplayConnection,
    FingerAngle,
    FingersAgreed,
    FingersOffered,
    FrameReply,
    HapticConnection,
    LinkError,
    PeerStopped,
    PreContact,
    Reply,
    ReportFrame,
)

from .latency import percentile
from .link import DEFAULT_BAUD, Link, LinkLost, PortUnavailable, open_link

EXIT_OK, EXIT_MISMATCH, EXIT_USAGE, EXIT_TIMEOUT, EXIT_REFUSED = 0, 1, 2, 3, 4


def beta_for(frame: int, finger: int) -> int:
    """Finger ``finger``'s beta in frame ``frame`` (deg): walks all of 0..180 per finger."""
    return (frame * 7 + finger * 37) % 181


def reply_for(finger: int, beta: int) -> protocol.PreContact | protocol.Force:
    """The display's answer for ``finger`` whose report carried ``beta``."""
    if (beta + finger) % 2:
        return PreContact((beta + 11 * finger) % 51)
    return protocol.Force((beta + 17 * finger) % 101)


def _write(link: Link, data: bytes, gap_s: float = 0.0) -> None:
    if not gap_s:
        link.send_bytes(data)  # one write: a frame back to back on the wire
        return
    for b in data:
        link.send(b)
        time.sleep(gap_s)


def run_haptic(link: Link, args: argparse.Namespace) -> tuple[int, dict]:
    # the watchdog is the peer timeout: a loaded machine makes replies late, not wrong
    conn = HapticConnection(fingers=args.fingers, coding="decaff-a", watchdog_s=args.timeout)
    t0 = time.monotonic()
    deadline = t0 + args.timeout
    next_hello = 0.0
    while not conn.fingers_settled:
        now = time.monotonic()
        if now > deadline:
            return EXIT_TIMEOUT, {"error": f"no handshake within {args.timeout:g} s"}
        if conn.state is not protocol.ConnectionState.OPEN and now >= next_hello:
            _write(link, conn.hello(now))
            next_hello = now + 0.1
        events = conn.receive_data(link.receive(0.02), time.monotonic())
        events += conn.check(time.monotonic())
        _write(link, conn.data_to_send())
        for e in events:
            if isinstance(e, LinkError):
                return EXIT_REFUSED, {"error": e.reason}
            if isinstance(e, FingersAgreed) and e.fingers != args.fingers:
                return EXIT_REFUSED, {"error": e.message}
    record = open(args.replies, "x", encoding="ascii") if args.replies else None  # noqa: SIM115
    try:
        return _exchange_frames(link, args, conn, record)
    finally:
        if record is not None:
            record.close()


def _exchange_frames(link: Link, args: argparse.Namespace, conn: HapticConnection, record):
    mismatches = 0
    rtts: list[float] = []
    k = 0
    burst_reads = 0
    t_start = time.perf_counter()
    group = 0
    while k < args.frames:
        if args.schedule == "lockstep":
            size, gap = 1, 0.0
        else:
            size = min(args.burst, args.frames - k)
            gap = args.trickle_ms / 1e3 if group % 2 else 0.0
        group += 1
        sent = time.perf_counter()
        if args.fingers == 1:  # no frames: today's one-byte exchange
            wire = b"".join(
                conn.send(FingerAngle(beta_for(k + j, 0)), time.monotonic()) for j in range(size)
            )
        else:
            wire = b"".join(
                conn.send_frame([beta_for(k + j, i) for i in range(args.fingers)], time.monotonic())
                for j in range(size)
            )
        _write(link, wire, gap)
        got = 0
        wait_until = time.perf_counter() + args.timeout
        while got < size:
            left = wait_until - time.perf_counter()
            if left <= 0:
                return EXIT_TIMEOUT, {"error": f"no reply to frame {k + got} in {args.timeout:g} s"}
            data = link.receive(min(left, 0.5))
            if len(data) > 1:
                burst_reads += 1
            for e in conn.receive_data(data, time.monotonic()):
                if isinstance(e, Reply):
                    if record is None:
                        mismatches += e.command != reply_for(0, e.beta_deg)
                    else:
                        _record(record, None, (e.beta_deg,), (e.command,))
                    mismatches += e.beta_deg != beta_for(k + got, 0)
                    got += 1
                elif isinstance(e, FrameReply):
                    want = tuple(reply_for(i, b) for i, b in enumerate(e.betas_deg))
                    expect = tuple(beta_for(k + got, i) for i in range(args.fingers))
                    if record is None:
                        mismatches += e.commands != want
                    else:
                        _record(record, e.seq, e.betas_deg, e.commands)
                    mismatches += e.betas_deg != expect
                    got += 1
                elif isinstance(e, LinkError):
                    return EXIT_REFUSED, {"error": e.reason}
        rtts.append(time.perf_counter() - sent)
        k += size
    elapsed = time.perf_counter() - t_start
    _write(link, bytes((int(protocol.StatusCode.STOP),)))
    st = conn.stats
    summary = {
        "role": "haptic",
        "fingers": args.fingers,
        "frames": k,
        "mismatches": mismatches,
        "elapsed_s": elapsed,
        "frames_per_s": k / elapsed if elapsed > 0 else float("inf"),
        "rtt_ms_median": statistics.median(rtts) * 1e3,
        "rtt_ms_p99": percentile(rtts, 99) * 1e3,
        "frames_lost": st.frames_lost,
        "unpaired_replies": st.unpaired_replies,
        "stale_replies": st.stale_replies,
        "unanswered_dropped": st.unanswered_dropped,
        "invalid": st.invalid,
        "multi_byte_reads": burst_reads,
    }
    bad = mismatches or st.frames_lost or st.unpaired_replies or st.stale_replies
    return (EXIT_MISMATCH if bad else EXIT_OK), summary


def _record(fh, seq: int | None, betas, commands) -> None:
    codes = [protocol.encode_command(c) for c in commands]
    fh.write(json.dumps({"seq": seq, "betas": list(betas), "codes": codes}) + "\n")


def run_display(link: Link, args: argparse.Namespace) -> tuple[int, dict]:
    conn = DisplayConnection(fingers=args.fingers if args.fixed else None)
    frames = mismatches = split_reads = multi_frame_reads = reads = 0
    last_data = time.monotonic()
    refused = ""
    while True:
        data = link.receive(0.2)
        now = time.monotonic()
        if not data:
            if now - last_data > args.timeout:
                return EXIT_TIMEOUT, {"error": f"no bytes for {args.timeout:g} s"}
            continue
        last_data = now
        reads += 1
        events = conn.receive_data(data, now)
        while conn.buffered:
            events += conn.receive_data(b"", now)
        out = bytearray(conn.data_to_send())
        in_read = 0
        stopped = False
        for e in events:
            if isinstance(e, FingerAngle):
                in_read += 1
                frames += 1
                out += conn.send(reply_for(0, e.beta_deg))
            elif isinstance(e, ReportFrame):
                in_read += 1
                frames += 1
                betas = [b.beta_deg for b in e.betas]
                mismatches += any(b > 180 for b in betas)
                out += conn.send_frame([reply_for(i, b) for i, b in enumerate(betas)], e.seq)
            elif isinstance(e, FingersOffered) and not e.accepted:
                refused = e.message
            elif isinstance(e, PeerStopped):
                stopped = True
        multi_frame_reads += in_read >= 2
        split_reads += conn.in_frame
        _write(link, bytes(out))
        if stopped or refused:
            break
        if args.read_gap_ms:
            time.sleep(args.read_gap_ms / 1e3)
    st = conn.stats
    summary = {
        "role": "display",
        "fingers": conn.fingers,
        "frames": frames,
        "reads": reads,
        "split_reads": split_reads,
        "multi_frame_reads": multi_frame_reads,
        "frames_lost": st.frames_lost,
        "out_of_frame": st.out_of_frame,
        "invalid": st.invalid,
        "refused": refused,
    }
    if refused:
        return EXIT_REFUSED, summary
    return (EXIT_MISMATCH if mismatches or st.frames_lost else EXIT_OK), summary


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shared.framed_peer",
        description="N-finger framed exchanges between two processes, every slot verified.",
    )
    p.add_argument("--port", required=True, help="device path or pyserial URL")
    p.add_argument("--role", choices=("haptic", "display"), required=True)
    p.add_argument("--fingers", type=int, default=3, help="fingers 1..5 (display: see --fixed)")
    p.add_argument(
        "--fixed", action="store_true", help="display: show exactly --fingers (else follow)"
    )
    p.add_argument("--frames", type=int, default=500, help="haptic: frames to exchange")
    p.add_argument("--schedule", choices=("lockstep", "mixed"), default="lockstep")
    p.add_argument("--burst", type=int, default=4, help="mixed: frames per group")
    p.add_argument("--trickle-ms", type=float, default=2.0, help="mixed: gap between bytes, ms")
    p.add_argument("--read-gap-ms", type=float, default=0.0, help="display: pause between reads")
    p.add_argument("--baud", type=int, default=DEFAULT_BAUD, help="baud rate (default 9600)")
    p.add_argument("--pace", action="store_true", help="spend the real wire time per byte")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the peer")
    p.add_argument(
        "--replies",
        metavar="FILE",
        help="haptic: write each reply (seq, betas, codes) to FILE, one JSON line each, and "
        "check only the pairing (a real display answers with its own contact codes)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not 1 <= args.fingers <= protocol.MAX_FINGERS:
        print(f"error: --fingers must be in 1..{protocol.MAX_FINGERS}", file=sys.stderr)
        return EXIT_USAGE
    if args.frames < 1 or args.burst < 1:
        print("error: --frames and --burst must be at least 1", file=sys.stderr)
        return EXIT_USAGE
    if args.replies and (args.role != "haptic" or os.path.exists(args.replies)):
        why = "exists" if args.role == "haptic" else "is for --role haptic"
        print(f"error: --replies {args.replies} {why}", file=sys.stderr)
        return EXIT_USAGE
    try:
        link = open_link(args.port, args.baud, pace=args.pace)
    except (PortUnavailable, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"READY {args.port} role={args.role}", flush=True)
    try:
        run = run_haptic if args.role == "haptic" else run_display
        code, summary = run(link, args)
    except LinkLost as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_TIMEOUT
    finally:
        link.close()
    print(json.dumps(summary), flush=True)
    if "error" in summary:
        print(f"error: {summary['error']}", file=sys.stderr)
    return code


if __name__ == "__main__":
    raise SystemExit(main())
