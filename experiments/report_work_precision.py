"""Report section "What accuracy costs in time": the simulator's work-precision benchmark.

Rules of this module: the numbers come from ``bench/sim_work_precision.py``
(every method against the independent DOP853 reference; see
``bench/README-sim.md``). With ``--quick`` the benchmark runs in its quick
form here (two scenes, about half a minute). Otherwise the section uses the
last full run in ``out/bench/sim_work_precision.json`` when there is one
(the full benchmark takes several minutes: ``./run bench sim_work_precision``
refreshes it) and runs the full benchmark when there is none; the section
says which, and when the data were measured.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BENCH_OUT = REPO / "out" / "bench"
FIGURES = ("sim_work_precision.png", "sim_scaling.png")


def _load_or_run(out_dir: Path, quick: bool) -> tuple[dict, Path, str]:
    from bench import sim_work_precision as wp

    if quick:
        where = out_dir / "work_precision_quick"
        data = wp.run(quick=True, out=where)
        return data, where, "measured now, quick form (two scenes, no repeats)"
    saved = BENCH_OUT / "sim_work_precision.json"
    if saved.exists():
        data = json.loads(saved.read_text())
        if not data.get("quick"):
            stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(saved.stat().st_mtime))
            return data, BENCH_OUT, f"from the last full benchmark run ({stamp})"
    data = wp.run(quick=False, out=BENCH_OUT)
    return data, BENCH_OUT, "measured now (full benchmark)"


def _g(x: float | None) -> str:
    return "–" if x is None else f"{x:.2g}"


def _ms(x: float | None) -> str:
    return "–" if x is None else f"{x * 1e3:.3g}"


def build(out_dir: Path, *, quick: bool = False, sweep_options=None) -> dict:  # noqa: ARG001
    data, where, source = _load_or_run(out_dir, quick)
    figures = []
    for name in FIGURES:
        src = where / name
        if src.exists():
            if src.parent.resolve() != out_dir.resolve():
                shutil.copyfile(src, out_dir / name)
            figures.append(name)
    goals = data["goals"]
    met = [n for n, g in goals.items() if g["met"]]
    md = [
        f"Data {source}; machine load average at the start {data['load_average']}.",
        "",
        "Every method integrates the same scene (the same modes, inputs and breakpoints) "
        "and is measured the same way against one **independent reference** "
        "(`simulation/reference_driver.py`: its own loop and right-hand side, DOP853 at rtol "
        "1e-13, atol 1e-16, steps <= 2e-5 s; Radau at rtol 1e-11 on the stiff-damping "
        "scene), contacts located on its dense output, the peak at the zero of the "
        "velocity on it; its floor is its self-convergence (10x looser rtol, and half the "
        "step). The error is the larger of the worst 1 kHz sample and the "
        "located peak, in degrees at the finger. Time is absolute seconds, the minimum of "
        "three repeats (the spread, min-max, is drawn as bars). The exact stepper is drawn "
        "as a curve over its segment length; `exact_no_residual` is the stepper with the "
        "1e-12 s cache quantum's residual dropped, as it was before.",
        "",
        "![work-precision diagrams](sim_work_precision.png)",
        "",
        "**The goal** — the exact stepper reaches 1e-9 deg in at most 1/10 of the time the "
        "fastest scipy solver needs for 1e-6 deg, and in at most 1/2 of the Taylor-RK4's "
        "time for 1e-9 deg — is met on "
        f"{len(met)} of {len(goals)} scenes ({', '.join(met) or 'none'}).",
        "",
        "| scene | exact for 1e-9 deg (ms) | fastest baseline for 1e-6 deg | its time (ms) "
        "| ratio | fastest scipy solver for 1e-6 deg | ratio | Taylor-RK4 for 1e-9 deg (ms) "
        "| ratio | reference floor (deg) | met |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, g in goals.items():
        md.append(
            f"| {name} | {_ms(g['exact_time_for_1e-9_s'])} | {g['fastest_baseline'] or 'none'} "
            f"| {_ms(g['baseline_time_for_1e-6_s'])} | {_g(g['ratio'])} "
            f"| {g.get('fastest_scipy') or 'none'} ({_ms(g.get('scipy_time_for_1e-6_s'))} ms) "
            f"| {_g(g.get('ratio_scipy'))} | {_ms(g.get('taylor_rk4_time_for_1e-9_s'))} "
            f"| {_g(g.get('ratio_taylor_rk4'))} "
            f"| {_g(g['reference_floor_deg'])} | {'yes' if g['met'] else '**no**'} |"
        )
    md += [
        "",
        "The fixed-step RK4 is labelled *taylor_rk4*: on a linear mode with a held input "
        "it is the 4th-order Taylor polynomial of the same matrix exponential, compiled "
        "into the same float code as the exact step, so it exploits the linearity as the "
        "exact stepper does; it is compared at equal accuracy (1e-9 deg), the general "
        "solvers at 1e-6.",
    ]
    md += ["", "Time (ms) each method needs for 1e-3 / 1e-6 / 1e-9 deg:", ""]
    methods = list(dict.fromkeys(m for per in data["time_to_accuracy"].values() for m in per))
    md += ["| scene | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
    for name, per in data["time_to_accuracy"].items():
        cells = []
        for m in methods:
            hits = [per.get(m, {}).get(k) for k in ("0.001", "1e-06", "1e-09")]
            cells.append(" / ".join("–" if h is None else _ms(h["time_s"]) for h in hits))
        md.append(f"| {name} | " + " | ".join(cells) + " |")
    md += [
        "",
        "Restart cost: the scipy solvers are constructed afresh at every breakpoint (1 kHz "
        "here); the share of their time spent constructing them is in the benchmark's "
        "every-run table (`out/bench/sim_work_precision.md`, column *setup share*).",
        "",
        "**Scaling** (exact stepper against DOP853 at the loosest rtol that reaches 1e-6 deg):",
        "",
        "![scaling](sim_scaling.png)",
        "",
    ]
    sc = data["scaling"]
    for key, unit in (
        ("stiffness", "stiffness_n_per_m"),
        ("sample_rate", "sample_rate_hz"),
        ("events", "duration_s"),
    ):
        md += [
            f"| {unit} | events | exact (ms) | exact err (deg) | DOP853 for 1e-6 (ms) | ratio |",
            "|---|---|---|---|---|---|",
        ]
        for p in sc[key]:
            md.append(
                f"| {p[unit]:g} | {p['events']} | {_ms(p['exact_time_s'])} "
                f"| {_g(p['exact_err_deg'])} | {_ms(p['dop853_time_for_1e-6_s'])} "
                f"| {_g(p['ratio'])} |"
            )
        md.append("")
    rtf = data["real_time"]["real_time_factor"]
    md += [
        "**Effects honoured both ways**: a 1 kHz trial with no effect runs at "
        f"{rtf['none']:.0f}x real time, with only the energy observer at "
        f"{rtf['energy_observer']:.0f}x, with every effect that acts on it at "
        f"{rtf['all']:.0f}x; a scene "
        "that does not name `energy_observer` builds none and reports no energy figure.",
    ]
    headline = [
        f"work-precision: goal met on {len(met)}/{len(goals)} scenes ({source})",
    ]
    return {
        "title": "What accuracy costs in time: the simulator's work-precision",
        "markdown": "\n".join(md) + "\n",
        "figures": figures,
        "data": {"goals": goals, "source": source, "scaling": sc, "real_time_factor": rtf},
        "headline": headline,
    }
