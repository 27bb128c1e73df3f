"""``./run report`` (``python -m experiments report``): the source's results re-run into report/.

Sections (each a module with ``build(out_dir, *, quick, sweep_options) -> dict``
returning ``title``, ``markdown``, ``figures`` and ``data``):

* ``chapter2``  — figures 2.4-2.11, force-time curves of finger contact;
* ``chapter2_energy`` — the force and energy ledger of one contact (eqs. 2.8-2.26);
* ``chapter4``  — the factorial study with simulated subjects, its statistics
  and the forced choice, our numbers beside the source's;
* ``statistics`` — the source's own published effects run through our
  statistics module: what reproduces and what does not;
* ``accuracy``  — what accuracy costs in time: contact error, penetration and
  oscillation against the exchange rate and the baud rate;
* ``work_precision`` — what accuracy costs in time, for the simulator: every
  integrator against an independent reference, work-precision diagrams,
  scaling (``bench/sim_work_precision.py``; the last full run is reused);
* ``stability`` — the traditional sampled wall's stability map against the
  passivity bound and the discrete-map oracle;
* ``zwidth`` — the Z-width map: which soft surfaces traditional, DECAFF-A (the
  source's law and the local rendering) and DECAFF-B render stably, measured
  against the exact discrete model (``experiments/zwidth.py``);
* ``finger_cost`` — what each finger costs: the exchange rate and each
  finger's accuracy in a rigid grasp against N fingers and the baud rate.
* ``multidof`` — the RRR arm on a rigid 3-D wall and box: DECAFF-A,
  DECAFF-B with and without the brake, traditional, at S = 11, 29, 100 Hz.
* ``telerobotics`` — tele-operated grasps of the MuJoCo slave robot: traditional,
  DECAFF-B and DECAFF-A against closing speed, servo bandwidth and link delay.

Writes ``index.md``, ``index.html`` (self-contained but for the PNGs beside
it) and ``data.json`` (every section's headline numbers) into the output
folder. Sweeps run in parallel and are cached (``.cache/sweeps``), so a second
run only redoes what changed.
"""

from __future__ import annotations

import argparse
import html
import importlib
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

from .sweep import add_sweep_arguments, sweep_options_from_args

SECTIONS: dict[str, str] = {
    "chapter2": "experiments.report_chapter2",
    "chapter2_energy": "experiments.report_chapter2_energy",
    "chapter4": "experiments.report_chapter4",
    "statistics": "experiments.report_statistics",
    "accuracy": "experiments.accuracy",
    "work_precision": "experiments.report_work_precision",
    "stability": "experiments.stability",
    "zwidth": "experiments.zwidth",
    "finger_cost": "experiments.finger_cost",
    "multidof": "experiments.multidof_rrr",
    "telerobotics": "experiments.telerobotics",
}

REPO = Path(__file__).resolve().parent.parent


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = __doc__.splitlines()[0]
    p.add_argument("--out", type=Path, default=REPO / "report", help="output folder (report/)")
    p.add_argument(
        "--only",
        nargs="+",
        choices=list(SECTIONS),
        metavar="SECTION",
        help=f"build only these sections ({', '.join(SECTIONS)})",
    )
    p.add_argument("--quick", action="store_true", help="reduced grids and fewer subjects")
    add_sweep_arguments(p)


def run_from_args(args: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    options = sweep_options_from_args(args)
    names = args.only or list(SECTIONS)
    built = []
    failed = []
    t_all = time.perf_counter()
    for name in names:
        t0 = time.perf_counter()
        print(f"report: {name} ...", file=sys.stderr, flush=True)
        try:
            module = importlib.import_module(SECTIONS[name])
            section = module.build(out, quick=args.quick, sweep_options=options)
        except Exception as exc:  # noqa: BLE001 - one broken section must not lose the rest
            import traceback

            failed.append(name)
            traceback.print_exc()
            section = {
                "title": name,
                "markdown": f"**This section failed to build:** `{exc!r}`\n",
                "figures": [],
                "data": {"error": repr(exc)},
            }
        section["name"] = name
        section["seconds"] = time.perf_counter() - t0
        print(f"report: {name} done in {section['seconds']:.1f} s", file=sys.stderr, flush=True)
        built.append(section)
    total = time.perf_counter() - t_all
    write_report(out, built, total, quick=args.quick)
    print(f"report: {out / 'index.html'} ({total:.0f} s)")
    for s in built:
        for line in s.get("headline", []):
            print(f"  {line}")
    return 1 if failed else 0


def write_report(out: Path, sections: list[dict], total_s: float, *, quick: bool) -> None:
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    head = [
        "# DECAFF: the source's experiments, re-run",
        "",
        f"Built {stamp} in {total_s:.0f} s{' (quick mode: reduced grids)' if quick else ''}. "
        "Every number below comes from this project's code: the simulated device, the real "
        "haptic_pc controllers and vr_pc contact model in lockstep, and the statistics module. "
        "The source's figures are quoted beside ours.",
        "",
        "Contents: " + ", ".join(f"[{s['title']}](#{_anchor(s['title'])})" for s in sections),
        "",
    ]
    body = []
    for s in sections:
        body += [
            f"## {s['title']}",
            "",
            s["markdown"].strip(),
            "",
            f"*(section built in {s['seconds']:.1f} s)*",
            "",
        ]
    md = "\n".join(head + body)
    (out / "index.md").write_text(md)
    (out / "index.html").write_text(markdown_to_html(md, title="DECAFF report"))
    data = {
        s["name"]: {"title": s["title"], "seconds": s["seconds"], **s.get("data", {})}
        for s in sections
    }
    (out / "data.json").write_text(json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(o: object) -> object:
    try:
        return float(o)  # numpy scalars
    except (TypeError, ValueError):
        return str(o)


def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


# -- markdown to HTML: markdown-it-py (CommonMark + tables, inline HTML for sub/sup) --

STYLE = """
body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;line-height:1.45}
table{border-collapse:collapse;margin:1em 0}
td,th{border:1px solid #bbb;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#eee}
img{max-width:100%}
code{background:#f4f4f4;padding:0 2px}
p:has(> img:only-child){text-align:center}
p:has(> img + img){display:grid;grid-template-columns:repeat(auto-fill,minmax(360px,1fr));
  gap:8px;align-items:start}
p:has(> img + img) > img{width:100%;border:1px solid #ddd}
"""


def _markdown() -> Any:
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": True, "typographer": False}).enable("table")

    def heading_ids(state: Any) -> None:
        tokens = state.tokens
        for i, tok in enumerate(tokens):
            if tok.type == "heading_open" and i + 1 < len(tokens):
                text = "".join(
                    c.content for c in (tokens[i + 1].children or []) if c.type == "text"
                )
                tok.attrSet("id", _anchor(text))

    md.core.ruler.push("heading_ids", heading_ids)
    return md


def markdown_to_html(md: str, title: str) -> str:
    """The report's markdown as one HTML page (markdown-it-py, CommonMark with tables)."""
    body = _markdown().render(md)
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{STYLE}</style></head><body>\n{body}</body></html>\n"
    )
