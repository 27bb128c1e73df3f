"""What each finger costs: exchange rate and accuracy against the finger count N and the baud.

Rules of this module: every number comes from an in-process hand run
(:func:`lockstep.hand.build_hand`: N simulated devices, N real haptic cores
and controllers, one framed link through the real connection objects, vr_pc's
contact model per finger). One grid point (controller, baud, N) is one hand
run, computed by the module-level :func:`cost_point` (a pure function of its
JSON scene), run in parallel and cached by :func:`experiments.sweep.sweep`.
:func:`build` is the report section (``./run report``); ``python -m
experiments finger-cost`` runs the grid on its own (``--quick`` for a small
one, ``--data FILE`` to write the per-point results).

The grasp (every run)
---------------------

A hand closing on a rigid object: finger i's surface is at
:data:`SURFACES_DEG` ``[i]`` (K = 7142 N/m, B = 246 N·s/m: every exchange
rate here is above 11 Hz), its intent a minimum-jerk closing from 20 deg to
20 deg past the surface (so it keeps pressing, about 2.8 N) at a peak speed
of 300 deg/s, timed so that the intent crosses the surface at
:data:`ARRIVE_S` ``[i]`` (the fingers arrive one after another, 70 ms apart,
at different exchange phases). The drum servo's reference is slew-limited
at 1.5 m/s, as in the accuracy sweep. A run lasts until 1 s after the last
finger's intent stops.

The link: the paced rate, ``every = ceil(1000 * round_trip)`` cycles of the
1 kHz loop, with ``round_trip = 2 * frame_bytes(N) * 10 / baud``
(:func:`lockstep.hand.paced_exchange_every`); the reply frame arrives a round
trip after its report frame. Beside the lockstep rate the tables give the
frames/s ``bench/frame_rate.py`` measured over a real socat pair when its
``out/bench/frame_rate.json`` exists, else the wire's ceiling.

What is measured, per finger, on the world's *true* finger angle
--------------------------------------------------------------

* **contact error** = the angle at the finger's first stop minus its surface,
  deg (signed; tables give the mean of ``|error|`` over the fingers);
* **max penetration** = ``max(true beta) - surface``, >= 0 (tables: the worst finger);
* **oscillation** = max - min of the last 10 betas sent (the source's
  measure; tables: the worst finger); max - min of the true angle over the
  last 0.5 s is in the data as ``oscillation_true_deg``.

The fingers share nothing but the exchange period and the wire delay (no
cross-talk: finger i at N fingers is, trace for trace, a lone finger at that
period and delay; ``tests/experiments/test_finger_cost.py`` checks it), so
what an extra finger costs is exactly the rate it takes from the others.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.accuracy import _calibration, calibration_point, first_stop_index
from protocol import TABLE_BAUDS
from simulation.hand import reach_time_s
from simulation.operator import FastGrasp

__all__ = [
    "ARRIVE_S",
    "BAUDS",
    "CONTROLLERS",
    "FINGERS",
    "SURFACES_DEG",
    "build",
    "cost_point",
    "cost_scene",
    "grasp_scripts",
    "load_data",
    "readme_markdown",
    "readme_table",
    "run_grasp",
    "summary_rows",
]

VERSION = "1"

CONTROLLERS = ("decaff-a", "decaff-b", "traditional")
BAUDS = tuple(int(b) for b in TABLE_BAUDS)
FINGERS = (1, 2, 3, 4, 5)
#: Finger i's object surface, deg (N fingers use the first N): inside the
#: source's 40–70 deg, fractional parts spread so the one-degree rounding averages out.
SURFACES_DEG = (41.3, 52.6, 63.7, 47.9, 58.4)
#: When finger i's intent crosses its surface, s (the drum, retracted at 180 deg
#: at t = 0, has settled by then).
ARRIVE_S = (0.45, 0.52, 0.59, 0.66, 0.73)
K_RIGID = 7142.0
B_RIGID = 246.0
START_DEG = 20.0
PRESS_DEG = 20.0
PEAK_SPEED_DEG_S = 300.0
SETTLE_S = 1.0
SLEW_M_PER_S = 1.5
LOOP_HZ = 1000.0
#: The source's oscillation measure: the last this many betas sent.
LAST_REPORTS = 10
OSC_WINDOW_S = 0.5

QUICK_BAUDS = (9600, 115200)
QUICK_FINGERS = (1, 2)

#: What bench/frame_rate.py writes.
BENCH_JSON = Path(__file__).resolve().parent.parent / "out" / "bench" / "frame_rate.json"
#: The committed full run the README's table and figure are drawn from.
DATA_JSON = Path(__file__).resolve().parent / "data" / "finger_cost.json"
README_FIGURE = Path(__file__).resolve().parent.parent / "docs" / "finger_cost.png"


# -- the grasp -----------------------------------------------------------------------


def grasp_scripts(fingers: int) -> tuple[FastGrasp, ...]:
    """The closing grasp's operator script for each of ``fingers`` fingers (1..5)."""
    if isinstance(fingers, bool) or not isinstance(fingers, int) or not 1 <= fingers <= 5:
        raise ValueError(f"fingers must be a whole number 1..5, got {fingers!r}")
    scripts = []
    for surface, arrive in zip(SURFACES_DEG[:fingers], ARRIVE_S[:fingers], strict=True):
        probe = FastGrasp(START_DEG, surface + PRESS_DEG, PEAK_SPEED_DEG_S, 0.0)
        start_s = arrive - reach_time_s(probe, surface)
        scripts.append(FastGrasp(START_DEG, surface + PRESS_DEG, PEAK_SPEED_DEG_S, start_s))
    return tuple(scripts)


def grasp_seconds(fingers: int) -> float:
    """How long a grasp of ``fingers`` fingers runs, s (1 s after the last intent stops)."""
    return round(max(s.duration_s for s in grasp_scripts(fingers)) + SETTLE_S, 3)


def run_grasp(
    controller: str,
    fingers: int,
    baud: float,
    *,
    calibration: Any = None,
    exchange_hz: float | None = None,
    seconds: float | None = None,
):
    """One hand run of the grasp -> :class:`lockstep.hand.HandResult` (true angles traced)."""
    from haptic_pc.simulated import open_simulated
    from lockstep import true_angles_probe
    from lockstep.hand import build_hand
    from vr_pc.contact_model import Surface

    scripts = grasp_scripts(fingers)
    devices = [open_simulated(s, slew_limit_m_per_s=SLEW_M_PER_S) for s in scripts]
    surfaces = [Surface(s, K_RIGID, B_RIGID) for s in SURFACES_DEG[:fingers]]
    rig = build_hand(
        controller,
        surfaces,
        devices,
        baud=baud,
        exchange_hz=exchange_hz,
        rate_hz=LOOP_HZ,
        calibration=calibration,
    )
    return rig.run(grasp_seconds(fingers) if seconds is None else seconds, probe=true_angles_probe)


def finger_metrics(res: Any, surface_deg: float) -> dict[str, float]:
    """Contact error, max penetration and oscillation of one finger's trace, deg."""
    true = np.asarray(res.probes["true_deg"])
    j = first_stop_index(true, START_DEG)
    stop = float(true[j]) if j >= 0 else math.nan
    sel = res.t_s >= res.t_s[-1] - OSC_WINDOW_S
    return {
        "surface_deg": surface_deg,
        "contact_error_deg": stop - surface_deg,
        "max_penetration_deg": float(max(0.0, true.max() - surface_deg)),
        "oscillation_deg": res.oscillation_last_reports_deg(LAST_REPORTS),
        "oscillation_true_deg": float(np.ptp(true[sel])),
        "rest_error_deg": float(np.mean(true[sel])) - surface_deg,
    }


def cost_scene(controller: str, baud: int, fingers: int) -> dict[str, Any]:
    """One grid point as its JSON scene (:func:`cost_point`'s input, no calibration)."""
    return {"controller": controller, "baud": int(baud), "fingers": int(fingers)}


def cost_point(scene: Mapping[str, Any]) -> dict[str, Any]:
    """One hand run; ``scene``: controller, baud, fingers, calibration (a dict)."""
    n = int(scene["fingers"])
    cal = _calibration(json.dumps(scene["calibration"], sort_keys=True))
    res = run_grasp(str(scene["controller"]), n, float(scene["baud"]), calibration=cal)
    return {
        "exchange_hz": res.exchange_hz,
        "exchange_every": res.exchange_every,
        "ceiling_hz": res.wire.ceiling_hz,
        "round_trip_s": res.wire.round_trip_s,
        "frame_bytes": res.wire.frame_bytes,
        "frames_sent": res.frames_sent,
        "replies": res.replies,
        "frames_lost": res.frames_lost,
        "invalid_bytes": res.invalid_bytes,
        "fingers": [
            finger_metrics(tr, s) for tr, s in zip(res.fingers, SURFACES_DEG[:n], strict=True)
        ],
        "ended_early": res.fingers[0].ended_early,
    }


def grid(quick: bool) -> list[dict[str, Any]]:
    """The scenes (controller x baud x N), without calibration."""
    bauds = QUICK_BAUDS if quick else BAUDS
    fingers = QUICK_FINGERS if quick else FINGERS
    return [cost_scene(c, b, n) for c in CONTROLLERS for b in bauds for n in fingers]


def run_grid(quick: bool, sweep_options: Any = None) -> list[dict[str, Any]]:
    """Sweep the grid (cached); one record per point: its scene keys and :func:`cost_point`."""
    from experiments.sweep import sweep
    from shared.blas import pin_blas_threads

    pin_blas_threads()
    cal = sweep(
        calibration_point,
        [{"calibration": "default"}],
        version="3",  # the accuracy sweep's: the same calibration, cached once
        options=sweep_options,
        workers=1,
        raise_on_error=True,
        desc="calibration",
    )[0]
    scenes = grid(quick)
    result = sweep(
        cost_point,
        [{**sc, "calibration": cal} for sc in scenes],
        version=VERSION,
        options=sweep_options,
        desc="finger cost",
    )
    records = []
    for sc, val in zip(scenes, result, strict=True):
        records.append({**sc, "result": val})
    return records


# -- tables ----------------------------------------------------------------------------


def load_data(path: Path = DATA_JSON) -> tuple[list[dict], dict[tuple[int, int], float]]:
    """The committed full run: its records and the bench frames/s written beside them."""
    payload = json.loads(Path(path).read_text())
    bench = {(int(b), int(n)): float(v) for b, n, v in payload.get("bench_frames_per_s", [])}
    return payload["records"], bench


def readme_markdown(path: Path = DATA_JSON) -> str:
    """The README's cost table, from the committed full run (:data:`DATA_JSON`)."""
    records, bench = load_data(path)
    return readme_table(summary_rows(records), bench)


def bench_frames_per_s(path: Path = BENCH_JSON) -> dict[tuple[int, int], float]:
    """``{(baud, N): frames/s}`` measured by bench/frame_rate.py ({} if it has not run)."""
    try:
        rows = json.loads(Path(path).read_text())["rows"]
        return {(int(r["baud"]), int(r["fingers"])): float(r["frames_per_s"]) for r in rows}
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def summary_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One row per (controller, baud, N): the rate and the fingers' accuracy summarised.

    ``contact_error_deg``: mean of ``|error|`` over the fingers;
    ``max_penetration_deg`` and ``oscillation_deg``: the worst finger's.
    Failed points (result None) are left out.
    """
    rows = []
    for rec in records:
        val = rec["result"]
        if val is None:
            continue
        fingers = val["fingers"]
        errs = np.array([f["contact_error_deg"] for f in fingers])
        rows.append(
            {
                "controller": rec["controller"],
                "baud": rec["baud"],
                "fingers": rec["fingers"],
                "exchange_hz": val["exchange_hz"],
                "ceiling_hz": val["ceiling_hz"],
                "contact_error_deg": float(np.nanmean(np.abs(errs))),
                "contact_error_worst_deg": float(np.nanmax(np.abs(errs))),
                "max_penetration_deg": max(f["max_penetration_deg"] for f in fingers),
                "oscillation_deg": max(f["oscillation_deg"] for f in fingers),
                "oscillation_true_deg": max(f["oscillation_true_deg"] for f in fingers),
                "frames_lost": val["frames_lost"],
            }
        )
    return rows


def _f(x: float, digits: int = 2) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def readme_table(rows: Sequence[Mapping[str, Any]], bench: Mapping | None = None) -> str:
    """The cost table (markdown): per baud and N, the rates, then per controller
    contact error / max penetration / oscillation (deg)."""
    by = {(r["controller"], r["baud"], r["fingers"]): r for r in rows}
    bench = bench or {}
    measured = "bench /s" if bench else "ceiling /s"
    head = f"| baud | N | lockstep /s | {measured} | " + " | ".join(
        f"{c}: error / penetration / oscillation" for c in CONTROLLERS
    )
    out = [head + " |", "|---|---|---|---|" + "---|" * len(CONTROLLERS)]
    keys = sorted({(r["baud"], r["fingers"]) for r in rows})
    for baud, n in keys:
        first = next(by[(c, baud, n)] for c in CONTROLLERS if (c, baud, n) in by)
        other = (
            f"{bench[(baud, n)]:.1f}"
            if (baud, n) in bench
            else f"{first['ceiling_hz']:.1f}" + (" (ceiling)" if bench else "")
        )
        cells = []
        for c in CONTROLLERS:
            r = by.get((c, baud, n))
            cells.append(
                "failed"
                if r is None
                else f"{_f(r['contact_error_deg'])} / {_f(r['max_penetration_deg'])} / "
                f"{_f(r['oscillation_deg'], 0)}"
            )
        rates = f"| {baud} | {n} | {first['exchange_hz']:.1f} | {other} | "
        out.append(rates + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def finger_table(records: Sequence[Mapping[str, Any]], baud: int) -> str:
    """Per finger at ``baud``: contact error (signed) / max penetration / oscillation, deg."""
    out = [
        "| controller | N | " + " | ".join(f"finger {i + 1}" for i in range(max(FINGERS))) + " |",
        "|---|---|" + "---|" * max(FINGERS),
    ]
    for rec in records:
        if rec["baud"] != baud or rec["result"] is None:
            continue
        cells = [
            f"{f['contact_error_deg']:+.2f} / {f['max_penetration_deg']:.2f} / "
            f"{f['oscillation_deg']:.0f}"
            for f in rec["result"]["fingers"]
        ]
        cells += [""] * (max(FINGERS) - len(cells))
        out.append(f"| {rec['controller']} | {rec['fingers']} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


# -- the figure --------------------------------------------------------------------------

_BAUD_STYLE = {9600: ("-", "o"), 19200: ("--", "s"), 57600: ("-.", "^"), 115200: (":", "D")}


def plot(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """Contact error, max penetration and oscillation against N: one line per baud and
    controller (the controller's colour, the baud's line style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.palette import controller_colour, controller_label

    metrics = (
        ("contact_error_deg", "|contact error|, mean over fingers (deg)"),
        ("max_penetration_deg", "max penetration, worst finger (deg)"),
        ("oscillation_deg", "oscillation, last 10 reports, worst finger (deg)"),
    )
    fig, axes = plt.subplots(1, len(metrics), figsize=(17, 4.8))
    bauds = sorted({r["baud"] for r in rows})
    for ax, (key, label) in zip(axes, metrics, strict=True):
        for ctl in CONTROLLERS:
            for baud in bauds:
                pts = sorted(
                    (r["fingers"], r[key])
                    for r in rows
                    if r["controller"] == ctl and r["baud"] == baud
                )
                if not pts:
                    continue
                ls, marker = _BAUD_STYLE.get(baud, ("-", "o"))
                ax.plot(
                    [p[0] for p in pts],
                    [p[1] for p in pts],
                    ls=ls,
                    marker=marker,
                    ms=4,
                    color=controller_colour(ctl),
                    label=f"{controller_label(ctl)}, {baud} baud",
                )
        ax.set_xlabel("fingers N on one link")
        ax.set_ylabel(label)
        ax.set_xticks(sorted({r["fingers"] for r in rows}))
        ax.grid(True, alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center right", fontsize=8, frameon=False)
    fig.suptitle(
        "What each finger costs: a rigid grasp at the paced exchange rate "
        "(colour: controller, line: baud; DECAFF-A's lines coincide)"
    )
    fig.tight_layout(rect=(0.0, 0.0, 0.88, 1.0))
    fig.savefig(path, dpi=90)
    plt.close(fig)


# -- the report section ------------------------------------------------------------------


def section_markdown(records: Sequence[Mapping[str, Any]], figure: str, bench: Mapping) -> str:
    rows = summary_rows(records)
    md = [
        "A hand closing on a rigid object (K = 7142 N/m), N = 1..5 fingers on one link, every "
        "finger its own haptic core, controller and contact model; one framed exchange per "
        "period, at the paced rate: the fastest whole number of 1 kHz loop cycles no shorter "
        "than a report frame plus its reply frame at 10 bits a byte. Finger i's surface is at "
        f"{', '.join(f'{s:g}' for s in SURFACES_DEG)} deg (the first N), each finger closing "
        f"from {START_DEG:g} deg to {PRESS_DEG:g} deg past it at {PEAK_SPEED_DEG_S:g} deg/s, "
        "arriving 70 ms after the one before. Contact error: true angle at the first stop "
        "minus the surface (mean |error| over the fingers); penetration: the worst finger's "
        "peak past its surface; oscillation: the worst finger's max − min of the last 10 "
        "betas sent.\n",
        f"![accuracy against fingers and baud]({figure})\n",
        "**Rate and accuracy against N and baud** (deg; the bench column is "
        + (
            "`./run bench frame_rate`'s frames/s over a real socat pair)"
            if bench
            else "the wire's ceiling: `./run bench frame_rate` has not been run here)"
        )
        + "\n",
        readme_table(rows, bench),
        "\nThe fingers share only the exchange period and the wire delay: finger i of N "
        "runs exactly as a lone finger at that period and delay (tested trace for trace), "
        "so a finger's cost is the rate it takes from the others. DECAFF-A holds every "
        "finger at its surface whatever N and baud; traditional's penetration grows as the "
        "rate falls with N (at 9600 baud most); DECAFF-B's latch needs beta' T under its "
        "zone, which a lower rate makes harder.\n",
    ]
    for baud in sorted({r["baud"] for r in records}):
        md.append(
            f"\n**Per finger at {baud} baud** (signed contact error / max penetration / "
            "oscillation, deg)\n"
        )
        md.append(finger_table(records, baud))
    return "\n".join(md)


def build(out_dir: Path, *, quick: bool = False, sweep_options: Any = None) -> dict[str, Any]:
    """Run the grid (cached), write the figure into ``out_dir``, return the section."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records = run_grid(quick, sweep_options)
    rows = summary_rows(records)
    bench = bench_frames_per_s()
    figure = "finger_cost.png"
    plot(out_dir / figure, rows)
    failures = sum(1 for r in records if r["result"] is None)
    worst = {
        c: max((r["max_penetration_deg"] for r in rows if r["controller"] == c), default=math.nan)
        for c in CONTROLLERS
    }
    return {
        "title": "What each finger costs",
        "markdown": section_markdown(records, figure, bench),
        "figures": [figure],
        "data": {
            "rows": rows,
            "records": records,
            "failures": failures,
            "bench_frames_per_s": {f"{b} {n}": v for (b, n), v in bench.items()},
            "seconds": time.perf_counter() - t0,
        },
        "headline": [
            "finger cost: worst penetration over N and baud "
            + ", ".join(f"{c} {_f(worst[c])} deg" for c in CONTROLLERS)
        ],
    }


# -- command line ----------------------------------------------------------------------------


def add_arguments(p: argparse.ArgumentParser) -> None:
    from experiments.sweep import add_sweep_arguments

    p.description = __doc__.splitlines()[0]
    repo = Path(__file__).resolve().parent.parent
    p.add_argument(
        "--out", type=Path, default=repo / "out" / "finger_cost", help="output folder"
    )
    p.add_argument("--quick", action="store_true", help=f"bauds {QUICK_BAUDS}, N {QUICK_FINGERS}")
    p.add_argument(
        "--data", type=Path, default=None, help="also write the per-point results to this JSON"
    )
    p.add_argument(
        "--readme-figure",
        type=Path,
        default=None,
        help=f"also draw the figure here (the README's is {README_FIGURE.relative_to(repo)})",
    )
    add_sweep_arguments(p)


def run_from_args(args: argparse.Namespace) -> int:
    from experiments.sweep import sweep_options_from_args

    section = build(args.out, quick=args.quick, sweep_options=sweep_options_from_args(args))
    (args.out / "finger_cost.md").write_text(section["markdown"])
    records = section["data"]["records"]
    if args.data is not None:
        bench = [[b, n, v] for (b, n), v in sorted(bench_frames_per_s().items())]
        payload = {
            "quick": bool(args.quick),
            "version": VERSION,
            "bench_frames_per_s": bench,
            "records": records,
        }
        args.data.write_text(json.dumps(payload, indent=1) + "\n")
    if args.readme_figure is not None:
        plot(args.readme_figure, section["data"]["rows"])
    print(readme_table(section["data"]["rows"], bench_frames_per_s()))
    print(f"finger cost: {args.out / 'finger_cost.md'}", file=sys.stderr)
    return 1 if section["data"]["failures"] else 0
