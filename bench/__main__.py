"""``./run bench [NAME ...]``: run the benchmark scripts in ``bench/``.

Each ``bench/NAME.py`` is a stand-alone script (``python bench/NAME.py``)
that prints its figures and writes JSON (and where useful a markdown table or
a PNG) into ``out/bench/``. With no NAME every benchmark runs in turn;
``--list`` shows them.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def available() -> list[str]:
    return sorted(p.stem for p in HERE.glob("*.py") if not p.stem.startswith("_"))


def main(argv: list[str] | None = None) -> int:
    names = available()
    p = argparse.ArgumentParser(prog="./run bench", description=__doc__.splitlines()[0])
    p.add_argument("names", nargs="*", metavar="NAME", help=f"one of: {', '.join(names)}")
    p.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    args, rest = p.parse_known_args(argv)
    if args.list:
        print("\n".join(names))
        return 0
    unknown = [n for n in args.names if n not in names]
    if unknown:
        p.error(f"unknown benchmark {', '.join(unknown)}; known: {', '.join(names)}")
    rc = 0
    for name in args.names or names:
        print(f"== bench/{name}.py", flush=True)
        rc |= subprocess.call([sys.executable, str(HERE / f"{name}.py"), *rest], cwd=HERE.parent)
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
