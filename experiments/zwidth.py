"""The Z-width map (Colgate & Brown 1994): which soft surfaces each controller renders stably.

Rules of this module: one lockstep run per cell (:func:`zwidth_point`, module
level for :func:`experiments.sweep.sweep`, cached and parallel), the
simulated finger under the hold operator (intent ``PRESS_DEG`` past the
surface, from rest at 20 deg), the real haptic_pc controllers and vr_pc
contact model. :func:`build` is the report's section and what ``./run bench
zwidth`` calls.

Per cell (controller, S, K, B):

* ``spread_deg``: max - min of the simulated finger's **true** angle over the
  last ``WINDOW_S`` (1.5 s) of the run; ``stable`` = spread <= 1 deg;
* ``rest_deg``: the median calibrated beta over that window minus the
  surface (the frame the device latches and renders in, as the demo reports
  it), and ``rest_true_deg`` the same for the true angle (the scripted
  calibration reads about 1.1 deg high at 60 deg; the true surface the
  device renders then sits that much short of 60 true deg);
* ``rest_equilibrium_deg``: the series-spring rest of the rendered K under the
  hold's 10 deg press (:func:`shared.render_guard.rest_equilibrium_deg`; 0 for
  a stop);
* ``rendered_as``: ``local`` (the device's loop), ``display`` (the display's
  force code at the exchange) or ``stop`` (the drum held as a position stop:
  DECAFF-A and -B on a surface the wire calls rigid, the local rendering's
  guard above what its loop holds);
* ``model_rho``, ``model_stable``: the exact discrete model of what was
  rendered on the simulated finger's own hand (:func:`shared.render_guard.
  spectral_radius`: the display's law at the exchange period, velocity over
  one exchange; the local law at 1 ms, velocity over 10 cycles; a stop is 0).
  The guard itself asks the same of a livelier hand too (conservative); the
  map compares the measured verdict with the nominal model's.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["build", "grid", "zwidth_point"]

VERSION = "2"
CONTROLLERS = ("traditional", "decaff-a", "decaff-a-local", "decaff-b")
STIFFNESS = (10.0, 30.0, 100.0, 300.0, 1000.0, 3000.0, 7142.0, 20000.0)
DAMPING = (0.0, 0.5, 5.0, 50.0, 650.0)
RATES = (11.0, 29.0, 100.0)
QUICK_RATES = (29.0,)
SURFACE_DEG = 60.0
PRESS_DEG = 10.0
SECONDS = 4.0
WINDOW_S = 1.5
STABLE_SPREAD_DEG = 1.0


def grid(quick: bool = False) -> list[dict[str, Any]]:
    """Every cell's scene (controller, exchange_hz, k_n_per_m, b_n_s_per_m)."""
    rates = QUICK_RATES if quick else RATES
    return [
        {"controller": c, "exchange_hz": s, "k_n_per_m": k, "b_n_s_per_m": b}
        for c in CONTROLLERS
        for s in rates
        for b in DAMPING
        for k in STIFFNESS
    ]


def zwidth_point(scene: dict[str, Any]) -> dict[str, Any]:
    """One cell's run and model verdict (module docstring)."""
    from lockstep.builder import build_simulated, true_angles_probe
    from shared.render_guard import HandModel, rest_equilibrium_deg, spectral_radius
    from shared.spec import DEVICE
    from vr_pc.contact_model import Surface, surface_is_rigid

    ctl, hz = scene["controller"], float(scene["exchange_hz"])
    k, b = float(scene["k_n_per_m"]), float(scene["b_n_s_per_m"])
    op = {"surface_deg": SURFACE_DEG, "depth_deg": PRESS_DEG, "hold_s": SECONDS}
    rig = build_simulated(
        ctl, Surface(SURFACE_DEG, k, b), "press_and_hold", operator_params=op, exchange_hz=hz
    )
    res = rig.run(SECONDS, probe=true_angles_probe)
    t = np.asarray(res.t_s)
    last = t >= t[-1] - WINDOW_S
    true_deg = np.asarray(res.probes["true_deg"])[last]
    beta = np.asarray(res.beta_deg)[last]
    spread = float(np.ptp(true_deg))
    period = rig.core.config.exchange_period_s
    r = getattr(rig.controller, "rendering", None)
    hand = HandModel()
    if r is not None:
        rendered_as, k_r, b_r = r.rendered_as, r.k_n_per_m, r.b_n_s_per_m
        rho = (
            0.0
            if rendered_as == "stop"
            else spectral_radius(k_r, b_r, DEVICE.control_period_s, DEVICE.velocity_window, hand)
        )
        # the display's guard chose what it announced (and says why); the device's guard
        # then renders it as announced, or says why not
        shown = getattr(rig.model, "rendering", None)
        reason = r.reason or (shown.reason if shown is not None else "")
    else:
        rigid = ctl != "traditional" and surface_is_rigid(k)
        rendered_as, k_r, b_r = ("stop" if rigid else "display"), k, b
        rho = 0.0 if rigid else spectral_radius(k, b, period, 1, hand)
        reason = ""
    eq = 0.0 if rendered_as == "stop" else rest_equilibrium_deg(k_r, PRESS_DEG)
    return {
        "controller": ctl,
        "exchange_hz": hz,
        "k_n_per_m": k,
        "b_n_s_per_m": b,
        "rendered_as": rendered_as,
        "rendered_k_n_per_m": k_r,
        "rendered_b_n_s_per_m": b_r,
        "reason": reason,
        "spread_deg": spread,
        "rest_deg": float(np.median(beta)) - SURFACE_DEG,
        "rest_true_deg": float(np.median(true_deg)) - SURFACE_DEG,
        "rest_equilibrium_deg": eq,
        "stable": spread <= STABLE_SPREAD_DEG,
        "model_stable": rho < 1.0,
        "model_rho": rho,
        "guard_notes": sum(1 for _, e in res.events if e.startswith("rendering:")),
    }


def rests_within(c: dict[str, Any]) -> bool:
    """The cell rests within 10 % (at least 0.2 deg) of its series-spring rest."""
    eq = c["rest_equilibrium_deg"]
    return c["stable"] and abs(c["rest_deg"] - eq) <= max(0.1 * eq, 0.2)


def summarise(cells: list[dict[str, Any]]) -> dict[str, Any]:
    """The map's figures: agreement, the largest soft K per controller and S, the local
    rendering's cells with B <= 5."""
    agree = [c["stable"] == c["model_stable"] for c in cells]
    out: dict[str, Any] = {
        "cells": len(cells),
        "agreement": float(np.mean(agree)) if agree else math.nan,
        "disagree": [
            {k: c[k] for k in ("controller", "exchange_hz", "k_n_per_m", "b_n_s_per_m")}
            for c, ok in zip(cells, agree, strict=True)
            if not ok
        ],
        "largest_soft_k": {},
        "largest_stable_soft_k": {},
    }
    for ctl in CONTROLLERS:
        for hz in sorted({c["exchange_hz"] for c in cells}):
            sel = [
                c
                for c in cells
                if c["controller"] == ctl and c["exchange_hz"] == hz and c["rendered_as"] != "stop"
            ]
            soft = [c["k_n_per_m"] for c in sel if rests_within(c)]
            stable = [c["k_n_per_m"] for c in sel if c["stable"]]
            out["largest_soft_k"][f"{ctl}@{hz:g}"] = max(soft) if soft else None
            out["largest_stable_soft_k"][f"{ctl}@{hz:g}"] = max(stable) if stable else None
    local = [c for c in cells if c["controller"] == "decaff-a-local" and c["b_n_s_per_m"] <= 5.0]
    out["local_b_le_5_stable"] = sum(c["stable"] for c in local)
    out["local_b_le_5_cells"] = len(local)
    return out


def _k_boundary(period: float, n: int, k_hi: float = 1e6) -> float:
    """The largest K stable with B = 0 on the nominal hand, N/m."""
    from shared.render_guard import spectral_radius

    lo, hi = 1.0, k_hi
    if spectral_radius(hi, 0.0, period, n) < 1.0:
        return math.inf
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if spectral_radius(mid, 0.0, period, n) < 1.0 else (lo, mid)
        if hi - lo <= 1e-3 * hi:
            break
    return lo


def limits() -> list[dict[str, Any]]:
    """What limits a rendering: the model's largest stable K (B = 0) and largest stable B
    (K = 300 N/m) for the display's law at each S and the local law at the device's loop."""
    rows = []
    loops = [("display", 1.0 / hz, 1, f"display's force code, S = {hz:g} Hz") for hz in RATES]
    loops[:] = [(w, round(1000.0 * p) / 1000.0, n, d) for w, p, n, d in loops]
    loops += [
        ("local", 1e-3, 10, "local, 1 kHz loop, beta' over 10 cycles (today)"),
        ("local", 1e-3, 1, "local, 1 kHz loop, beta' over 1 cycle"),
        ("local", 2e-3, 5, "local, 500 Hz loop, beta' over 5 cycles"),
    ]
    for where, period, n, desc in loops:
        rows.append(
            {
                "loop": desc,
                "rendered_as": where,
                "period_s": period,
                "velocity_window": n,
                "k_max_n_per_m": _k_boundary(period, n),
                "b_max_at_300_n_s_per_m": _b_boundary(300.0, period, n),
            }
        )
    return rows


def limits_markdown(rows: list[dict[str, Any]]) -> str:
    out = [
        "| loop | largest stable K at B = 0 (N/m) | largest stable B at K = 300 N/m (N·s/m) |",
        "|---|---|---|",
    ]
    for r in rows:
        b = r["b_max_at_300_n_s_per_m"]
        out.append(f"| {r['loop']} | {r['k_max_n_per_m']:.4g} | {b:.3g} |")
    return "\n".join(out) + "\n"


def _b_boundary(k: float, period: float, n: int, b_hi: float = 1e4) -> float:
    """The largest stable B at K on the nominal hand (0 when K itself is not; NaN above)."""
    from shared.render_guard import spectral_radius

    if spectral_radius(k, 0.0, period, n) >= 1.0:
        return 0.0
    if spectral_radius(k, b_hi, period, n) < 1.0:
        return math.nan
    lo, hi = 0.0, b_hi
    for _ in range(40):
        mid = math.sqrt(max(lo, 1e-3) * hi)
        lo, hi = (mid, hi) if spectral_radius(k, mid, period, n) < 1.0 else (lo, mid)
        if hi - lo <= 1e-3 * hi:
            break
    return lo


def plot(path: Path, cells: list[dict[str, Any]]) -> None:
    """One panel per controller (rows: S), measured cells and the model's boundary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.palette import controller_colour
    from shared.spec import DEVICE

    rates = sorted({c["exchange_hz"] for c in cells})
    fig, axes = plt.subplots(
        len(rates), len(CONTROLLERS), figsize=(4.2 * len(CONTROLLERS), 3.6 * len(rates)),
        squeeze=False, sharex=True, sharey=True,
    )  # fmt: skip
    kf = np.logspace(1, math.log10(20000.0), 40)
    marks = {"display": "o", "local": "D", "stop": "s"}
    for i, hz in enumerate(rates):
        period = round(1000.0 / hz) / 1000.0
        for j, ctl in enumerate(CONTROLLERS):
            ax = axes[i][j]
            local = ctl == "decaff-a-local"
            p, n = (DEVICE.control_period_s, DEVICE.velocity_window) if local else (period, 1)
            bb = np.array([_b_boundary(k, p, n) for k in kf])
            ax.plot(kf, np.where(np.isnan(bb), 1e4, bb), "k-", lw=1.5, label="model ρ = 1")
            ax.fill_between(kf, 0, np.where(np.isnan(bb), 1e4, bb), color="#e5f5e0")
            for as_, m in marks.items():
                for ok, face in (
                    (True, controller_colour(ctl.replace("-local", ""))),
                    (False, "none"),
                ):
                    sel = [
                        c for c in cells
                        if c["controller"] == ctl and c["exchange_hz"] == hz
                        and c["rendered_as"] == as_ and c["stable"] == ok
                    ]  # fmt: skip
                    if sel:
                        ax.scatter(
                            [c["k_n_per_m"] for c in sel], [c["b_n_s_per_m"] for c in sel],
                            marker=m, s=40, facecolors=face,
                            edgecolors=controller_colour(ctl.replace("-local", "")),
                            label=f"{as_}, {'stable' if ok else 'limit cycle'}", zorder=3,
                        )  # fmt: skip
            ax.set_xscale("log")
            ax.set_yscale("symlog", linthresh=0.5)
            ax.set_ylim(0, 2000)
            label = "DECAFF-A local" if local else ctl
            ax.set_title(f"{label}, S = {hz:g} Hz", fontsize=10)
            if i == len(rates) - 1:
                ax.set_xlabel("K (N/m)")
            if j == 0:
                ax.set_ylabel("B (N·s/m)")
            ax.legend(fontsize=6, loc="upper left")
    fig.suptitle(
        "Z-width: filled = stable (spread <= 1 deg over the last 1.5 s), open = limit cycle; "
        "green: the model's stable region"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def markdown(cells: list[dict[str, Any]], s: dict[str, Any], figure: str) -> str:
    lines = [
        "The Z-width map (Colgate & Brown 1994): the hold operator presses the simulated finger "
        f"{PRESS_DEG:g} deg past a surface at {SURFACE_DEG:g} deg; a cell is stable when the "
        f"true finger angle spreads by at most {STABLE_SPREAD_DEG:g} deg over the last "
        f"{WINDOW_S:g} s of {SECONDS:g} s. The model: the exact discrete contact loop "
        "(shared.render_guard) of what was rendered. DECAFF-A local renders F = K x + B x′ at "
        "the device's 1 kHz loop (the `local` coding), the others by the display's force "
        "code once an exchange.\n",
        f"![Z-width map]({figure})\n",
        "What limits each rendering (the model on the simulated finger's hand): the display's "
        "law is bounded by the exchange period, the local law by the device's own loop and "
        "its velocity estimate (PWM is one relay state a control cycle, so the loop period "
        "is the PWM period too).\n",
        limits_markdown(limits()),
        f"**Model and measurement agree in {100 * s['agreement']:.1f} %** of {s['cells']} "
        f"cells. DECAFF-A local, B <= 5 N·s/m: {s['local_b_le_5_stable']} of "
        f"{s['local_b_le_5_cells']} cells stable.\n",
        "| controller @ S (Hz) | largest K stable (N/m) | largest K resting within 10 % of "
        "its series-spring rest (N/m) |",
        "|---|---|---|",
    ]
    for key, v in s["largest_soft_k"].items():
        st = s["largest_stable_soft_k"][key]
        lines.append(f"| {key} | {st if st is not None else '-'} | {v if v is not None else '-'} |")
    lines.append("")
    lines.append(
        "| controller | S | K | B | rendered | spread (deg) | rest (deg) | rest eq. (deg) | "
        "stable | model ρ |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|---|")
    for c in cells:
        lines.append(
            f"| {c['controller']} | {c['exchange_hz']:g} | {c['k_n_per_m']:g} | "
            f"{c['b_n_s_per_m']:g} | {c['rendered_as']} | {c['spread_deg']:.2f} | "
            f"{c['rest_deg']:.2f} | {c['rest_equilibrium_deg']:.2f} | "
            f"{'yes' if c['stable'] else 'no'} | {c['model_rho']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def build(out_dir: Path, *, quick: bool = False, sweep_options: Any = None) -> dict[str, Any]:
    """Run the grid, write ``zwidth.json`` and ``zwidth.png`` into ``out_dir``, return the
    report's section."""
    import json

    from experiments.sweep import sweep
    from shared.blas import pin_blas_threads

    pin_blas_threads()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    result = sweep(zwidth_point, grid(quick), version=VERSION, options=sweep_options, desc="zwidth")
    cells = [c for c in result if c is not None]
    s = summarise(cells)
    figure = "zwidth.png"
    plot(out_dir / figure, cells)
    rows = [
        {k: c[k] for k in (
            "controller", "exchange_hz", "k_n_per_m", "b_n_s_per_m", "rendered_as",
            "spread_deg", "rest_deg", "rest_equilibrium_deg", "stable", "model_stable",
            "model_rho",
        )} | {"rest_true_deg": c["rest_true_deg"], "rendered_k_n_per_m": c["rendered_k_n_per_m"],
              "rendered_b_n_s_per_m": c["rendered_b_n_s_per_m"], "reason": c["reason"],
              "guard_notes": c["guard_notes"]}
        for c in cells
    ]  # fmt: skip
    (out_dir / "zwidth.json").write_text(json.dumps(rows, indent=1) + "\n")
    elapsed = time.perf_counter() - t0
    return {
        "title": "Z-width: soft surfaces rendered stably",
        "markdown": markdown(cells, s, figure),
        "figures": [figure],
        "data": {
            "summary": s,
            "rows": rows,
            "seconds": elapsed,
            "failures": len(result.failures),
        },  # fmt: skip
        "headline": [
            f"zwidth: model agrees with measured in {100 * s['agreement']:.1f} % of "
            f"{s['cells']} cells; local B<=5 stable {s['local_b_le_5_stable']}/"
            f"{s['local_b_le_5_cells']}"
        ],
    }
