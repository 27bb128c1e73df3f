"""The RRR arm on a rigid 3-D wall and box: DECAFF-A, DECAFF-B (with and
without the brake) and traditional control at S = 11, 29 and 100 Hz.

Rules of this module: every number comes from the closed loop of
:mod:`experiments.multidof_loop` (the RRR arm's joint-space dynamics, the
display's per-joint pre-contact each exchange over a 2.08 ms wire, the
per-joint laws of :mod:`haptic_pc.bilateral` at 1 kHz), each cell a scene
built through :func:`simulation.mechanisms.scene.parse_multidof` (the scene
files' validation). The full grid is kept in
``experiments/data/multidof_rrr.json`` and its table is in docs/multidof.md ("The
RRR arm on a rigid wall and box"); ``--quick`` runs two of its cells, which
the tests compare with the kept ones. Run: ``python -m experiments.multidof_rrr
OUT.json`` (about two minutes), or ``./run report`` (the section).

The cells: the arm at ``beta = (40, -20, 0) deg`` (the tip at 238.8, 0,
42.1 mm); the **wall** a plane 20 mm ahead in +x, the hand's intent 30 mm
ahead (10 mm past it: a 1 N press through the 100 N/m hand); the **box**
with its near face 20 mm ahead (x 20..40, y -10..30, z -25..15 mm from the
start tip), the intent (30, 8, -6) mm (all three joints move). The intent is
reached along a smooth path in 0.6 s and held to 2 s. DECAFF-B's zone: the
bounding cube, 10 mm from the tip to each face; ``alpha_star`` = 4 deg per
joint (10 mm at the 0.14 m links), alpha_max 50 deg; the brake's epsilon
0.01 deg. Traditional's display spring 2000 N/m and damper 5 N s/m (a
quarter of the finger's 7142 N/m: stiffer only oscillates harder), the motor
limit 0.8 N m per joint (the finger's 10 N on the 0.08 m lever).

Measured at the tip (:mod:`experiments.multidof_loop`): ``contact_error_mm``
(where the device first resisted, signed: < 0 inside), ``rest_error_mm``
(where the tip rests, the mean over the last 0.25 s), ``max_penetration_mm``
and ``oscillation_mm`` (max - min over the last 0.25 s, the hand held).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from simulation.mechanisms.scene import parse_multidof

from .multidof_loop import run_multidof

__all__ = ["CELLS", "QUICK_CELLS", "build", "measure", "run_cell", "table_markdown"]

DATA = Path(__file__).resolve().parent / "data" / "multidof_rrr.json"
VERSION = "multidof_rrr-1"
RATES = (11.0, 29.0, 100.0)
#: (label, controller, brake)
CONTROLS = (
    ("DECAFF-A", "decaff-a", False),
    ("DECAFF-B", "decaff-b", False),
    ("DECAFF-B + brake", "decaff-b", True),
    ("traditional", "traditional", False),
)
SHAPES = {
    "wall": (
        {"kind": "plane", "point_mm": [20.0, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]},
        [30.0, 0.0, 0.0],
    ),
    "box": (
        {"kind": "box", "center_mm": [30.0, 10.0, -5.0], "half_mm": [10.0, 20.0, 20.0]},
        [30.0, 8.0, -6.0],
    ),
}
CELLS = [
    {"shape": s, "label": lab, "controller": c, "brake": b, "rate_hz": r}
    for s in SHAPES
    for lab, c, b in CONTROLS
    for r in RATES
]
QUICK_CELLS = [
    c for c in CELLS if c["shape"] == "wall" and c["rate_hz"] == 29.0 and c["label"] in
    ("DECAFF-A", "traditional")
]  # fmt: skip
KEYS = ("contact_error_mm", "rest_error_mm", "max_penetration_mm", "oscillation_mm", "peak_force_n",
        "energy_injected_fraction", "energy_injected_j", "energy_exchanged_j", "braked_cycles",
        "brake_slips", "overloads")  # fmt: skip


def cell_scene(cell: dict[str, Any]):
    shape, goal = SHAPES[cell["shape"]]
    raw = {
        "scene": {
            "name": f"rrr_{cell['shape']}_{cell['controller']}_{cell['rate_hz']:g}",
            "duration_s": 2.0,
            "mechanism": "rrr",
            "controller": cell["controller"],
            "brake": cell["brake"],
            "exchange_rate_hz": cell["rate_hz"],
        },
        "start": {"q_deg": [40.0, -20.0, 0.0]},
        "operator": {"goal_mm": goal, "approach_s": 0.6},
        "control": {
            "zone_mm": 10.0,
            "zone_kind": "cube",
            "alpha_star_deg": 4.0,
            "alpha_max_deg": 50.0,
            "brake_epsilon_deg": 0.01,
        },  # fmt: skip
        "shape": [shape],
    }
    return parse_multidof(raw, "multidof_rrr")


def run_cell(cell: dict[str, Any]) -> dict[str, Any]:
    """One cell's figures (a sweep point: plain dict in, plain dict out)."""
    report = run_multidof(cell_scene(cell))
    return {**cell, **{k: report[k] for k in KEYS}, "finite": report["finite"]}


def measure(cells: list[dict[str, Any]], sweep_options: Any = None) -> list[dict[str, Any]]:
    from .sweep import sweep

    result = sweep(run_cell, cells, version=VERSION, options=sweep_options, desc="multidof_rrr")
    return [r for r in result if r is not None]


def _fmt(v: float | None) -> str:
    if v is None:
        return "none"
    return f"{v:.3f}" if abs(v) < 100 else f"{v:.0f}"


def table_markdown(rows: list[dict[str, Any]]) -> str:
    """Per surface, controller and S: the tip's contact error, rest error, max
    penetration and oscillation (mm)."""
    lines = [
        "| surface | controller | S (Hz) | contact error (mm) | rest error (mm) "
        "| max penetration (mm) | oscillation (mm) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for shape in SHAPES:
        for lab, _, _ in CONTROLS:
            for r in RATES:
                got = [x for x in rows if x["shape"] == shape and x["label"] == lab
                       and x["rate_hz"] == r]  # fmt: skip
                if not got:
                    continue
                x = got[0]
                lines.append(
                    f"| {shape} | {lab} | {r:g} | {_fmt(x['contact_error_mm'])} | "
                    f"{_fmt(x['rest_error_mm'])} | {_fmt(x['max_penetration_mm'])} | "
                    f"{_fmt(x['oscillation_mm'])} |"
                )
    return "\n".join(lines) + "\n"


def _plot(path: Path, rows: list[dict[str, Any]]) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=False)
    for ax, key, title in (
        (axes[0], "max_penetration_mm", "max penetration (mm)"),
        (axes[1], "oscillation_mm", "oscillation at rest (mm)"),
    ):
        for shape, style in (("wall", "-o"), ("box", "--s")):
            for lab, _, _ in CONTROLS:
                pts = sorted(
                    (x["rate_hz"], max(x[key], 1e-4))
                    for x in rows
                    if x["shape"] == shape and x["label"] == lab
                )
                if pts:
                    ax.plot(*zip(*pts, strict=True), style, label=f"{lab}, {shape}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("exchange rate S (Hz)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=7)
    fig.suptitle("RRR arm on a rigid wall and box (floor 1e-4 mm)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build(out_dir: Path, *, quick: bool = False, sweep_options: Any = None) -> dict[str, Any]:
    """The report section: the grid (``quick``: two cells) as a table and a figure."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = measure(QUICK_CELLS if quick else CELLS, sweep_options)
    figure = "multidof_rrr.png"
    _plot(out_dir / figure, rows)
    wall_a = [x for x in rows if x["shape"] == "wall" and x["label"] == "DECAFF-A"]
    wall_t = [x for x in rows if x["shape"] == "wall" and x["label"] == "traditional"]
    md = [
        "The RRR (Phantom-like) arm, its joint-space dynamics integrated with a verified "
        "error bound, pressed 10 mm past a rigid wall and into a rigid box; the display "
        "sends each joint's pre-contact every exchange (S), over a 2.08 ms wire; the "
        "per-joint DECAFF laws run at 1 kHz. "
        "DECAFF-A's per-joint angles come from the exact pre-contact solve of the tip's "
        "displacement to the nearest surface point; DECAFF-B latches on the bounding "
        "cube's entry; traditional pushes only after penetration (F = K x + B x', "
        "2000 N/m, 5 N s/m, at the exchange rate).",
        "",
        table_markdown(rows),
        f"![RRR arm: penetration and oscillation against S]({figure})",
        "",
    ]
    data = {"rows": rows}
    headline = []
    if wall_a and wall_t:
        worst_a = max(x["max_penetration_mm"] for x in wall_a)
        best_t = min(x["max_penetration_mm"] for x in wall_t)
        data.update(decaff_a_worst_penetration_mm=worst_a, traditional_best_penetration_mm=best_t)
        headline.append(
            f"multidof_rrr: DECAFF-A penetrates at most {worst_a:.3f} mm, traditional at "
            f"least {best_t:.1f} mm"
        )
    return {
        "title": "The RRR arm on a rigid wall and box",
        "markdown": "\n".join(md),
        "figures": [figure],
        "data": data,
        "headline": headline,
    }


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m experiments.multidof_rrr OUT.json", file=sys.stderr)
        return 2
    total = len(CELLS)
    rows = []
    for i, cell in enumerate(CELLS, 1):  # one at a time, with progress
        rows.append(run_cell(cell))
        print(f"multidof_rrr: {i}/{total} {cell}", file=sys.stderr, flush=True)
    bad = [r for r in rows if not r["finite"] or not math.isfinite(r["max_penetration_mm"])]
    Path(args[0]).write_text(json.dumps({"version": VERSION, "rows": rows}, indent=1) + "\n")
    print(table_markdown(rows))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
