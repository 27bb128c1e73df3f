"""The two flood tests at a million bytes each (``./run test`` runs them at 100,000).

Runs ``tests/e2e/test_e2e_flood.py`` with ``--flood-bytes 1000000``: random
bytes (every value but STOP) at full pty speed into haptic-pc (DECAFF-A, hold
operator) and into vr-pc, as one stream and in chunks of random size; every
invalid byte counted, only valid commands acted on, the loop at >= 95 % of its
quiet rate, the closing STOP honoured.

    python bench/e2e_flood.py [--flood-bytes N]

Writes ``out/bench/e2e_flood.json`` (passed, seconds, the rates pytest printed,
pytest's last line).
"""

from __future__ import annotations

import sys

from bench._pytest_run import run_tests


def main() -> int:
    n = "1000000"
    if "--flood-bytes" in sys.argv:
        n = sys.argv[sys.argv.index("--flood-bytes") + 1]
    return run_tests("e2e_flood", ["tests/e2e/test_e2e_flood.py", "-s", "--flood-bytes", n])


if __name__ == "__main__":
    raise SystemExit(main())
