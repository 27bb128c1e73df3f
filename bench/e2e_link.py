"""End-to-end link benchmark: haptic-pc and vr-pc over a socat pair, exchanges and latency.

For each exchange rate S = 11, 29, 100 Hz and the maximum (an exchange every
control cycle, or every second one), unpaced (a bare pty: bytes move as fast
as the OS does) and paced (both programs with ``--pace``: every byte spends
its 1.04 ms of 9600-baud 8N1 wire time), this runs the real system — socat,
``vr-pc --no-window``, ``haptic-pc`` with the simulated device at 1000 Hz —
for ``--seconds`` and measures:

* **exchanges/s**: betas vr-pc answered (its ``--stats-json``) per second of
  haptic-pc's loop (its ``STATS``), against the 9600-baud wire limit. One
  request plus its answer is 2.08 ms of wire time, so a strict ping-pong
  manages 480/s; haptic-pc does not wait for an answer before its next
  report (it sends every f cycles) and RS-232 is full duplex, so each
  direction's own limit, 960 bytes/s, is the hard ceiling. Both are given.
* **end-to-end latency**, beta measured to command applied, from haptic-pc's
  cycle log: from the cycle whose reading produced a report byte to the
  first cycle whose command uses the answer (``cmd_byte`` becomes it), in
  ms. The operator taps between 30 and 75 deg in front of a surface at
  80 deg, so the answer is alpha = 80 - beta, a different byte for each
  beta: only reports whose beta differs from the previous one are timed
  (an unchanged answer cannot be seen arriving). Resolution: one control
  cycle (1 ms); an answer that arrives within the same cycle shows as 1 ms.
  Exchanges in the first 0.1 s are reported apart (``latency_ms_startup_max``):
  haptic-pc's first cycles are slow and it skips ~15 slots, so the very first
  answer is applied ~15 ms late.
* vr-pc's own reply latency (read to write returned), median and p99.

    python bench/e2e_link.py [--seconds 5] [--quick]

Writes ``out/bench/e2e_link.json`` and ``out/bench/e2e_link.md`` and prints
the table. Goal: paced >= 90 % of the wire limit (480/s) at the maximum rate.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from shared.latency import percentile

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "out" / "bench"
BIN = Path(sys.executable).parent
RATE_HZ = 1000
BAUD = 9600
BYTE_S = 10 / BAUD  # 8N1
PING_PONG_LIMIT = 1.0 / (2 * BYTE_S)  # 480 exchanges/s
ONE_WAY_LIMIT = 1.0 / BYTE_S  # 960 bytes/s in each direction
SURFACE_DEG = 80
GOAL_FRACTION = 0.9
#: exchanges measured before this (log time, s) count as start-up, not steady state
STARTUP_S = 0.1

#: (label, exchange_every) per link; "max" is every cycle (unpaced) or every
#: second cycle (paced: 500/s fits the 960 bytes/s of each direction; every
#: cycle, 1000/s, does not, and is run to show the ceiling).
CONFIGS = {
    False: [("11 Hz", 91), ("29 Hz", 34), ("100 Hz", 10), ("max (every 1)", 1)],
    True: [
        ("11 Hz", 91),
        ("29 Hz", 34),
        ("100 Hz", 10),
        ("max (every 2)", 2),
        ("over the limit (every 1)", 1),
    ],
}


class _Proc:
    def __init__(self, args: list[str], d: Path, name: str) -> None:
        self.out, self.err = d / f"{name}.out", d / f"{name}.err"
        with open(self.out, "wb") as fo, open(self.err, "wb") as fe:
            self.proc = subprocess.Popen(
                args, stdin=subprocess.DEVNULL, stdout=fo, stderr=fe, cwd=REPO,
                start_new_session=True,
            )  # fmt: skip

    def wait_line(self, prefix: str, timeout_s: float = 30.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self.out.read_text(errors="replace").splitlines():
                if line.startswith(prefix):
                    return line
            if self.proc.poll() is not None:
                break
            time.sleep(0.02)
        raise RuntimeError(f"no {prefix!r} line; stderr: {self.err.read_text()[-1500:]}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)


def latencies_ms(log: Path) -> list[tuple[float, float]]:
    """``(t_s, ms)``: when each timeable exchange's beta was measured (log time, s)
    and its end-to-end latency (ms); see the module docstring."""
    t, rep, cmd = [], [], []
    with open(log, newline="") as f:
        for row in csv.DictReader(f):
            if None in row.values():
                continue  # a torn last row
            t.append(float(row["t_s"]))
            rep.append(int(row["report_byte"]) if row["report_byte"] else None)
            cmd.append(int(row["cmd_byte"]) if row["cmd_byte"] else None)
    out: list[tuple[float, float]] = []
    prev = None
    for i, b in enumerate(rep):
        if b is None:
            continue
        timeable = b != prev and SURFACE_DEG - 50 <= b < SURFACE_DEG - 1
        prev = b
        if not timeable:
            continue
        want = _answer(b)
        if cmd[i] == want:
            continue  # an earlier answer already says the same
        # Answers arrive in order, but two can arrive in one poll and the log keeps
        # only the latest: so the first cycle whose new command byte answers this
        # report *or a later one* is the cycle this report's answer was received.
        pending = {want}
        for k in range(i + 1, len(t)):
            if cmd[k] != cmd[k - 1] and cmd[k] in pending:
                out.append((t[i], 1e3 * (t[k] - t[i])))
                break
            if rep[k] is not None:
                pending.add(_answer(rep[k]))
    return out


def _answer(beta: int) -> int:
    """vr-pc's reply to ``beta`` in this benchmark's scene (alpha, capped at 50)."""
    return min(SURFACE_DEG - beta, 50)


def one_run(pace: bool, every: int, seconds: float) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="e2e-link-"))
    procs: list[_Proc] = []
    try:
        a, b = str(tmp / "vr.tty"), str(tmp / "haptic.tty")
        socat = _Proc(["bash", str(REPO / "tools" / "socat_pair.sh"), a, b], tmp, "socat")
        procs.append(socat)
        socat.wait_line("PAIR ", 10)
        paced = ["--pace"] if pace else []
        stats = tmp / "vr.json"
        vr = _Proc(
            [str(BIN / "vr-pc"), "--port", a, "--no-window", "--surface", str(SURFACE_DEG),
             "--stiffness", "7142", "--damping", "650", "--stats-json", str(stats), *paced],
            tmp, "vr",
        )  # fmt: skip
        procs.append(vr)
        vr.wait_line("READY")
        log = tmp / "haptic.csv"
        taps = int(2 * seconds) + 2
        hp = _Proc(
            [str(BIN / "haptic-pc"), "--port", b, "--no-keys", "--seconds", f"{seconds:g}",
             "--exchange-every", str(every), "--operator", "tap",
             "--operator-param", f"taps={taps}", "--operator-param", "rest_deg=32",
             "--log", str(log), "--report-every", "0", *paced],
            tmp, "haptic",
        )  # fmt: skip
        procs.append(hp)
        hp.wait_line("READY")
        hp.proc.wait(seconds + 60)
        line = hp.wait_line("STATS ", 5)
        hs = json.loads(line[len("STATS ") :])
        vr.stop()
        vs = json.loads(stats.read_text())
        with open(log) as f:
            reports = sum(1 for row in csv.DictReader(f) if row.get("report_byte"))
        timed = latencies_ms(log)
        # the loop's first cycles are slow (it skips ~15 slots as it starts): the first
        # exchange's latency is a start-up figure, kept apart from the steady state
        lat = [ms for t_s, ms in timed if t_s >= STARTUP_S]
        first = [ms for t_s, ms in timed if t_s < STARTUP_S]
        elapsed = hs["elapsed_s"]
        vlat = vs["reply_latency"]
        return {
            "paced": pace,
            "exchange_every": every,
            "exchange_hz_nominal": RATE_HZ / every,
            "seconds": elapsed,
            "haptic_exit": hs["exit_code"],
            "reports_sent": reports,
            "betas_answered": vs["betas"],
            "invalid": hs["invalid_bytes"] + vs["invalid"],
            "exchanges_per_s": vs["betas"] / elapsed,
            "fraction_of_ping_pong_limit": vs["betas"] / elapsed / PING_PONG_LIMIT,
            "loop_hz": hs["achieved_hz"],
            "loop_missed_fraction": hs["missed_fraction"],
            "latency_n": len(lat),
            "latency_ms_p50": statistics.median(lat) if lat else None,
            "latency_ms_p99": percentile(lat, 99) if lat else None,
            "latency_ms_max": max(lat) if lat else None,
            "latency_ms_startup_max": max(first) if first else None,
            "vr_reply_ms_p50": 1e3 * vlat["median_s"] if vlat["median_s"] else None,
            "vr_reply_ms_p99": 1e3 * vlat["p99_s"] if vlat["p99_s"] else None,
        }
    finally:
        for p in reversed(procs):
            p.stop()
        shutil.rmtree(tmp, ignore_errors=True)


def _f(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def table(rows: list[dict]) -> str:
    lines = [
        "| link | S | exchanges/s | of 480/s | answered / sent | latency p50 | p99 | max "
        "| first 0.1 s | vr reply p50 | p99 |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {'paced 9600' if r['paced'] else 'unpaced pty'} | {r['label']} "
            f"| {r['exchanges_per_s']:.1f} | {100 * r['fraction_of_ping_pong_limit']:.0f} % "
            f"| {r['betas_answered']} / {r['reports_sent']} "
            f"| {_f(r['latency_ms_p50'], '.1f')} ms | {_f(r['latency_ms_p99'], '.1f')} ms "
            f"| {_f(r['latency_ms_max'], '.1f')} ms | {_f(r['latency_ms_startup_max'], '.0f')} ms "
            f"| {_f(r['vr_reply_ms_p50'], '.3f')} ms | {_f(r['vr_reply_ms_p99'], '.3f')} ms |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=5.0, help="per run (default 5)")
    p.add_argument("--quick", action="store_true", help="2 s per run")
    args = p.parse_args(argv)
    seconds = 2.0 if args.quick else args.seconds
    rows = []
    for pace, configs in CONFIGS.items():
        for label, every in configs:
            r = one_run(pace, every, seconds)
            r["label"] = label
            rows.append(r)
            print(
                f"{'paced' if pace else 'unpaced'} {label}: {r['exchanges_per_s']:.1f}/s, "
                f"latency p50 {_f(r['latency_ms_p50'], '.1f')} ms",
                flush=True,
            )
    best_paced = next(r for r in rows if r["paced"] and r["exchange_every"] == 2)
    goal_met = best_paced["fraction_of_ping_pong_limit"] >= GOAL_FRACTION
    doc = {
        "rate_hz": RATE_HZ,
        "baud": BAUD,
        "ping_pong_limit_exchanges_per_s": PING_PONG_LIMIT,
        "one_way_limit_bytes_per_s": ONE_WAY_LIMIT,
        "seconds_per_run": seconds,
        "goal": f"paced >= {100 * GOAL_FRACTION:.0f} % of {PING_PONG_LIMIT:.0f}/s",
        "goal_met": goal_met,
        "runs": rows,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "e2e_link.json").write_text(json.dumps(doc, indent=2) + "\n")
    md = table(rows)
    (OUT / "e2e_link.md").write_text(md + "\n")
    print()
    print(md)
    print(
        f"\ngoal (paced, maximum rate, >= {100 * GOAL_FRACTION:.0f} % of "
        f"{PING_PONG_LIMIT:.0f}/s): {'met' if goal_met else 'NOT met'} "
        f"({100 * best_paced['fraction_of_ping_pong_limit']:.0f} %)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
