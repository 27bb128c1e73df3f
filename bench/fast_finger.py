"""A fast finger into a rigid wall: max penetration of DECAFF-A and DECAFF-B at 600, 1200 and
2000 deg/s for S = 17, 29 and 100 Hz.

Run: ``./run bench fast_finger`` (or ``python bench/fast_finger.py``). Writes
``out/bench/fast_finger.json`` and ``out/bench/fast_finger.md``. Each cell is
``experiments.contact_semantics.bound_point`` (the finger from rest at 10
deg, its intent at constant speed on to 180 deg, a rigid surface K = 7142 N/m
at 120 deg, lockstep, the true finger): ``error_deg`` is how far past the
surface the finger first stops, and ``step_deg`` the finger's travel in the
exchange period before it got there (beta' T). DECAFF-A's latch needs one
alpha code within alpha* = 30 deg before the surface; a finger whose step is
above alpha_max = 50 deg can cross from "nothing in range" into the wall
between two exchanges. About a minute. A benchmark never asserts.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from experiments.contact_semantics import bound_point  # noqa: E402

SPEEDS = (600.0, 1200.0, 2000.0)
RATES = (17.0, 29.0, 100.0)
CONTROLLERS = ("decaff-a", "decaff-b")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="./run bench fast_finger", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=REPO / "out" / "bench", help="output folder")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = []
    for ctl in CONTROLLERS:
        for hz in RATES:
            for v in SPEEDS:
                r = bound_point(ctl, v, hz)
                rows.append(r)
                print(
                    f"{ctl:<9} S {hz:5.0f} Hz  {v:6.0f} deg/s: max penetration "
                    f"{r['error_deg']:6.2f} deg (step {r['step_deg']:.1f} deg)",
                    flush=True,
                )
    (args.out / "fast_finger.json").write_text(json.dumps(rows, indent=1) + "\n")
    md = [
        f"Measured {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()} "
        f"({platform.machine()}), {time.perf_counter() - t0:.0f} s; `./run bench fast_finger`.",
        "",
        "| S (Hz) | speed (deg/s) | step β′T (deg) | DECAFF-A (deg) | DECAFF-B (deg) |",
        "|---|---|---|---|---|",
    ]
    for hz in RATES:
        for v in SPEEDS:
            a = next(r for r in rows if r["controller"] == "decaff-a" and r["exchange_hz"] == hz
                     and r["speed_deg_s"] == v)  # fmt: skip
            b = next(r for r in rows if r["controller"] == "decaff-b" and r["exchange_hz"] == hz
                     and r["speed_deg_s"] == v)  # fmt: skip
            md.append(
                f"| {hz:g} | {v:g} | {a['step_deg']:.1f} | {a['error_deg']:.2f} | "
                f"{b['error_deg']:.2f} |"
            )
    (args.out / "fast_finger.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
