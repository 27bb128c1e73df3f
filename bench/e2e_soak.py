"""The whole system for a bounded 60 s, every exchange accounted for (the soak test).

Runs ``tests/e2e/test_e2e_soak.py`` with ``--soak`` (``./run test`` skips it: a
minute is a benchmark's length, not a test's): haptic-pc (DECAFF-A, repeated taps,
6000 exchanges) and vr-pc over a socat pair; every report answered, no invalid
byte, the watchdog never tripped, both processes' memory flat (< 10 MB growth
from 10 s to 55 s), one log row per cycle.

    python bench/e2e_soak.py

Writes ``out/bench/e2e_soak.json`` (passed, seconds, pytest's last line).
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--soak",
         str(ROOT / "tests" / "e2e" / "test_e2e_soak.py")],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    seconds = time.monotonic() - t0
    last = (proc.stdout.strip().splitlines() or [""])[-1]
    print(proc.stdout[-2000:], end="")
    out = ROOT / "out" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    doc = {"passed": proc.returncode == 0, "seconds": round(seconds, 1), "pytest": last}
    (out / "e2e_soak.json").write_text(json.dumps(doc, indent=2) + "\n")
    print(f"e2e soak: {'passed' if doc['passed'] else 'FAILED'} in {seconds:.0f} s")
    return proc.returncode


if __name__ == "__main__":
    raise SystemExit(main())
