"""Report section: the chapter 4 factorial study with simulated subjects."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from . import chapter4_analysis as an
from .chapter4 import (
    FACTOR_LEVELS,
    TRIAL_VERSION,
    StudyResult,
    study_scenes,
    trial_point,
)
from .palette import CONTROLLER_LABELS as _LABEL
from .report_figures import LARGE_GAP_RATIO, Gap, plot_effects, plot_gaps, plot_ours_vs_source
from .stats import effect_table, grand_mean
from .subject_model import ASSUMED, LITERATURE
from .sweep import sweep

#: The study's seed (subjects, surface positions, position-sense scatter).
SEED = 4

CONTROLLERS = ("decaff-a", "traditional")
#: DECAFF-A with the local rendering (issue 24): the same trials as DECAFF-A's (subjects,
#: surfaces, position-sense noise), reported beside the source-law column.
LOCAL = "decaff-a-local"

#: The source's headline figures (§4.3): mean error in perceived contact position and
#: oscillation amplitude (deg), and the forced-choice shares (fig. 4.1 text).
SOURCE = {
    "error_deg": {"traditional": 7.26, "decaff": 4.51},
    "oscillation_deg": {"traditional": 8.34, "decaff": 1.85},
    "choice": {
        "high K": {"decaff": 0.92, "same": 0.06, "traditional": 0.02},
        "low K": {"decaff": 0.44, "same": 0.42, "traditional": 0.15},
        "high B": {"decaff": 0.63, "same": 0.33, "traditional": 0.06},
        "low B": {"decaff": 0.73, "same": 0.15, "traditional": 0.13},
        "high S": {"decaff": 0.73, "same": 0.21, "traditional": 0.06},
        "low S": {"decaff": 0.63, "same": 0.27, "traditional": 0.10},
    },
    "significant_error": {"traditional": "S, K, B, BS (95 %)", "decaff": "none"},
    "significant_oscillation": {"traditional": "B, K, BS, KB (95 %)", "decaff": "none"},
}


HEADLINE_FIG = "fig_4_headline.png"
IN_OUT_FIG = "fig_4_in_out.png"
EFFECTS_FIG = "fig_4_effects.png"


def _controller_of(quantity: str) -> str:
    """The controller an in/out row is about ('' for a comparison of both)."""
    for c in ("traditional", "decaff-a", "decaff-b"):
        if c in quantity:
            return c
    return "decaff-a" if "decaff" in quantity.lower() else ""


def run_study(n_subjects: int, sweep_options=None) -> StudyResult:
    scenes = study_scenes(n_subjects, seed=SEED, controllers=CONTROLLERS)
    # the DECAFF-A trials again under the local rendering (the study's own scenes, so the
    # source-law trials, their noise draws and their cache entries are untouched)
    scenes += [{**sc, "controller": LOCAL} for sc in scenes if sc["controller"] == "decaff-a"]
    res = sweep(
        trial_point, scenes, version=TRIAL_VERSION, options=sweep_options, desc="chapter 4 trials"
    )
    return StudyResult(scenes, list(res), CONTROLLERS)


def _fmt(v: float) -> str:
    return "nan" if v != v else f"{v:.2f}"


def build(out_dir: Path, *, quick: bool = False, sweep_options=None) -> dict:
    from .report_chapter4_figures import plot_all

    n = 4 if quick else 12
    t0 = time.perf_counter()
    study = run_study(n, sweep_options)
    study_s = time.perf_counter() - t0
    ctl = CONTROLLERS
    md: list[str] = []
    data: dict = {"subjects": n, "seed": SEED, "controllers": list(ctl)}
    err = {c: study.overall_mean(c, "error_deg") for c in ctl}
    osc = {c: study.overall_mean(c, "oscillation_deg") for c in ctl}
    disp = {c: study.overall_mean(c, "display_error_deg") for c in ctl}
    shares_a = study.choice_shares("decaff-a")
    local = {  # nan when the study has no local trials
        m: study.overall_mean(LOCAL, m) for m in ("error_deg", "oscillation_deg")
    }
    data["decaff_a_local"] = local
    data.update(
        error_deg=err, oscillation_deg=osc, display_error_deg=disp, choice_decaff_a=shares_a
    )
    flagged = plot_ours_vs_source(
        out_dir / HEADLINE_FIG,
        ["error (deg)", "oscillation (deg)"],
        {
            "error (deg)": {c: err[c] for c in ctl},
            "oscillation (deg)": {c: osc[c] for c in ctl},
        },
        {  # the source's one DECAFF build drawn beside our DECAFF-A
            "error (deg)": {c: SOURCE["error_deg"][c.split("-")[0]] for c in ctl},
            "oscillation (deg)": {c: SOURCE["oscillation_deg"][c.split("-")[0]] for c in ctl},
        },
        unit="deg",
        title="Chapter 4 headline numbers: ours (DECAFF-A) beside the source's (DECAFF)",
    )
    data["headline_large_gaps"] = [f"{m} {c}" for m, c in flagged]
    md += [
        f"**{n} simulated subjects, seed {SEED}** (`make_subjects({n}, seed={SEED})`; the "
        f"surface positions and the per-trial position-sense scatter come from the same "
        f"seed), {8 * n} surfaces x {len(ctl)} controllers = {8 * n * len(ctl)} trials plus "
        f"{8 * n} real-wall references. The 8 surfaces of Table 4.1 "
        f"(K {FACTOR_LEVELS['K'][0]:g} / {FACTOR_LEVELS['K'][1]:g} N/m; B 6.5 / 650 N s/m at "
        "11 Hz and 2.46 / 246 at 29 Hz; S 11 / 29 Hz), each placed at random in 40-70 deg, "
        f"under DECAFF-A and traditional control. The trials of this build took "
        f"{study_s:.1f} s (from the sweep cache where it had them). From a cold cache the "
        "study takes about 25 s on 2 cores on a quiet machine (22 s for the trials, 24 s "
        "for the whole section, measured 2026-12-16); with other jobs holding the load "
        "average near 13 it took 447 s.",
        "",
        "### The subject model and where each number comes from",
        "",
        "No parameter is fitted to the source's chapter 4 outcomes. The literature values "
        "(`experiments/subject_model.py`, `LITERATURE`):",
        "",
        "| value | used | source | what it is |",
        "|---|---|---|---|",
        *[f"| {k} | {c.value:g} {c.unit} | {c.source} | {c.note} |" for k, c in LITERATURE.items()],
        "",
        "Assumptions (no published figure found; not tuned to the outcomes): "
        + ", ".join(f"{k} = {v:g}" for k, v in ASSUMED.items())
        + ". The hand impedance (300-800 N/m, 3-8 N s/m) is an assumption too.",
        "",
        "### Held-out prediction",
        "",
        "Written before the study was run: the model has **no free parameter fitted to any "
        "chapter 4 outcome, traditional or DECAFF** (every value above is from the "
        "literature or fixed in advance), so the whole study is a forward prediction and "
        "the DECAFF trials are held out by construction. The prediction is DECAFF-A's "
        "mean error, mean oscillation and high-K wall-likeness share, compared with the "
        "source's value and its own 95 % interval (the mean of a 2^3 has half an effect's "
        "standard error; shares: the Wilson score interval of its 48 trials).",
        "",
    ]
    rows = an.in_out_table(study, "decaff-a")
    held = [r for r in rows if r.quantity in ("mean error, decaff-a", "mean oscillation, decaff-a")]
    held += [r for r in rows if r.quantity == "high K: share 'decaff'"]
    md += [
        "| predicted (DECAFF-A) | source | source's 95 % interval | ours | inside |",
        "|---|---|---|---|---|",
        *[
            f"| {r.quantity} | {r.source:g} | {r.low:.2f} .. {r.high:.2f} | {_fmt(r.ours)} | "
            f"{'yes' if r.inside else '**no**'} |"
            for r in held
        ],
        "",
        "### Headline numbers beside the source's",
        "",
        "The DECAFF-A column is the source's law: the display renders the soft surfaces "
        "(force code once an exchange, `--rendering display`), as in every figure of this "
        "section. The last column runs the same trials (subjects, surfaces, noise) with the "
        "local rendering (`decaff-a-local`: the device renders F = K x + B x′ at its 1 kHz "
        "loop from the K and B the display announces; docs/local_rendering.md).",
        "",
        "| measure | source: traditional | source: DECAFF | ours: traditional | ours: DECAFF-A "
        "(source law) | ours: DECAFF-A local |",
        "|---|---|---|---|---|---|",
        f"| mean error in perceived contact position (deg) | 7.26 | 4.51 | "
        f"{_fmt(err['traditional'])} | {_fmt(err['decaff-a'])} | {_fmt(local['error_deg'])} |",
        f"| of which the display alone (felt edge vs surface, deg) | | | "
        f"{_fmt(disp['traditional'])} | {_fmt(disp['decaff-a'])} | |",
        f"| mean oscillation amplitude, last 10 positions (deg) | 8.34 | 1.85 | "
        f"{_fmt(osc['traditional'])} | {_fmt(osc['decaff-a'])} | "
        f"{_fmt(local['oscillation_deg'])} |",
        "",
        f"![ours beside the source's headline numbers]({HEADLINE_FIG})",
        "",
        "Ours solid, the source's hatched; a pair more than "
        f"{LARGE_GAP_RATIO:g} times apart either way is flagged with its ratio"
        + (f" (flagged: {', '.join(f'{m} {c}' for m, c in flagged)})." if flagged else "."),
        "",
        '### Fig. 4.1: forced choice "which feels more like a wall" (DECAFF-A vs traditional)',
        "",
        "| surfaces | trials | ours: DECAFF / same / traditional | "
        "source: DECAFF / same / traditional |",
        "|---|---|---|---|",
    ]
    for group, src in SOURCE["choice"].items():
        ours = shares_a[group]
        md.append(
            f"| {group} | {ours['n']} | {100 * ours['decaff']:.0f} / {100 * ours['same']:.0f} / "
            f"{100 * ours['traditional']:.0f} % | {100 * src['decaff']:.0f} / "
            f"{100 * src['same']:.0f} / {100 * src['traditional']:.0f} % |"
        )
    figs = plot_all(study, out_dir, "decaff-a")
    # per-subject and per-level tables (figs. 4.3-4.13), error bars eq. 4.1
    per_e = {c: an.by_subject(study, c, "error_deg") for c in ctl}
    per_o = {c: an.by_subject(study, c, "oscillation_deg") for c in ctl}
    red = an.reduction_by_subject(study, "decaff-a")
    md += [
        "",
        "### Per subject (figs. 4.3, 4.5, 4.6, 4.12; +/- is eq. 4.1 over the subject's 8 trials)",
        "",
        "| subject | peak speed (deg/s) | position-sense bias (deg) | error trad. | error "
        "DECAFF-A | reduction (deg) | reduction (%) | oscillation trad. | oscillation DECAFF-A |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    subj = {s["subject"]["index"]: s["subject"] for s in study.scenes}
    for k in sorted(per_e["traditional"]):
        te, de = per_e["traditional"][k], per_e["decaff-a"].get(k, (np.nan, np.nan))
        to, do = per_o["traditional"][k], per_o["decaff-a"].get(k, (np.nan, np.nan))
        md.append(
            f"| {k + 1} | {subj[k]['peak_speed_deg_s']:.0f} | {subj[k]['proprio_bias_deg']:+.1f} "
            f"| {te[0]:.2f} +/- {te[1]:.2f} | {de[0]:.2f} +/- {de[1]:.2f} | "
            f"{red[k]['reduction_deg']:+.2f} | {red[k]['reduction_pct']:+.0f} | "
            f"{to[0]:.2f} +/- {to[1]:.2f} | {do[0]:.2f} +/- {do[1]:.2f} |"
        )
    worse = sum(red[k]["reduction_deg"] < 0 for k in red)
    stab = sum(per_o["decaff-a"][k][0] < per_o["traditional"][k][0] for k in per_o["traditional"])
    msd_sub = {c: float(np.mean([v[1] for v in per_o[c].values()])) for c in ctl}
    lvl_o = {c: an.by_level(study, c, "oscillation_deg") for c in ctl}
    msd_lvl = {c: float(np.mean([v[1] for v in lvl_o[c].values()])) for c in ctl}
    rl = an.reduction_by_level(study, "decaff-a")
    vfit = {c: an.velocity_fit(study, c) for c in ctl}
    slope_ratio = (
        vfit["traditional"]["slope_deg_per_deg_s"] / vfit["decaff-a"]["slope_deg_per_deg_s"]
    )
    data.update(
        subjects_worse_with_decaff=worse,
        subjects_more_stable_with_decaff=stab,
        reduction_by_level=rl,
        velocity_fit=vfit,
        mean_sd_oscillation_by_subject=msd_sub,
        mean_sd_oscillation_by_level=msd_lvl,
    )
    tot_red = err["traditional"] - err["decaff-a"]
    md += [
        "",
        "### Every figure's numbers beside the source's text",
        "",
        "| figure | quantity | source | ours |",
        "|---|---|---|---|",
        f"| 4.3 | subjects less accurate with DECAFF | 1 of 12 | {worse} of {n} |",
        f"| 4.5 | overall error reduction (deg / %) | 2.75 / 38 % | {tot_red:.2f} / "
        f"{100 * tot_red / err['traditional']:.0f} % |",
        f"| 4.6 | subjects without improvement | 2 of 12 | {worse} of {n} |",
        *[
            f"| {fig} | error reduction at {lv} (deg) | {src_v} | {rl[lv]['reduction_deg']:.2f} "
            f"+/- {rl[lv]['sd_deg']:.2f} |"
            for fig, lv, src_v in (
                ("4.8", "K+", 1.66),
                ("4.8", "K-", 3.85),
                ("4.9", "B+", 1.71),
                ("4.9", "B-", 3.79),
                ("4.10", "S+", 3.14),
                ("4.10", "S-", 2.35),
            )
        ],
        f"| 4.11 | improvement at B- / K- (%) | 49 / 43 | {rl['B-']['reduction_pct']:.0f} / "
        f"{rl['K-']['reduction_pct']:.0f} |",
        f"| 4.12 | subjects with improved stability | 9 of 12 | {stab} of {n} |",
        f"| 4.12 | mean s.d. by subject, traditional / DECAFF | 3.74 / 0.92 | "
        f"{msd_sub['traditional']:.2f} / {msd_sub['decaff-a']:.2f} |",
        f"| 4.13 | mean s.d. by surface variable, traditional / DECAFF | 1.71 / 0.44 | "
        f"{msd_lvl['traditional']:.2f} / {msd_lvl['decaff-a']:.2f} |",
        f"| 4.14/4.15 | slope of error vs peak velocity, traditional / DECAFF | 1.35 | "
        f"{slope_ratio:.2f} ({1e3 * vfit['traditional']['slope_deg_per_deg_s']:.2f} / "
        f"{1e3 * vfit['decaff-a']['slope_deg_per_deg_s']:.2f} deg per 1000 deg/s) |",
        f"| 4.14/4.15 | trials above 500 deg/s | 'very few' | "
        f"{100 * vfit['traditional']['share_above_500_deg_s']:.0f} % trad., "
        f"{100 * vfit['decaff-a']['share_above_500_deg_s']:.0f} % DECAFF |",
        "",
        "Fig. 4.7 is the six levels of figs. 4.8-4.10 side by side (the source's text gives no "
        "number of its own for it). Peak velocity is the finger's measured peak speed before "
        "the report (the drum can throw the finger well past the subject's own speed).",
        "",
        "Figs. 4.1-4.15 regenerated (click one for full size). One colour per controller "
        "in every figure (traditional vermillion, DECAFF-A blue; the source's numbers "
        "hatched grey). **Error bars** are the source's eq. 4.1, the *mean standard "
        "deviation* (Holman 1984) σ<sub>m</sub> = n<sup>−½</sup> (Σ (y<sub>i</sub> − "
        "y<sub>m</sub>)<sup>2</sup> / (n − 1))<sup>½</sup>, i.e. the standard deviation "
        "divided by √n (the standard error of the mean, not the standard deviation): over "
        "a subject's 8 trials in figs. 4.3, 4.5, 4.6 and 4.12, over the subjects' means "
        "in figs. 4.4, 4.7-4.11 and 4.13 (the % bars scaled by the same 100/mean as the "
        "reduction).",
        "",
        *[f"[![{f}]({f})]({f})" for f in figs],
        "",
        "### In/out: ours against the source's own 95 % intervals",
        "",
        "| figure | quantity | source | source's 95 % interval | ours | inside | reason "
        "(measured) |",
        "|---|---|---|---|---|---|---|",
        *[
            f"| {r.figure} | {r.quantity} | {r.source:+.3g} | {r.low:+.2f} .. {r.high:+.2f} "
            f"({r.interval}) | {_fmt(r.ours)} | {'yes' if r.inside else '**no**'} | {r.reason} |"
            for r in rows
        ],
        "",
    ]
    n_in = sum(r.inside for r in rows)
    data["in_out"] = [
        {
            "figure": r.figure,
            "quantity": r.quantity,
            "source": r.source,
            "ours": r.ours,
            "inside": r.inside,
            "reason": r.reason,
        }
        for r in rows
    ]
    plot_gaps(
        out_dir / IN_OUT_FIG,
        [
            Gap(
                f"{r.figure} {r.quantity}",
                r.source,
                r.low,
                r.high,
                r.ours,
                _controller_of(r.quantity),
            )
            for r in rows
        ],
        title="Chapter 4: ours against the source's 95 % intervals",
    )
    md += [
        f"{n_in} of {len(rows)} of our figures fall inside the source's intervals.",
        "",
        f"![ours against the source's intervals]({IN_OUT_FIG})",
        "",
    ]
    md += ["### Effects (2^3 per controller, default pooling of the interactions)", ""]
    sig = {}
    effect_tables = []
    for response, label in (
        ("error_deg", "error in perceived contact position"),
        ("oscillation_deg", "oscillation amplitude"),
    ):
        for c in ctl:
            y = study.surface_means(c, response)
            table = effect_table(
                study.effects(c, response), mean=grand_mean(y), title=f"{label}, {c}"
            )
            sig[f"{response}/{c}"] = {
                lvl: list(table.significant(lvl)) for lvl in table.half_widths
            }
            md += [table.to_markdown(), ""]
            effect_tables.append((f"{label}, {_LABEL.get(c, c)}", c, table))
    plot_effects(
        out_dir / EFFECTS_FIG,
        effect_tables,
        suptitle="Chapter 4 effects (Pareto): |effect| against the 95 / 99 / 99.9 % "
        "half-widths; pooled effects hatched",
    )
    md += [
        f"![effects plots of the four tables above]({EFFECTS_FIG})",
        "",
    ]
    data["significant"] = sig
    rep = {
        f"{r}/{c}": list(study.significant_by_replicates(c, r))
        for r in ("error_deg", "oscillation_deg")
        for c in ctl
    }
    data["significant_by_replicates_95"] = rep
    md += [
        "Effects significant at 95 % from the between-subject scatter "
        f"(`replicate_standard_error`, {8 * (n - 1)} dof):",
        "",
        "| response | " + " | ".join(ctl) + " | source: traditional | source: DECAFF |",
        "|---|" + "---|" * (len(ctl) + 2),
        "| error_deg | "
        + " | ".join(", ".join(rep[f"error_deg/{c}"]) or "none" for c in ctl)
        + f" | {SOURCE['significant_error']['traditional']} | none |",
        "| oscillation_deg | "
        + " | ".join(", ".join(rep[f"oscillation_deg/{c}"]) or "none" for c in ctl)
        + f" | {SOURCE['significant_oscillation']['traditional']} | none |",
        "",
    ]
    md += _closing(study, rows, err, osc, disp, shares_a, rep, worse, stab, slope_ratio, n)
    headline = [
        f"chapter 4 ({n} subjects, seed {SEED}): error traditional {err['traditional']:.2f} vs "
        f"DECAFF-A {err['decaff-a']:.2f} deg (source 7.26 vs 4.51)",
        f"chapter 4: oscillation traditional {osc['traditional']:.2f} vs DECAFF-A "
        f"{osc['decaff-a']:.2f} deg (source 8.34 vs 1.85)",
        f"chapter 4: {n_in} of {len(rows)} figures inside the source's 95 % intervals",
    ]
    return {
        "title": "Chapter 4: the factorial study with simulated subjects",
        "markdown": "\n".join(md),
        "figures": [*figs, HEADLINE_FIG, IN_OUT_FIG, EFFECTS_FIG],
        "data": data,
        "headline": headline,
    }


def _closing(study, rows, err, osc, disp, shares, rep, worse, stab, slope_ratio, n) -> list[str]:
    """The closing note: which of the source's findings the simulated study supports."""
    findings = [
        (
            "DECAFF lowers the error in perceived contact position",
            err["decaff-a"] < err["traditional"],
            f"{err['traditional']:.2f} -> {err['decaff-a']:.2f} deg",
        ),
        (
            "DECAFF lowers the oscillation amplitude",
            osc["decaff-a"] < 0.5 * osc["traditional"],
            f"{osc['traditional']:.2f} -> {osc['decaff-a']:.2f} deg (supported if < half)",
        ),
        (
            "high-K DECAFF surfaces are chosen as more wall-like (92 %)",
            shares["high K"]["decaff"] >= 0.75,
            f"{100 * shares['high K']['decaff']:.0f} % (supported if >= 75 %)",
        ),
        (
            "low-K choices split between DECAFF and 'same' (44 / 42 %)",
            shares["low K"]["same"] >= 0.25 and shares["low K"]["decaff"] >= 0.25,
            f"{100 * shares['low K']['decaff']:.0f} / {100 * shares['low K']['same']:.0f} %",
        ),
        (
            "no surface variable significantly affects DECAFF's error",
            not rep["error_deg/decaff-a"],
            ", ".join(rep["error_deg/decaff-a"]) or "none significant",
        ),
        (
            "K and B significantly affect the traditional error",
            {"K", "B"} <= set(rep["error_deg/traditional"]),
            ", ".join(rep["error_deg/traditional"]) or "none significant",
        ),
        (
            "at most one subject is less accurate with DECAFF",
            worse <= 1,
            f"{worse} of {n}",
        ),
        (
            "most subjects (9 of 12) are more stable with DECAFF",
            stab >= 0.75 * n,
            f"{stab} of {n}",
        ),
        (
            "error depends more on velocity under traditional control (slope ratio 1.35)",
            slope_ratio > 1,
            f"ratio {slope_ratio:.2f}",
        ),
    ]
    n_in = sum(r.inside for r in rows)
    trad = [(s, r) for s, r in study.trials("traditional")]
    early = [(s, r) for s, r in trad if r["signed_error_deg"] < -10]
    early_subjects = sorted({s["subject"]["index"] + 1 for s, _ in early})
    fast = [s for s, _ in trad if s["subject"]["peak_speed_deg_s"] > 200]
    early_fast = sum(s["subject"]["peak_speed_deg_s"] > 200 for s, _ in early)
    dec = [r for _, r in study.trials("decaff-a")]
    adapt = {
        c: sum(bool(r["adapted"]) for _, r in study.trials(c)) / max(len(study.trials(c)), 1)
        for c in ("traditional", "decaff-a")
    }
    cross = {
        c: sum(r["crossings"] > 1 for _, r in study.trials(c)) / max(len(study.trials(c)), 1)
        for c in ("traditional", "decaff-a")
    }
    out = [
        "### Closing note",
        "",
        f"{n_in} of {len(rows)} figures fall inside the source's own 95 % intervals (table "
        "above). Of the source's findings, the simulated study:",
        "",
        "| the source's finding | simulated study | measured |",
        "|---|---|---|",
        *[
            f"| {f} | {'supports' if ok else '**does not support**'} | {m} |"
            for f, ok, m in findings
        ],
        "",
        "**What the measurements show.** "
        f"(1) Early false contact under traditional control: {len(early)} of {len(trad)} "
        f"traditional trials report the edge more than 10 deg before the surface (subjects "
        f"{', '.join(map(str, early_subjects)) or 'none'}); {early_fast} of them are by "
        f"subjects faster than 200 deg/s ({len(fast)} trials): the coupled drum lags a fast "
        "finger and the force it applies keeps rising past the force JND after the subject's "
        "speed has peaked (traced by hand in one trial: subject 4, surface at 52.3 deg, "
        "contact felt at 34.9 deg, the finger at 2800 deg/s peak), which the subject "
        "model cannot tell from contact. "
        "This inflates the traditional "
        "error and the error reduction, and gives the fast subjects no traditional "
        "oscillation at all (they stop before the wall); it is the drum's free-space drag, not "
        "the late, penetration-driven error the source describes. "
        f"(2) DECAFF-A's oscillation is {osc['decaff-a']:.2f} deg: the simulated subject holds "
        "the finger perfectly still (no tremor or postural sway is modelled) and the drum "
        "holds it at the edge, so nothing moves in the last 10 positions; the source's 1.85 "
        "deg is above what this model can produce. "
        f"(3) Strategies: the repeated crossing ran in {100 * cross['traditional']:.0f} % of "
        f"traditional and {100 * cross['decaff-a']:.0f} % of DECAFF-A trials; the adaptation "
        f"(3 force reversals in 0.5 s) in {100 * adapt['traditional']:.0f} % and "
        f"{100 * adapt['decaff-a']:.0f} %. "
        f"(4) Position sense: all {len(dec)} DECAFF-A trials carry the same literature "
        "scatter as the traditional ones; it, not the display, is most of DECAFF-A's error "
        "(display part below).",
        "",
        "The simulated subjects' position sense (literature: 5.1 deg mean absolute error at "
        "the index MCP) is the same under both controllers, so it sets a floor under both "
        f"errors: the display alone misplaces the felt edge by {disp['traditional']:.2f} deg "
        f"(traditional) and {disp['decaff-a']:.2f} deg (DECAFF-A). The lead re-runs this "
        "report after issue 10's contact-semantics change, which moves DECAFF's outcomes.",
    ]
    return out
