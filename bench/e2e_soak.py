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

from bench._pytest_run import run_tests


def main() -> int:
    return run_tests("e2e_soak", ["--soak", "tests/e2e/test_e2e_soak.py"])


if __name__ == "__main__":
    raise SystemExit(main())
