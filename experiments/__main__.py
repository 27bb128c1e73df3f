"""``python -m experiments SUBCOMMAND ...``: a small dispatcher.

Each subcommand is a module exposing ``add_arguments(parser)`` and
``run_from_args(args) -> int``; add one by adding a line to
:data:`SUBCOMMANDS` (modules are imported only when their subcommand runs,
except for building ``--help``).
"""

from __future__ import annotations

from shared.blas import pin_blas_threads

# The simulator works on tiny matrices; OpenBLAS threads only contend for the
# cores (10-70x slower matrix exponentials on a busy 2-core machine).
pin_blas_threads()

import argparse  # noqa: E402
import importlib  # noqa: E402
import sys  # noqa: E402

from shared.extras import missing_extra  # noqa: E402

#: subcommand -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("experiments.run_scene", "run a scene file offline and report JSON"),
    "report": ("experiments.report", "re-run the source's experiments into report/"),
    "finger-cost": (
        "experiments.finger_cost",
        "what each finger costs: rate and accuracy against N fingers and baud",
    ),
}


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except ImportError as exc:  # an extra's library, at --help or at run time
        line = missing_extra(exc)
        if line is None:
            raise
        print(f"python -m experiments: {line}", file=sys.stderr)
        return 2


def _main(argv: list[str] | None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text)
        p.set_defaults(_module=module_name)
        importlib.import_module(module_name).add_arguments(p)
    args = parser.parse_args(argv)
    return int(importlib.import_module(args._module).run_from_args(args))


if __name__ == "__main__":
    raise SystemExit(main())
