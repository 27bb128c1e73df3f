"""The Z-width map: which soft surfaces each controller renders stably, measured and modelled.

Run: ``./run bench zwidth [--quick]`` (or ``python bench/zwidth.py``). Writes
``out/bench/zwidth.json`` (one row per cell: controller, exchange_hz,
k_n_per_m, b_n_s_per_m, rendered_as, spread_deg, rest_deg,
rest_equilibrium_deg, stable, model_stable, model_rho, and the rendered K, B
and the guard's reason), ``out/bench/zwidth.png`` (one panel per controller
and S, the model's boundary over the measured cells) and
``out/bench/zwidth.md``. The grid: K in {10, 30, 100, 300, 1000, 3000, 7142,
20000} N/m, B in {0, 0.5, 5, 50, 650} N·s/m, S in {11, 29, 100} Hz (``--quick``:
29 Hz only), for traditional, DECAFF-A (the source's law), DECAFF-A with the
local rendering and DECAFF-B, hold operator, in lockstep (simulated time, so
the figures do not depend on the machine's load; the wall time does). The
cells run in parallel (``--workers``) and are cached (``--no-cache``); see
``experiments/zwidth.py`` for the definitions. A benchmark never asserts.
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

from experiments import zwidth  # noqa: E402
from experiments.sweep import add_sweep_arguments, sweep_options_from_args  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="./run bench zwidth", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="S = 29 Hz only (160 cells)")
    p.add_argument("--out", type=Path, default=REPO / "out" / "bench", help="output folder")
    add_sweep_arguments(p)
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    section = zwidth.build(args.out, quick=args.quick, sweep_options=sweep_options_from_args(args))
    (args.out / "zwidth.md").write_text(
        f"Measured {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()} "
        f"({platform.machine()}), {time.perf_counter() - t0:.0f} s.\n\n" + section["markdown"]
    )
    s = section["data"]["summary"]
    print(json.dumps({k: v for k, v in s.items() if k != "disagree"}, indent=1))
    print(f"disagreeing cells: {s['disagree']}")
    print(f"wrote {args.out / 'zwidth.json'}, {args.out / 'zwidth.png'}, {args.out / 'zwidth.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
