"""vr_pc's reply latency over a socat pty pair while it renders at 60 fps.

A real ``vr-pc`` process (``--headless``: EGL, drawing the full scene at
``--fps``) answers on one end of a socat pair; this script plays haptic_pc on
the other end: the HELLO handshake, then ``--count`` finger angles sweeping
through the surface (30..80 deg and back, surface at 60 deg, K = 7142 N/m,
B = 0 so every reply is predictable), one every ``--interval-ms``. For each it
times write-beta -> reply-read (the round trip as haptic_pc sees it) and
checks the reply byte against the contact model. The same run without a
window (``--no-window``) is the baseline, so the cost of rendering shows.

Goals (issue 5): round-trip median <= 0.3 ms and p99 <= 2 ms while
rendering at 60 fps. The pty moves bytes in microseconds whatever the baud
rate, so this measures vr_pc and the OS, not a 9600-baud wire (which would add
2.08 ms per exchange: see ``bench/link_throughput.py``).

    python bench/vr_reply_latency.py [--count 5000] [--interval-ms 2] [--fps 60]

Prints a table and writes ``out/bench/vr_reply_latency.json`` and ``.md``.
Exits 1 on a wrong or missing reply (and, with ``--strict``, on a missed goal).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "out" / "bench"
sys.path.insert(0, str(REPO))

import protocol  # noqa: E402
from shared.endpoint import Endpoint, HandshakeTimeout  # noqa: E402
from shared.latency import percentile  # noqa: E402
from shared.link import open_link  # noqa: E402
from vr_pc.contact_model import ContactModel, ContactParams, Surface  # noqa: E402

SURFACE = Surface(60.0, 7142.0, 0.0)
#: SCHED_FIFO priority for socat (the "cable"); 0 = normal. Set from --socat-priority.
SOCAT_PRIORITY = [0]
GOAL_MEDIAN_MS = 0.3
GOAL_P99_MS = 2.0


def _sweep(n: int) -> list[int]:
    lo, hi = 30, 80
    period = 2 * (hi - lo)
    return [lo + (i % period if i % period <= hi - lo else period - i % period) for i in range(n)]


CONFIGS = {
    # name: (vr-pc flags, description)
    "headless": (
        ["--headless"],
        "headless EGL at --fps; responder SCHED_FIFO (the default, when permitted)",
    ),
    "headless-normal": (
        ["--headless", "--no-realtime"],
        "headless EGL at --fps; responder at normal priority",
    ),
    "none": (["--no-window"], "no window (the serial side alone)"),
    "floor": ([], "not vr-pc: a 20-line select/read/write responder, the machine's floor"),
    "floor-load": (
        [],
        "the floor responder beside a separate process that spins 2.5 ms of every 16.7 ms "
        "(the CPU vr-pc spends drawing at 60 fps), to show what any such load costs here",
    ),
}

#: A stand-in for the drawing load, in its own process (no GIL shared).
BURNER = r"""
import time
nxt = time.perf_counter()
while True:
    t = time.perf_counter()
    while time.perf_counter() - t < 0.0025:
        pass
    nxt += 1 / 60
    time.sleep(max(0.0, nxt - time.perf_counter()))
"""

#: The floor: the same replies from the least Python can do (no threads, no
#: pyserial, no window), so a slow spell of the machine shows as such.
FLOOR = r"""
import os, select, sys, termios, tty
from vr_pc.contact_model import ContactModel, ContactParams, Surface
fd = os.open(sys.argv[1], os.O_RDWR | os.O_NOCTTY)
tty.setraw(fd)
termios.tcflush(fd, termios.TCIFLUSH)
model = ContactModel(Surface(60.0, 7142.0, 0.0), ContactParams())
HELLO, HELLO_ACK = 0xF0, 0xF1
print("READY floor", flush=True)
while True:
    r, _, _ = select.select([fd], [], [], 1.0)
    if not r:
        continue
    data = os.read(fd, 64)
    if not data:
        break
    if HELLO in data:  # the handshake: the least a display must answer
        os.write(fd, bytes([HELLO_ACK]))
    out = bytes(x for x in (model.respond(b, 0.0) for b in data) if x is not None)
    if out:
        os.write(fd, out)
"""


def one_run(config: str, count: int, interval_s: float, fps: float, tmp: Path, i: int) -> dict:
    a, b = str(tmp / f"{config}-{i}-a"), str(tmp / f"{config}-{i}-b")
    chrt = ["chrt", "-f", str(SOCAT_PRIORITY[0])] if SOCAT_PRIORITY[0] else []
    socat = subprocess.Popen(
        [*chrt, "bash", str(REPO / "tools" / "socat_pair.sh"), a, b],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    vr = None
    burner = None
    stats_path = tmp / f"{config}-{i}-stats.json"
    err_path = tmp / f"{config}-{i}-vr.err"
    try:
        assert socat.stdout is not None and socat.stdout.readline().startswith("PAIR")
        if config == "floor-load":
            burner = subprocess.Popen(
                [sys.executable, "-c", BURNER], start_new_session=True,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            )  # fmt: skip
        if config.startswith("floor"):
            cmd = [sys.executable, "-c", FLOOR, a]
        else:
            cmd = [sys.executable, "-m", "vr_pc", "--port", a, "--surface", "60",
                   "--stiffness", "7142", "--damping", "0", "--stats-json", str(stats_path),
                   *CONFIGS[config][0], "--fps", str(fps)]  # fmt: skip
        with open(err_path, "wb") as err:
            vr = subprocess.Popen(
                cmd, stdout=subprocess.PIPE, stderr=err, text=True, cwd=REPO,
                start_new_session=True,
            )  # fmt: skip
        assert vr.stdout is not None
        ready = vr.stdout.readline()
        if not ready.startswith("READY"):
            tail = err_path.read_text().strip().splitlines()[-1:] or ["no output"]
            return failed_run(config, f"the responder did not start ({tail[0]})")
        link = open_link(b)
        ep = Endpoint(link, protocol.decode_command, auto_ack=False)
        # a responder starved by a loaded machine may answer late: wait longer, then
        # say so in the row instead of dying
        for attempt in range(1, HANDSHAKE_TRIES + 1):
            try:
                ep.initiate_handshake(timeout_s=HANDSHAKE_WAIT_S)
                break
            except HandshakeTimeout:
                if attempt == HANDSHAKE_TRIES:
                    link.close()
                    return failed_run(
                        config,
                        f"no HELLO_ACK in {HANDSHAKE_TRIES} tries of {HANDSHAKE_WAIT_S:g} s",
                    )
        time.sleep(0.5)  # let the window settle into its frame rate
        model = ContactModel(SURFACE, ContactParams())
        rtts: list[float] = []
        mismatches = 0
        timeouts = 0
        betas = _sweep(count)
        next_t = time.perf_counter()
        for beta in betas:
            expected = model.update(beta, 0.0).reply_byte
            t0 = time.perf_counter()
            link.send(beta)
            data = link.receive(0.5)
            t1 = time.perf_counter()
            if not data:
                timeouts += 1
                continue
            rtts.append(t1 - t0)
            if data[-1] != expected or len(data) != 1:
                mismatches += 1
            next_t += interval_s
            delay = next_t - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        link.close()
        vr.send_signal(signal.SIGTERM)
        vr.wait(10)
        if config.startswith("floor"):
            vr_stats = {"fps": 0.0, "reply_latency": {"median_s": None, "p99_s": None}}
        else:
            vr_stats = json.loads(stats_path.read_text())
        return {
            "config": config,
            "rtt_ms": [r * 1e3 for r in rtts],
            "fps": vr_stats.get("fps") or 0.0,
            "internal_median_ms": (vr_stats["reply_latency"]["median_s"] or 0) * 1e3,
            "internal_p99_ms": (vr_stats["reply_latency"]["p99_s"] or 0) * 1e3,
            "scheduling": _scheduling(err_path.read_text()),
            "mismatches": mismatches,
            "timeouts": timeouts,
        }
    finally:
        if burner is not None:
            os.killpg(burner.pid, signal.SIGKILL)
            burner.wait(5)
        if vr is not None and vr.poll() is None:
            os.killpg(vr.pid, signal.SIGKILL)
            vr.wait(5)
        os.killpg(socat.pid, signal.SIGTERM)
        socat.wait(5)


#: handshake tries with a slow responder, and how long each waits for HELLO_ACK
HANDSHAKE_TRIES, HANDSHAKE_WAIT_S = 3, 10.0


def failed_run(config: str, why: str) -> dict:
    """A run that measured nothing: its row says why (a benchmark reports, it does not die)."""
    return {"config": config, "error": why, "rtt_ms": [], "fps": 0.0, "internal_median_ms": 0.0,
            "internal_p99_ms": 0.0, "scheduling": "", "mismatches": 0, "timeouts": 0}  # fmt: skip


def _scheduling(stderr: str) -> str:
    lines = [ln.split(": ", 1)[1] for ln in stderr.splitlines() if "scheduling:" in ln
             or "drawing thread:" in ln]  # fmt: skip
    return "; ".join(lines)


def summarize(config: str, runs: list[dict], count: int, interval_s: float, fps: float) -> dict:
    failed = [r["error"] for r in runs if "error" in r]
    runs = [r for r in runs if "error" not in r and r["rtt_ms"]]
    if not runs:
        return {"config": config, "description": CONFIGS[config][1], "runs": 0,
                "failed_runs": failed, "exchanges_per_run": count, "mismatches": 0,
                "timeouts": 0}  # fmt: skip
    ms = [x for r in runs for x in r["rtt_ms"]]
    return {
        "config": config,
        "description": CONFIGS[config][1],
        "runs": len(runs),
        "failed_runs": failed,
        "exchanges_per_run": count,
        "interval_ms": interval_s * 1e3,
        "fps_target": fps if config.startswith("headless") else None,
        "fps_achieved": statistics.median(r["fps"] for r in runs),
        "rtt_ms_median": statistics.median(ms),
        "rtt_ms_p99": percentile(ms, 99),
        "rtt_ms_p999": percentile(ms, 99.9),
        "rtt_ms_max": max(ms),
        "rtt_ms_p99_per_run": [percentile(r["rtt_ms"], 99) for r in runs],
        "vr_internal_ms_median": statistics.median(r["internal_median_ms"] for r in runs),
        "vr_internal_ms_p99": max(r["internal_p99_ms"] for r in runs),
        "scheduling": runs[0]["scheduling"],
        "mismatches": sum(r["mismatches"] for r in runs),
        "timeouts": sum(r["timeouts"] for r in runs),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=3000, help="exchanges per run (3000)")
    p.add_argument("--repeats", type=int, default=3, help="runs per configuration (3)")
    p.add_argument("--interval-ms", type=float, default=2.0, help="time between betas (2 ms)")
    p.add_argument("--fps", type=float, default=60.0, help="vr-pc frame rate (60)")
    p.add_argument(
        "--configs",
        default="headless,headless-normal,none,floor,floor-load",
        help=f"comma-separated, of: {', '.join(CONFIGS)}",
    )
    p.add_argument(
        "--peer-priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority of this script, the haptic_pc stand-in; 0 = normal "
        "scheduling (default: measured here, FIFO for the peer and socat doubled the p99, "
        "because the pty's kernel worker that moves the bytes is an ordinary task)",
    )
    p.add_argument(
        "--socat-priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority of socat, the stand-in for a wire; 0 = normal (default)",
    )
    p.add_argument("--strict", action="store_true", help="exit 1 when a latency goal is not met")
    args = p.parse_args(argv)
    peer_sched = "normal"
    if args.peer_priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.peer_priority))
            peer_sched = f"SCHED_FIFO {args.peer_priority}"
        except OSError as exc:
            peer_sched = f"normal (SCHED_FIFO refused: {exc})"
    SOCAT_PRIORITY[0] = args.socat_priority
    if args.socat_priority and subprocess.call(
        ["chrt", "-f", str(args.socat_priority), "true"], stderr=subprocess.DEVNULL
    ):
        SOCAT_PRIORITY[0] = 0
    print(
        f"  peer: {peer_sched}; socat: "
        f"{'SCHED_FIFO ' + str(SOCAT_PRIORITY[0]) if SOCAT_PRIORITY[0] else 'normal'}"
    )
    configs = [c for c in args.configs.split(",") if c]
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown:
        p.error(f"unknown config {unknown}")
    tmp = Path(tempfile.mkdtemp(prefix="vrbench-"))
    runs: dict[str, list[dict]] = {c: [] for c in configs}
    interval = args.interval_ms / 1e3
    for i in range(args.repeats):  # interleaved, so slow spells of a shared machine spread out
        for c in configs:
            r = one_run(c, args.count, interval, args.fps, tmp, i)
            runs[c].append(r)
            if "error" in r:
                print(f"  {c} run {i + 1}/{args.repeats}: FAILED: {r['error']}", flush=True)
                continue
            print(
                f"  {c} run {i + 1}/{args.repeats}: median {statistics.median(r['rtt_ms']):.3f} ms"
                f", p99 {percentile(r['rtt_ms'], 99):.3f} ms, fps {r['fps']:.1f}",
                flush=True,
            )
    rows = [summarize(c, runs[c], args.count, interval, args.fps) for c in configs]
    head = rows[0]
    failed = any(r["failed_runs"] for r in rows)
    correct = all(r["mismatches"] == 0 and r["timeouts"] == 0 for r in rows)
    ok = (
        head["runs"] > 0
        and head["rtt_ms_median"] <= GOAL_MEDIAN_MS
        and head["rtt_ms_p99"] <= GOAL_P99_MS
        and correct
    )
    meta = {
        "when": time.strftime("%Y-%m-%d %H:%M:%S"),
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
        "command": "python bench/vr_reply_latency.py " + " ".join(argv or sys.argv[1:]),
        "goals_ms": {"median": GOAL_MEDIAN_MS, "p99": GOAL_P99_MS},
        "goals_judged_on": head["config"],
        "peer_scheduling": peer_sched,
        "socat_priority": SOCAT_PRIORITY[0],
        "goals_met": ok,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "vr_reply_latency.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    lines = [
        "| vr-pc | frames/s | round trip median | p99 (pooled) | p99 per run | p99.9 | max "
        "| inside vr-pc median / p99 | wrong replies |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if not r["runs"]:
            lines.append(f"| {r['config']} | no run measured: {'; '.join(r['failed_runs'])} |")
            continue
        per_run = ", ".join(f"{x:.2f}" for x in r["rtt_ms_p99_per_run"])
        lines.append(
            f"| {r['config']} | {r['fps_achieved']:.1f} | {r['rtt_ms_median']:.3f} ms | "
            f"{r['rtt_ms_p99']:.3f} ms | {per_run} | {r['rtt_ms_p999']:.3f} ms | "
            f"{r['rtt_ms_max']:.3f} ms | "
            f"{r['vr_internal_ms_median']:.3f} / {r['vr_internal_ms_p99']:.3f} ms | "
            f"{r['mismatches'] + r['timeouts']} |"
        )
    table = "\n".join(lines)
    (OUT / "vr_reply_latency.md").write_text(table + "\n")
    print(table)
    print(
        f"goals ({head['config']}, {args.fps:g} fps): median <= {GOAL_MEDIAN_MS} ms, "
        f"p99 <= {GOAL_P99_MS} ms: {'met' if ok else 'NOT met'}"
    )
    if failed:
        print("SOME RUNS MEASURED NOTHING: see failed_runs in the JSON (a loaded machine?)")
    if not correct:
        print("WRONG OR MISSING REPLIES: see mismatches/timeouts in the JSON")
        return 1
    return 1 if args.strict and not ok else 0


if __name__ == "__main__":
    raise SystemExit(main())
