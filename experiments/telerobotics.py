"""The report's ``telerobotics`` section: tele-operated grasps of the MuJoCo slave robot.

The comparison the source predicts (§1 fig. 1.5, §2.3-2.4, §3.6, §5.2.1): traditional
force-reflecting tele-operation (position forward, sensed force back, the drum 0.5 deg
ahead) against DECAFF-B with the robot's binary proximity sensor and DECAFF-A with its
distance sensor, in lockstep (:func:`lockstep.robot.run_robot_grasp`), over the grid

* operator closing speed (peak) 150, 300, 600, 1200 deg/s,
* robot servo bandwidth 2, 5, 20 Hz (the ``robot_slow`` scene otherwise),
* link delay 0, 20, 100 ms each way (added to the 9600-baud wire's round trip).

Measured per cell (:mod:`robot_pc.grasp`): the robot's peak contact force / its steady
grasp force, the operator's overshoot past the angle at which the robot touched, the
time from the start of the grasp to a steady grasp, and whether the loop is stable
(the operator's finger spread at most 1 deg over the last second). ``--quick`` runs
600 deg/s, 5 Hz, 0 ms only, with the device's nominal calibration.

``python -m experiments.telerobotics [--quick] [--out DIR]`` builds the section alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import sys
import time
from pathlib import Path

__all__ = ["BANDWIDTHS_HZ", "DELAYS_MS", "SPEEDS_DEG_S", "build", "run_grid"]

SPEEDS_DEG_S = (150.0, 300.0, 600.0, 1200.0)
BANDWIDTHS_HZ = (2.0, 5.0, 20.0)
DELAYS_MS = (0.0, 20.0, 100.0)
SECONDS = 4.0
FORCE_SCALE = 0.25
DEPTH_DEG = 20.0
SCENE = "robot_slow"


def _scene(bandwidth_hz: float):
    from robot_pc.scene import load_robot_scene
    from shared.scene_files import resolve_scene

    base = load_robot_scene(resolve_scene(SCENE))
    finger = dataclasses.replace(base.finger, servo_bandwidth_hz=bandwidth_hz)
    return dataclasses.replace(base, finger=finger)


def run_grid(
    speeds=SPEEDS_DEG_S, bandwidths=BANDWIDTHS_HZ, delays=DELAYS_MS, *, nominal: bool = False,
    progress: bool = True,
) -> list[dict]:  # fmt: skip
    """Every cell of the grid, each controller: a list of flat rows."""
    from lockstep.robot import CONTROLLERS, run_robot_grasp

    cells = list(itertools.product(bandwidths, delays, speeds, CONTROLLERS))
    rows = []
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(cells), desc="telerobotics", file=sys.stderr, leave=False)
        except ImportError:
            bar = None
    scenes = {bw: _scene(bw) for bw in bandwidths}
    for bw, delay, speed, controller in cells:
        g = run_robot_grasp(
            controller, scenes[bw], closing_deg_s=speed, depth_deg=DEPTH_DEG, seconds=SECONDS,
            link_delay_s=delay / 1000.0, force_scale=FORCE_SCALE, nominal_calibration=nominal,
        )  # fmt: skip
        m = g.metrics
        rows.append({
            "controller": controller, "closing_speed_deg_s": speed, "servo_bandwidth_hz": bw,
            "link_delay_ms": delay, **m.as_dict(), "invalid_bytes": g.result.invalid_bytes,
        })  # fmt: skip
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return rows


def _fmt(v, spec: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def _table(rows: list[dict]) -> str:
    head = (
        "| servo | delay each way | speed | controller | peak force | grasp force | "
        "peak / grasp | overshoot | grasp time | stable |\n"
        "|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"| {r['servo_bandwidth_hz']:g} Hz | {r['link_delay_ms']:g} ms | "
            f"{r['closing_speed_deg_s']:g} deg/s | {r['controller']} | "
            f"{_fmt(r['robot_peak_force_n'], '.2f')} N | {_fmt(r['robot_grasp_force_n'], '.2f')} N"
            f" | {_fmt(r['peak_over_grasp'], '.2f')} | {_fmt(r['overshoot_deg'], '+.1f')} deg | "
            f"{_fmt(r['grasp_time_s'], '.2f')} s | {'yes' if r['stable'] else 'no'} |"
        )
    return "\n".join(lines)


def _figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.palette import controller_colour, controller_label

    bws = sorted({r["servo_bandwidth_hz"] for r in rows})
    delays = sorted({r["link_delay_ms"] for r in rows})
    fig, axes = plt.subplots(
        len(bws), len(delays), figsize=(3.4 * len(delays), 2.6 * len(bws)), squeeze=False,
        sharex=True,
    )  # fmt: skip
    for i, bw in enumerate(bws):
        for j, d in enumerate(delays):
            ax = axes[i][j]
            for c in ("traditional", "decaff-b", "decaff-a"):
                sel = sorted(
                    (r for r in rows if r["controller"] == c and r["servo_bandwidth_hz"] == bw
                     and r["link_delay_ms"] == d),
                    key=lambda r: r["closing_speed_deg_s"],
                )  # fmt: skip
                if not sel:
                    continue
                ax.plot([r["closing_speed_deg_s"] for r in sel],
                        [r["robot_peak_force_n"] for r in sel], "o-",
                        color=controller_colour(c), label=controller_label(c), ms=3)  # fmt: skip
            ax.set_title(f"servo {bw:g} Hz, delay {d:g} ms", fontsize=8)
            ax.set_xscale("log")
            speeds = sorted({r["closing_speed_deg_s"] for r in rows})
            ax.set_xticks(speeds, [f"{v:g}" for v in speeds])
            ax.minorticks_off()
            ax.set_ylim(bottom=0.0)
            if i == len(bws) - 1:
                ax.set_xlabel("closing speed (deg/s)", fontsize=8)
            if j == 0:
                ax.set_ylabel("robot peak force (N)", fontsize=8)
            ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def build(out_dir: Path, *, quick: bool = False, sweep_options: object = None) -> dict:
    """The section: the grid's table and figure (``quick``: one cell, nominal calibration)."""
    t0 = time.perf_counter()
    if quick:
        rows = run_grid((600.0,), (5.0,), (0.0,), nominal=True)
    else:
        rows = run_grid()
    seconds = time.perf_counter() - t0
    fig = Path(out_dir) / "telerobotics_peak_force.png"
    _figure(rows, fig)
    stamp = time.strftime("%Y-%m-%d")
    n = len({(r["servo_bandwidth_hz"], r["link_delay_ms"], r["closing_speed_deg_s"])
             for r in rows})  # fmt: skip
    md = f"""
Tele-operated grasps of the MuJoCo slave robot (`robot_pc`, scene `{SCENE}`: one
robotic finger, object at 60 deg, K 20000 N/m, a 10 deg proximity sensor), each
controller in lockstep with the simulated operator closing {DEPTH_DEG:g} deg past the
object, the reflected force {FORCE_SCALE:g} x the robot's, {SECONDS:g} s a grasp, S = 29 Hz.
{n} cells x 3 controllers, built {stamp} in {seconds:.0f} s
{"(quick: one cell, the nominal calibration)" if quick else ""}.

![robot peak force against closing speed](telerobotics_peak_force.png)

*Peak robot contact force against the operator's closing speed, per servo bandwidth
(rows) and link delay each way (columns).*

{_table(rows)}

*Peak / grasp: the robot's peak contact force over its steady grasp force (median over
the last second); overshoot: the operator's finger past the robot's angle at first
touch; grasp time: from the start of the closing motion to the force staying within
10 % of the steady grasp; stable: the operator's finger within 1 deg over the last
second. "-": no steady grasp (the loop oscillated or the robot let go).*
"""
    data = {"rows": rows, "seconds": seconds, "quick": quick}
    (Path(out_dir) / "telerobotics.json").write_text(json.dumps(data, indent=1) + "\n")
    return {
        "title": "Tele-robotics: the slave robot",
        "markdown": md,
        "figures": [fig.name],
        "data": {"cells": n, "runs": len(rows)},
        "headline": [f"telerobotics: {len(rows)} lockstep grasps in {seconds:.0f} s"],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.telerobotics", description=__doc__)
    p.add_argument("--out", type=Path, default=Path("report"), help="output folder")
    p.add_argument("--quick", action="store_true", help="one cell (600 deg/s, 5 Hz, 0 ms)")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    section = build(args.out, quick=args.quick)
    (args.out / "telerobotics.md").write_text(section["markdown"])
    print(f"telerobotics: {args.out / 'telerobotics.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
