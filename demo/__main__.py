"""``./run demo``: two programs talking over a virtual null-modem cable.

Creates a socat pty pair with ``tools/socat_pair.sh``, starts a responder on
one end (the vr_pc role) and an initiator on the other (the haptic_pc role),
shows live byte counters, and ends with a summary of the exchanges: every
byte is checked for value and order on both sides.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="./run demo",
        description="Loopback demonstration: protocol bytes both ways over a socat pty pair.",
    )
    p.add_argument("--count", type=int, default=4000, help="exchanges to run (default 4000)")
    p.add_argument(
        "--pace", action="store_true", help="spend the real 9600-baud wire time per byte"
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="decaff-demo-"))
    a, b = str(tmp / "vr_pc.tty"), str(tmp / "haptic_pc.tty")
    socat = subprocess.Popen(
        ["bash", str(REPO / "tools" / "socat_pair.sh"), a, b],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    procs: list[subprocess.Popen] = []
    try:
        line = socat.stdout.readline() if socat.stdout else ""
        if not line.startswith("PAIR "):
            print("demo: could not create the socat pair", file=sys.stderr)
            return 1
        print(f"virtual null-modem cable: {a} <-> {b}", flush=True)
        common = ["--count", str(args.count)] + (["--pace"] if args.pace else [])
        exe = [sys.executable, "-m", "shared.link_exerciser"]
        responder = subprocess.Popen(
            exe + ["--port", a, "--role", "responder", *common],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        procs.append(responder)
        if responder.stdout is None or not responder.stdout.readline().startswith("READY"):
            print("demo: the responder did not start", file=sys.stderr)
            return 1
        initiator = subprocess.Popen(
            exe + ["--port", b, "--role", "initiator", "--live", *common],
            stdout=subprocess.PIPE,
            text=True,
        )
        procs.append(initiator)
        out_i, _ = initiator.communicate()
        out_r, _ = responder.communicate(timeout=10)
        ini = json.loads(out_i.strip().splitlines()[-1])
        res = json.loads(out_r.strip().splitlines()[-1])
        print(
            f"exchanges {ini['exchanges']}  ({ini['exchanges_per_s']:.0f}/s, wire limit at "
            f"{ini['baud']} baud {ini['wire_limit_exchanges_per_s']:.0f}/s"
            f"{'' if ini['paced'] else ', unpaced'})\n"
            f"round trip median {ini['rtt_ms_median']:.3f} ms, p99 {ini['rtt_ms_p99']:.3f} ms\n"
            f"mismatched bytes: haptic side {ini['mismatches']}, vr side {res['mismatches']}; "
            f"invalid bytes: {ini['invalid'] + res['invalid']}"
        )
        return 0 if ini["mismatches"] == res["mismatches"] == 0 else 1
    except KeyboardInterrupt:
        return 130
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
        if socat.poll() is None:
            os.killpg(socat.pid, signal.SIGTERM)
            socat.wait(5)
        try:
            tmp.rmdir()
        except OSError:
            pass


if __name__ == "__main__":
    raise SystemExit(main())
