"""``decaff-cable A B [-- CMD ...]``: a virtual null-modem cable for the two programs.

Two linked ptys at the paths A and B, from socat (the ``socat_pair.sh`` this
package ships; in a clone also ``tools/socat_pair.sh``): stale links removed,
``PAIR A B`` printed once the pair is ready, then kept open until Ctrl-C, or
CMD run with ``SOCAT_A`` and ``SOCAT_B`` set and its exit code returned. Run
each program on one end::

    decaff-cable /tmp/ttyA /tmp/ttyB &
    vr-pc --port /tmp/ttyA &
    haptic-pc --port /tmp/ttyB --seconds 10

Without socat it says in one line what to install (exit 127).
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

__all__ = ["SCRIPT", "main"]

SCRIPT = Path(__file__).resolve().with_name("socat_pair.sh")
USAGE = "usage: decaff-cable A B [-- CMD ...]"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    if args[:1] in (["-h"], ["--help"]):
        print(__doc__.strip())
        return 0
    if len(args) < 2 or (len(args) > 2 and args[2] != "--"):
        print(USAGE, file=sys.stderr)
        return 2
    if shutil.which("socat") is None:
        print(
            "decaff-cable: socat is not installed; install it: apt-get install socat "
            "(Debian, Ubuntu; brew install socat on macOS)",
            file=sys.stderr,
        )
        return 127
    bash = shutil.which("bash")
    if bash is None:
        print("decaff-cable: bash is needed to run socat_pair.sh", file=sys.stderr)
        return 127
    os.execv(bash, [bash, str(SCRIPT), *args])
    return 0  # not reached


if __name__ == "__main__":
    raise SystemExit(main())
