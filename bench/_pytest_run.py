"""Benchmarks that are long runs of the tests themselves (the soak, the floods).

:func:`run_tests` runs pytest on the given paths and options from the repo
root, prints its tail, and writes ``out/bench/NAME.json``: passed, seconds,
the lines the tests printed (their measured figures) and pytest's last line.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run_tests(name: str, pytest_args: list[str]) -> int:
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *pytest_args],
        cwd=ROOT, capture_output=True, text=True,
    )  # fmt: skip
    seconds = time.monotonic() - t0
    lines = proc.stdout.strip().splitlines()
    print(proc.stdout[-3000:], end="")
    out = ROOT / "out" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "passed": proc.returncode == 0,
        "seconds": round(seconds, 1),
        "printed": [ln for ln in lines if ": " in ln and "Hz" in ln],
        "pytest": lines[-1] if lines else "",
    }
    (out / f"{name}.json").write_text(json.dumps(doc, indent=2) + "\n")
    print(f"{name}: {'passed' if doc['passed'] else 'FAILED'} in {seconds:.0f} s")
    return proc.returncode
