"""Report section ``chapter2_energy``: the force and energy balance of one contact
(source eqs. 2.8-2.26), measured (see :mod:`experiments.chapter2_energy`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from simulation.params import WorldParams

from .chapter2_energy import (
    EXCHANGE_HZ,
    GL_NODES,
    PIECE_S,
    SETTLE_A_M_S2,
    SETTLE_V_M_S,
    SETTLE_WINDOW_S,
    PressResult,
    fit_exponent,
    grid,
    lagrangian_terms,
    magnification,
    row,
    run_press,
)

#: the source's exponent of energy error against x_s(t2) (eq. 2.17) and the band we test
SOURCE_EXPONENT = 2.0
EXPONENT_BAND = 0.2
#: the ledger must balance to this fraction of the energy exchanged
LEDGER_TOLERANCE = 1e-9
#: the press drawn in the ledger figure (S, speed)
LEDGER_PRESS = (29.0, 200.0)
EPS = (-0.2, -0.1, -0.05, 0.05, 0.1, 0.2)
FINGER = WorldParams().finger
BONE_MASS_KG = FINGER.bone_mass_kg


def run_all(quick: bool, progress: bool = True) -> list[PressResult]:
    """Every press of :func:`~experiments.chapter2_energy.grid` (a tqdm bar on stderr)."""
    presses = grid(quick)
    try:
        from tqdm import tqdm

        it = tqdm(presses, desc="chapter2_energy", unit="press", disable=not progress)
    except ImportError:  # pragma: no cover - tqdm is an experiments dependency
        it = presses
    return [run_press(p) for p in it]


def analyse(results: list[PressResult]) -> dict[str, Any]:
    """Rows against the real wall, the exponent, DECAFF-A against traditional, eq. 2.26."""
    real = {r.press.speed_deg_s: r for r in results if r.press.controller == "real"}
    rows = []
    for r in results:
        d = row(r, real[r.press.speed_deg_s])
        if r.press.controller == "real":
            d["exchange_hz"] = None
        rows.append(d)
    trad = [d for d in rows if d["controller"] == "traditional"]
    # eq. 2.17 is for a settled press inside the wall: fit those
    fitted = [d for d in trad if d["settled"] and d["x_s_m"] > 0]
    fit = fit_exponent([d["x_s_m"] for d in fitted], [d["energy_error_j"] for d in fitted])
    predicted_fit = fit_exponent(
        [d["x_s_m"] for d in fitted], [d["energy_error_predicted_j"] for d in fitted]
    )
    within = math.isfinite(fit["exponent"]) and abs(fit["exponent"] - SOURCE_EXPONENT) <= (
        EXPONENT_BAND
    )
    reasons = _exponent_reasons(trad, fitted, fit, predicted_fit)
    by_key = {(d["controller"], d["exchange_hz"], d["speed_deg_s"]): d for d in rows}
    versus = []
    for d in rows:
        if d["controller"] != "decaff-a":
            continue
        t = by_key[("traditional", d["exchange_hz"], d["speed_deg_s"])]
        ratio = (
            abs(d["energy_error_j"]) / abs(t["energy_error_j"]) if t["energy_error_j"] else math.inf
        )
        versus.append(
            {
                "exchange_hz": d["exchange_hz"],
                "speed_deg_s": d["speed_deg_s"],
                "decaff_a_energy_error_j": d["energy_error_j"],
                "traditional_energy_error_j": t["energy_error_j"],
                "ratio": ratio,
                "holds": ratio <= 0.1,
            }
        )
    worst = max(abs(d["ledger_residual_j"]) / d["exchanged_j"] for d in rows)
    lag = []
    for r in results:
        if r.press.controller != "real":
            continue
        terms = lagrangian_terms(r, BONE_MASS_KG)
        lag.append(
            {
                "speed_deg_s": r.press.speed_deg_s,
                **terms,
                "perturbations": [magnification(terms, BONE_MASS_KG, e) for e in EPS],
            }
        )
    return {
        "rows": rows,
        "exponent": fit["exponent"],
        "exponent_fit": {
            **fit,
            "source": SOURCE_EXPONENT,
            "within_band": within,
            "band": EXPONENT_BAND,
            "eq_2_17_prediction_exponent": predicted_fit["exponent"],
            "reasons": reasons,
        },
        "decaff_a_vs_traditional": versus,
        "worst_ledger_residual_fraction": worst,
        "ledger_tolerance": LEDGER_TOLERANCE,
        "lagrangian": lag,
    }


def _exponent_reasons(trad: list[dict], fitted: list[dict], fit: dict, pred: dict) -> list[str]:
    """What the traditional presses measured that the source's eq. 2.17 assumes away."""
    lock = [d for d in trad if d["rig"] == "lockstep"]
    n = len(lock)
    out: list[str] = []
    if n:
        settled = sum(bool(d["settled"]) for d in lock)
        thrown = sum(d["x_s_m"] <= 0 for d in lock)
        pumped = sum(d["ledger"]["work_actuator_j"] > 0 for d in lock)
        out.append(
            f"at S = 11-100 Hz through the wire, {settled} of {n} traditional presses settled "
            f"(eq. 2.17 assumes x'(t2) = x''(t2) = 0) and {thrown} of {n} ended outside the "
            f"wall (x_s(t2) <= 0: the saturated, delayed wall threw the finger out); in {pumped} "
            f"of {n} the actuator did net positive work on the finger: their energy error is "
            "work the wall added, with no settled penetration to fit it against"
        )
    if not fitted:
        return out + ["no settled traditional press inside the wall: no fit"]
    xs = np.array([d["x_s_m"] for d in fitted])
    kf = FINGER.pad_stiffness_n_per_m
    xf = np.array([d["x_f_m"] for d in fitted])
    quad = 0.5 * kf * xs**2
    total = np.array([d["energy_error_predicted_j"] for d in fitted])
    out.append(
        f"the fit uses the {len(fitted)} settled presses inside the wall "
        f"(x_s(t2) {xs.min() * 1e3:.2f}-{xs.max() * 1e3:.2f} mm): exponent "
        f"{fit['exponent']:.2f} ± {fit['stderr']:.2f}"
    )
    out.append(
        f"eq. 2.17 itself is not quadratic at these penetrations: its x_s² term is "
        f"{100 * float(np.max(quad / total)):.0f} % of it at most (k_f x_s x_f with x_f = "
        f"{float(np.median(xf)) * 1e3:.1f} mm and b_f x'(t1) x_s / 2 are linear in x_s); "
        f"fitted the same way it gives {pred['exponent']:.2f}"
    )
    speeds = sorted({d["speed_deg_s"] for d in fitted})
    per = []
    for v in speeds:
        sel = [d for d in fitted if d["speed_deg_s"] == v]
        f = fit_exponent([d["x_s_m"] for d in sel], [d["energy_error_j"] for d in sel])
        ke = np.array([d["ke_error_t1_j"] for d in sel])
        err = np.array([d["energy_error_j"] for d in sel])
        share = float(np.median(np.abs(ke) / np.maximum(np.abs(err), 1e-300)))
        per.append(f"{v:g} deg/s: {f['exponent']:.2f} (KE(t1) difference {100 * share:.0f} %)")
    slow = [d for d in fitted if d["speed_deg_s"] == speeds[0]]
    ke_ratio = float(
        np.median(
            [d["ledger"]["ke_t1_j"] / (d["ledger"]["ke_t1_j"] - d["ke_error_t1_j"]) for d in slow]
        )
    )
    drum = WorldParams().drum_params
    m_free = FINGER.bone_mass_kg + FINGER.thimble_mass_kg
    out.append(
        "per speed, across stiffness: " + "; ".join(per) + f" — the kinetic energy at t1 is "
        f"{ke_ratio:.2f} x the real wall's at {speeds[0]:g} deg/s, the mass ratio "
        f"{(m_free + drum.coupled_inertia_kg) / m_free:.2f} of the finger with the coupled "
        f"actuator's {drum.coupled_inertia_kg:g} kg: an error that does not depend on x_s and "
        "grows with the speed squared"
    )
    f_err = np.array([d["force_error_n"] for d in fitted])
    f_pred = np.array([d["force_error_predicted_n"] for d in fitted])
    out.append(
        f"the force error is {float(np.median(f_err / f_pred)):+.2f} x eq. 2.13's k_f x_s: the "
        "simulated hand is an impedance (100 N/m) behind the pad, not a position source, so "
        "the wall's compliance in series lowers the settled force where the source's "
        "kinematic finger (x = x_f + x_s) raises it"
    )
    return out


# ------------------------------------------------------------------ figures
def _plot_energy(rows: list[dict], fit: dict, path: Path) -> None:
    import matplotlib.pyplot as plt
    import numpy as np

    from .palette import controller_colour, controller_label

    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    groups = (
        ("lockstep", True, "o", ""),
        ("lockstep", False, "s", ", x_s < 0 (short of / thrown out of the wall)"),
        ("sampled_wall", True, "^", ", 1 kHz sampled wall (K 500-7142)"),
    )
    for ctl in ("traditional", "decaff-a", "decaff-b"):
        c = controller_colour(ctl)
        for rig, inside, marker, what in groups:
            pts = [
                d
                for d in rows
                if d["controller"] == ctl and d["rig"] == rig and (d["x_s_m"] > 0) == inside
            ]
            if not pts:
                continue
            ax.scatter(
                [abs(d["x_s_m"]) * 1e3 for d in pts],
                [max(abs(d["energy_error_j"]), 1e-12) * 1e3 for d in pts],
                s=36,
                facecolors=[c if d["settled"] else "none" for d in pts],
                edgecolors=c,
                marker=marker,
                label=f"{controller_label(ctl)}{what}",
            )
    xs = [abs(d["x_s_m"]) * 1e3 for d in rows if d["controller"] != "real" and d["x_s_m"] != 0]
    if xs and math.isfinite(fit.get("coefficient", math.nan)):
        gx = np.geomspace(min(xs), max(xs), 50)
        ax.plot(
            gx,
            fit["coefficient"] * (gx * 1e-3) ** fit["exponent"] * 1e3,
            "-",
            color=controller_colour("traditional"),
            lw=1,
            label=f"traditional fit: exponent {fit['exponent']:.2f}",
        )
        y0 = fit["coefficient"] * (np.median(gx) * 1e-3) ** fit["exponent"] * 1e3
        ax.plot(
            gx, y0 * (gx / np.median(gx)) ** 2, ":", color="grey", lw=1, label="slope 2 (eq. 2.17)"
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("|x_s(t2)|, penetration past the surface at t2 (mm)")
    ax.set_ylabel("|energy error| against the real wall (mJ)")
    ax.set_title(
        "Energy error against penetration x_s(t2) (filled: settled; open: not)",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_ledger(rows: list[dict], path: Path) -> list[dict]:
    import matplotlib.pyplot as plt

    from .palette import REAL_WALL, controller_colour, controller_label

    s, v = LEDGER_PRESS
    picks = [d for d in rows if d["controller"] == "real" and d["speed_deg_s"] == v]
    picks += [
        d
        for d in rows
        if d["controller"] != "real" and d["exchange_hz"] == s and d["speed_deg_s"] == v
    ]
    inflow = [
        ("ke_t1_j", "KE(t1)"),
        ("work_operator_j", "operator's work"),
        ("work_actuator_j", "actuator's work"),
    ]
    outflow = [
        ("d_finger_j", "finger damping"),
        ("d_surface_j", "surface damping"),
        ("pe_finger_t2_j", "PE finger (t2)"),
        ("pe_surface_t2_j", "PE surface (t2)"),
        ("ke_t2_j", "KE(t2)"),
    ]
    colours = [
        "#bbbbbb",
        "#E69F00",
        "#CC79A7",
        "#56B4E9",
        "#009E73",
        "#0072B2",
        "#F0E442",
        "#999999",
    ]
    fig, axes = plt.subplots(1, len(picks), figsize=(2.3 * len(picks) + 1.0, 4.4))
    axes = np.atleast_1d(axes)
    names = [k for k, _ in inflow + outflow]
    handles: dict[str, object] = {}
    for ax, d in zip(axes, picks, strict=True):
        led = d["ledger"]
        # a negative inflow is an outflow and vice versa: each goes on the side it adds to
        ins = [(k, lab, led[k], False) for k, lab in inflow if led[k] > 0]
        ins += [(k, lab, -led[k], True) for k, lab in outflow if led[k] < 0]
        outs = [(k, lab, led[k], False) for k, lab in outflow if led[k] > 0]
        outs += [(k, lab, -led[k], True) for k, lab in inflow if led[k] < 0]
        for x, items in ((0, ins), (1, outs)):
            bottom = 0.0
            for key, lab, val, negative in items:
                bar = ax.bar(
                    x,
                    val * 1e3,
                    0.7,
                    bottom=bottom,
                    color=colours[names.index(key)],
                    hatch="//" if negative else None,
                    edgecolor="white",
                )
                handles.setdefault(lab + (" (negative)" if negative else ""), bar)
                bottom += val * 1e3
        name = "real wall" if d["controller"] == "real" else controller_label(d["controller"])
        colour = REAL_WALL if d["controller"] == "real" else controller_colour(d["controller"])
        ax.set_title(f"{name}\nresidual {d['ledger_residual_j']:.1e} J", fontsize=8, color=colour)
        ax.set_xticks([0, 1], ["in", "out"], fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    axes[0].set_ylabel("energy from t1 to t2 (mJ)")
    fig.suptitle(f"The ledger of one press ({v:g} deg/s, S = {s:g} Hz): in = out", fontsize=9)
    fig.legend(list(handles.values()), list(handles), fontsize=7, ncols=4, loc="lower center")
    fig.tight_layout(rect=(0, 0.14, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return picks


# ------------------------------------------------------------------ section
def _wall(d: dict) -> str:
    if d["controller"] == "real":
        return "fixed drum"
    k = f"K {d['stiffness_n_per_m']:g}, B {d['damping_n_s_per_m']:g}"
    return f"sampled wall, {k}" if d["rig"] == "sampled_wall" else f"lockstep, {k}"


def _hz(v: float | None) -> str:
    return "—" if v is None else f"{v:g}"


def _fmt(v: float, unit_scale: float = 1.0, digits: int = 3) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v * unit_scale:.{digits}g}"


def build(out_dir: Path, *, quick: bool = False, sweep_options: Any = None) -> dict:
    """The section: every press of the (quick) grid, then :func:`render`."""
    return render(run_all(quick), out_dir)


def render(results: list[PressResult], out_dir: Path) -> dict:
    """The section from measured presses: figures into ``out_dir``, markdown, data."""
    data = analyse(results)
    rows, fit = data["rows"], data["exponent_fit"]
    figures = ["chapter2_energy_error.png", "chapter2_energy_ledger.png"]
    _plot_energy(rows, fit, out_dir / figures[0])
    _plot_ledger(rows, out_dir / figures[1])
    vs = data["decaff_a_vs_traditional"]
    n_hold = sum(v["holds"] for v in vs)
    worst = data["worst_ledger_residual_fraction"]
    md = [
        "The source's chapter 2 balances force and energy between contact t<sub>1</sub> and the "
        "settled press t<sub>2</sub> as algebra (eqs. 2.8-2.27); here they are measured on the "
        "exact simulations, the same press for every controller: the hand aims 15° past a "
        "rigid surface at 60° (K = 7142 N/m, B = 650 N s/m at 11 Hz, 246 above), approaching "
        "at the speed given. The *real wall* is a fixed drum at the surface (no controller); "
        "the controllers run in lockstep with vr_pc's contact model over the 9600-baud wire. "
        "t<sub>1</sub>: the thimble reaching the surface, located by bisection on the exact "
        "trajectory (DECAFF: or the finger's first contact with the drum, its stop, after "
        "the approach has begun, if that comes first: the stop may latch short). "
        f"t<sub>2</sub>: the first instant from which bone and thimble stay below "
        f"{SETTLE_V_M_S * 1e3:g} mm/s and {SETTLE_A_M_S2:g} m/s² for "
        f"{SETTLE_WINDOW_S * 1e3:g} ms; a press that never does has t<sub>2</sub> at the "
        "horizon (*not settled*). The ledger's integrals are Gauss-Legendre quadrature of the "
        f"exact states ({GL_NODES} nodes per {PIECE_S * 1e3:g} ms, every switching event "
        "bracketed to 1e-13 s); see `docs/chapter2_energy.md`.",
        "",
        f"**Ledger:** every press balances: the worst residual is {worst:.1e} of the energy "
        f"exchanged (bound {LEDGER_TOLERANCE:g}). **Exponent** of |energy error| against "
        f"x<sub>s</sub>(t<sub>2</sub>) for traditional: {_fmt(fit['exponent'])} ± "
        f"{_fmt(fit['stderr'], digits=2)} over {int(fit['n'])} presses, the source's "
        f"{SOURCE_EXPONENT:g} ({'within' if fit['within_band'] else '**outside**'} "
        f"± {EXPONENT_BAND:g}); eq. 2.17 evaluated on the same x<sub>s</sub> gives "
        f"{_fmt(fit['eq_2_17_prediction_exponent'])}. "
        f"**DECAFF-A** has ≤ 1/10 of traditional's energy error in {n_hold} of {len(vs)} "
        "(S, speed) pairs.",
        "",
    ]
    if not fit["within_band"]:
        md += ["Why the traditional exponent is not the source's 2 (measured):", ""]
        md += [f"* {r}" for r in fit["reasons"]] + [""]
    md += [
        "| controller | wall | S (Hz) | speed (°/s) | settled | "
        "x<sub>s</sub>(t<sub>2</sub>) (mm) | "
        "force error (N) | k<sub>f</sub> x<sub>s</sub> (N) | energy error (mJ) | "
        "eq. 2.17 (mJ) | actuator work (mJ) | residual / exchanged |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for d in rows:
        md.append(
            f"| {d['controller']} | {_wall(d)} | {_hz(d['exchange_hz'])} "
            f"| {d['speed_deg_s']:g} | {'yes' if d['settled'] else 'no'} | "
            f"{_fmt(d['x_s_m'], 1e3)} | {d['force_error_n']:+.3f} | "
            f"{d['force_error_predicted_n']:+.3f} | {_fmt(d['energy_error_j'], 1e3)} | "
            f"{_fmt(d['energy_error_predicted_j'], 1e3)} | "
            f"{_fmt(d['ledger']['work_actuator_j'], 1e3)} | "
            f"{abs(d['ledger_residual_j']) / d['exchanged_j']:.1e} |"
        )
    md += [
        "",
        "**Eq. 2.26 on the real wall** (the bone over [t<sub>1</sub>, t<sub>2</sub>]: impulse "
        "I = −∫F<sub>hand</sub>dt, damping B = ∫b<sub>f</sub>(v<sub>b</sub>−v<sub>t</sub>)dt, "
        "potential K = ∫k<sub>f</sub>(x<sub>b</sub>−x<sub>t</sub>)dt; eq. 2.25: "
        "I + B + K = m Δv). Perturbing one term by ε changes the apparent energy "
        "(I + B + K)²/2m by (2εTS + ε²T²)/2m: the change is quadratic in the error, and "
        "because the terms nearly cancel (|I|, |K| ≫ |I + B + K|) a small error in one "
        "is magnified into a large relative error of the energy:",
        "",
        "| speed (°/s) | I (mN s) | B (mN s) | K (mN s) | I+B+K − mΔv (N s) | "
        "(I+B+K)²/2m vs ½mv(t1)² (mJ) | ΔE/E for ε = +10 % of I / B / K | "
        "of which quadratic (I) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for g in data["lagrangian"]:
        p10 = next(p for p in g["perturbations"] if p["I"]["eps"] == 0.1)
        e0 = g["energy_j"]
        md.append(
            f"| {g['speed_deg_s']:g} | {g['I'] * 1e3:.3f} | {g['B'] * 1e3:.3f} | "
            f"{g['K'] * 1e3:.3f} | {g['momentum_residual_n_s']:.1e} | "
            f"{g['energy_j'] * 1e3:.4f} vs {g['ke_bone_t1_j'] * 1e3:.4f} | "
            + " / ".join(f"{p10[t]['delta_energy_j'] / e0:+.2f}" for t in ("I", "B", "K"))
            + f" | {p10['I']['quadratic_j'] / e0:+.2f} |"
        )
    md += ["", *[f"![{f}]({f})" for f in figures]]
    headline = [
        f"chapter2_energy: ledger residual <= {worst:.1e} of the exchange; traditional exponent "
        f"{_fmt(fit['exponent'])} (source 2); DECAFF-A <= 1/10 traditional in {n_hold}/"
        f"{len(vs)}"
    ]
    return {
        "title": "Chapter 2: the energy of one contact (eqs. 2.8-2.26), measured",
        "markdown": "\n".join(md),
        "figures": figures,
        "data": data,
        "headline": headline,
    }


__all__ = ["EXCHANGE_HZ", "analyse", "build", "render", "run_all"]
