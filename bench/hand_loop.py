"""What each finger costs the device machine: the hand's per-cycle work and its 1 kHz loop.

Two parts, for N = 1..5 fingers:

1. **Per-cycle cost** in process: the simulated hand's read, :class:`HandCore.cycle`
   (N whole finger cores and the routing), the write of N commands and one
   hand log row, over ``--cycles`` cycles of every finger tapping its own
   rigid surface, answered each exchange by an in-process display
   (:class:`protocol.DisplayConnection`, the surfaces coded by
   :func:`protocol.command_for_contact`).
2. **Loop timing**: the real ``haptic-pc --fingers N`` for ``--seconds`` over
   a socat pty pair against ``python -m shared.framed_peer --role display``
   (a real process answering every frame), logging every row; the figures
   are haptic-pc's own STATS (achieved rate, work p50 / p99, missed deadlines).

    python bench/hand_loop.py [--seconds 10] [--cycles 5000] [--fingers 1,2,3,4,5]

Prints the figures and writes ``out/bench/hand_loop.json`` and ``.md``.
"""

from __future__ import annotations

from shared.blas import pin_blas_threads

pin_blas_threads()  # before numpy

import argparse  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "out" / "bench"
sys.path.insert(0, str(REPO))

import numpy as np  # noqa: E402

import protocol  # noqa: E402
from bench._socat import socat_pair  # noqa: E402
from haptic_pc.controllers import make_controller  # noqa: E402
from haptic_pc.core import CoreConfig, HapticCore  # noqa: E402
from haptic_pc.hand import HandCore  # noqa: E402
from haptic_pc.hand_log import HandCycleLog  # noqa: E402
from haptic_pc.simulated import make_operator, simulated_calibration  # noqa: E402
from protocol import DisplayConnection, HapticConnection, ReportFrame, Status  # noqa: E402
from simulation.hand_device import staggered_hand  # noqa: E402

SURFACES = (55.0, 60.0, 65.0, 60.0, 55.0)


def per_cycle(fingers: int, cycles: int, cal) -> dict:
    scripts = [
        make_operator("tap", rest_deg=s - 30, press_deg=s + 15, rate_hz=1.5, taps=100)
        for s in SURFACES[:fingers]
    ]
    dev = staggered_hand(scripts, stagger_s=0.1)
    core = HandCore([
        HapticCore(cal, make_controller("decaff-a"), config=CoreConfig(exchange_every=34),
                   servo_min_v=dev.servo_min_v[i], servo_max_v=dev.servo_max_v[i])
        for i in range(fingers)
    ])  # fmt: skip
    hc = HapticConnection(fingers=fingers)
    dc = DisplayConnection(fingers=None)
    dc.receive_data(hc.hello(0.0), 0.0)
    hc.receive_data(dc.data_to_send(), 0.0)
    if fingers > 1:
        hc.check(2.0)
    assert hc.fingers == fingers, hc.fingers
    t_read, t_core, t_write, t_log = [], [], [], []
    back = b""
    clock = time.perf_counter
    with tempfile.TemporaryDirectory() as tmp:
        log = HandCycleLog(Path(tmp) / "hand.csv", fingers)
        for k in range(cycles):
            t = k * 1e-3
            events = hc.receive_data(back, t)
            back = b""
            a = clock()
            reading = dev.read_hand(t)
            b = clock()
            res = core.cycle(reading, events, heard=bool(events))
            c = clock()
            dev.write_hand(res.commands)
            d = clock()
            log.write(reading, res)
            e = clock()
            t_read.append(b - a)
            t_core.append(c - b)
            t_write.append(d - c)
            t_log.append(e - d)
            if res.report_frame is None:
                continue
            if fingers == 1:
                out = hc.send(res.report_frame[0], t)
            else:
                out = hc.send_frame(res.report_frame, t)
                if res.mode_frame is not None:
                    out += hc.send_announcement_frame([Status(m) for m in res.mode_frame])
            for ev in dc.receive_data(out, t):
                betas = [ev.beta_deg] if isinstance(ev, protocol.FingerAngle) else (
                    [x.beta_deg for x in ev.betas] if isinstance(ev, ReportFrame) else None
                )  # fmt: skip
                if betas is None:
                    continue
                cmds = [
                    protocol.command_for_contact(s - x, 100.0 if x > s else 0.0)
                    for s, x in zip(SURFACES, betas, strict=False)
                ]
                back += dc.send(cmds[0]) if fingers == 1 else dc.send_frame(cmds, ev.seq)
        log.close()

    def pct(xs: list[float]) -> dict:
        p50, p99 = np.percentile(np.asarray(xs) * 1e6, [50, 99])
        return {"p50_us": float(p50), "p99_us": float(p99)}

    total = [sum(x) for x in zip(t_read, t_core, t_write, t_log, strict=True)]
    return {
        "fingers": fingers,
        "read": pct(t_read),
        "core": pct(t_core),
        "write": pct(t_write),
        "log": pct(t_log),
        "total": pct(total),
    }


def loop_run(fingers: int, seconds: float) -> dict:
    with socat_pair("handbench-") as (a, b), tempfile.TemporaryDirectory() as tmp:
        peer = subprocess.Popen(
            [sys.executable, "-m", "shared.framed_peer", "--port", a, "--role", "display",
             "--timeout", "60"],
            stdout=subprocess.PIPE, text=True, start_new_session=True, cwd=REPO,
        )  # fmt: skip
        try:
            assert peer.stdout is not None and peer.stdout.readline().startswith("READY")
            hp = subprocess.run(
                [sys.executable, "-m", "haptic_pc", "--port", b, "--fingers", str(fingers),
                 "--operator", "tap", "--seconds", f"{seconds:g}", "--no-keys",
                 "--report-every", "0", "--log", str(Path(tmp) / "hand.csv")],
                capture_output=True, text=True, timeout=seconds + 120, cwd=REPO,
            )  # fmt: skip
            peer.wait(30)
        finally:
            if peer.poll() is None:
                os.killpg(peer.pid, 15)
                peer.wait(10)
    stats = next(
        json.loads(ln[6:]) for ln in reversed(hp.stdout.splitlines()) if ln.startswith("STATS ")
    )
    sched = next((ln for ln in hp.stderr.splitlines() if "scheduling:" in ln), "")
    return {
        "fingers": fingers,
        "exit_code": hp.returncode,
        "achieved_hz": stats["achieved_hz"],
        "work_p50_us": stats["work_p50_s"] * 1e6,
        "work_p99_us": stats["work_p99_s"] * 1e6,
        "missed_fraction": stats["missed_fraction"],
        "skipped": stats["skipped"],
        "frames_lost": stats["link"].get("frames_lost", 0),
        "exchanges_received": stats["link"]["replies"],
        "scheduling": sched.split("scheduling:", 1)[-1].strip(),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--cycles", type=int, default=5000)
    p.add_argument("--fingers", default="1,2,3,4,5")
    p.add_argument("--no-loop", action="store_true", help="part 1 only")
    args = p.parse_args()
    counts = [int(x) for x in args.fingers.split(",")]
    cal = simulated_calibration()
    cost = [per_cycle(n, args.cycles, cal) for n in counts]
    loops = [] if args.no_loop else [loop_run(n, args.seconds) for n in counts]
    lines = [
        "| N | read | HandCore.cycle | write | log row | total p50 | total p99 |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in cost:
        lines.append(
            f"| {c['fingers']} | {c['read']['p50_us']:.0f} µs | {c['core']['p50_us']:.0f} µs | "
            f"{c['write']['p50_us']:.0f} µs | {c['log']['p50_us']:.0f} µs | "
            f"{c['total']['p50_us']:.0f} µs | {c['total']['p99_us']:.0f} µs |"
        )
    if loops:
        lines += ["", "| N | achieved | work p50 | work p99 | missed | skipped | frames lost |"
                  " scheduling |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in loops:
            lines.append(
                f"| {r['fingers']} | {r['achieved_hz']:.1f} Hz | {r['work_p50_us']:.0f} µs | "
                f"{r['work_p99_us']:.0f} µs | {100 * r['missed_fraction']:.2f} % | "
                f"{r['skipped']} | {r['frames_lost']} | {r['scheduling']} |"
            )
    text = "\n".join(lines)
    print(text)
    OUT.mkdir(parents=True, exist_ok=True)
    doc = {"per_cycle": cost, "loop": loops, "seconds": args.seconds, "cycles": args.cycles,
           "load_average": os.getloadavg()}  # fmt: skip
    (OUT / "hand_loop.json").write_text(json.dumps(doc, indent=2) + "\n")
    (OUT / "hand_loop.md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
