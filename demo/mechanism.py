"""``./run demo --mechanism prismatic|revolute|3p|rrr``: a multi-DOF device over the cable.

For each controller run (DECAFF-A by default; ``--compare`` runs DECAFF-A,
DECAFF-B and traditional in turn):

1. ``tools/socat_pair.sh`` creates the pty pair;
2. ``vr-pc --mechanism M --scene S`` starts on one end (headless with PNG
   snapshots unless there is a display): it answers every report frame with
   one reply frame, two slots a joint (``protocol._joints``);
3. ``haptic-pc --mechanism M --scene S`` starts on the other end with the
   simulated mechanism: the scene's operator moves the tip toward its goal
   beyond the wall and holds it there; every 1 kHz control cycle is logged;
4. at the end the tip's signed distance to the scene's surfaces is computed
   from the log for every cycle (``demo.mechanism_summary``), and the summary
   is printed and written as JSON.

The scene ``S`` is ``--scene`` or, by default, the mechanism's rigid wall
(``scenes/multidof_M_wall.toml``). Both programs read the same file: the
device its mechanism, start pose, operator and control settings; the display
its surfaces. The summary has the finger demo's keys (the ``*_deg`` figures
as angles on the revolute joint's lever, null for the other mechanisms,
as the multi-DOF scenes report them) and ``mechanism``, ``scene``,
``contact_error_mm``, ``max_penetration_mm``, ``oscillation_mm``,
``rest_error_mm``, ``first_contact_s`` and ``contacts``.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import math
import sys
import time
from pathlib import Path

import numpy as np

from demo.mechanism_summary import SETTLE_WINDOW_S, signed_distances_m, tip_metrics
from demo.readout import CLEAR_LINE, summary_table, terminal_width
from shared.extras import install_hint

__all__ = ["MECHANISM_ROWS", "MechanismLog", "format_mechanism_table", "read_mechanism_columns"]

#: The rows of the printed comparison, with what each measures.
MECHANISM_ROWS = (
    ("contact error", "contact_error_mm", "{:+.3f} mm",
     "the tip's distance to the surface when the device first resisted; 0 is best, - is inside"),
    ("max penetration", "max_penetration_mm", "{:.3f} mm",
     "deepest the tip went inside a surface in the run; smaller is better"),
    ("rest", "rest_error_mm", "{:+.3f} mm",
     f"mean distance over the last {SETTLE_WINDOW_S:g} s (where the tip rests; - inside)"),
    ("oscillation", "oscillation_mm", "{:.3f} mm",
     f"max - min of the distance over the last {SETTLE_WINDOW_S:g} s; smaller is better"),
    ("contacts", "contacts", "{:d}",
     "runs of cycles the device resisted the tip; a bouncing tip makes many"),
    ("exchanges per second", "exchanges_per_s", "{:.1f}",
     "report frames sent to vr-pc per second; should equal S"),
    ("invalid bytes", "invalid_bytes", "{:d}", "bytes either side refused; 0 expected"),
    ("loop rate", "loop_achieved_hz", "{:.1f} Hz",
     "haptic-pc's achieved control-loop rate; the target is 1000 Hz"),
)  # fmt: skip


class MechanismLog:
    """The columns of haptic-pc's mechanism cycle log the summary needs."""

    def __init__(
        self, t_s: np.ndarray, tip_m: np.ndarray, resisting: np.ndarray, exchange: np.ndarray
    ) -> None:
        self.t_s, self.tip_m, self.resisting, self.exchange = t_s, tip_m, resisting, exchange

    def __len__(self) -> int:
        return len(self.t_s)


def _joints(header: list[str], prefix: str) -> list[str]:
    return [h for h in header if h.startswith(prefix) and h[len(prefix) :].isdigit()]


def read_mechanism_columns(path: str | Path) -> MechanismLog:
    """Read the mechanism cycle log: time, tip, whether the device resisted (a stop
    touched or a link force was non-zero), exchange cycles. Rows whose tip is not a
    number (the safe row written at exit, if any) are dropped."""
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = list(reader.fieldnames or [])
        need = ("t_s", "tip_x_m", "tip_y_m", "tip_z_m")
        missing = [c for c in need if c not in header]
        if missing:
            raise ValueError(f"{path}: not a mechanism cycle log (no {', '.join(missing)})")
        contacts, forces = _joints(header, "stop_contact"), _joints(header, "link_force")
        t, tip, res, ex = [], [], [], []
        for row in reader:
            try:
                p = [float(row[c]) for c in need]
            except (TypeError, ValueError):
                continue
            if not all(math.isfinite(v) for v in p):
                continue
            resist = any(row.get(c) in ("1", "True", "true") for c in contacts) or any(
                _nonzero(row.get(c)) for c in forces
            )
            t.append(p[0])
            tip.append(p[1:])
            res.append(resist)
            ex.append(row.get("exchange") in ("1", "True", "true"))
    if not t:
        raise ValueError(f"{path}: the mechanism cycle log has no rows")
    return MechanismLog(
        np.array(t), np.array(tip, dtype=float), np.array(res, bool), np.array(ex, bool)
    )


def _nonzero(cell: str | None) -> bool:
    try:
        return float(cell) != 0.0 if cell not in (None, "") else False
    except ValueError:
        return False


def format_mechanism_table(summaries: list[dict]) -> str:
    """The runs side by side, then a line per row saying what it measures."""
    heads = [s["controller"] + (" + brake" if s.get("brake") else "") for s in summaries]
    legend_w = max(len(label) for label, *_ in MECHANISM_ROWS)
    legend = [f"{label.ljust(legend_w)}  {text}" for label, _, _, text in MECHANISM_ROWS]
    return "\n".join([summary_table(summaries, MECHANISM_ROWS, heads, 18), "", *legend])


def default_scene(mechanism: str) -> str:
    """The mechanism's rigid-wall scene (a bundled scene name, found by resolve_scene)."""
    return f"multidof_{mechanism}_wall"


class MechanismRunMixin:
    """What a mechanism run does differently from a finger run (``demo.__main__.Run``)."""

    args: argparse.Namespace
    controller: str
    out: Path

    def mechanism_commands(self, vr_port: str, haptic_port: str, window: bool) -> tuple[list, list]:
        """vr-pc's and haptic-pc's command lines (without the program path)."""
        args = self.args
        coding = "decaff-b" if self.controller == "decaff-b" else "decaff-a"
        vr = [
            "--port", vr_port, "--mechanism", args.mechanism, "--scene", args.scene_path,
            "--coding", coding, "--stats-json", str(self.vr_stats),
            "--screenshot", str(self.screenshot), "--screenshot-every", "2",
        ]  # fmt: skip
        if not window:
            vr += ["--headless"]
        haptic = [
            "--port", haptic_port, "--mechanism", args.mechanism, "--scene", args.scene_path,
            "--controller", self.controller, "--seconds", f"{args.seconds:g}",
            "--exchange-hz", f"{args.exchange_hz:g}", "--log", str(self.log_path), "--no-keys",
        ]  # fmt: skip
        if args.brake and self.controller != "traditional":
            haptic += ["--brake"]
        if args.pace:
            vr += ["--pace"]
            haptic += ["--pace"]
        return vr, haptic

    def watch_mechanism(self, quiet: bool) -> None:
        """On a terminal, a live line: time, the tip's distance to the nearest surface."""
        tty = sys.stdout.isatty() and not quiet
        shapes = self.scene.shapes
        width = terminal_width() - 1
        pos = 0
        header: list[str] | None = None
        last: dict[str, str] | None = None
        while self.haptic.poll() is None:  # type: ignore[attr-defined]
            time.sleep(0.25)
            if not tty or not self.log_path.exists():
                continue
            with open(self.log_path, newline="") as fh:
                fh.seek(pos)
                chunk = fh.read()
            lines = chunk.split("\n")
            done = lines[:-1]
            pos += sum(len(ln) + 1 for ln in done)
            for ln in done:
                cells = next(csv.reader([ln]), [])
                if header is None:
                    header = cells
                elif len(cells) == len(header):
                    last = dict(zip(header, cells, strict=True))
            if last is None:
                continue
            try:
                tip = np.array([[float(last[c]) for c in ("tip_x_m", "tip_y_m", "tip_z_m")]])
                sd = float(signed_distances_m(tip, shapes)[0])
                line = (
                    f"{self.controller:<11} t {float(last['t_s']):6.2f} s  tip "
                    f"{1e3 * sd:+8.3f} mm from the surface"
                )
            except (KeyError, ValueError):
                continue
            print(CLEAR_LINE + line[:width], end="", flush=True)
        if tty:
            print(CLEAR_LINE, end="", flush=True)

    def mechanism_summary(self, haptic_stats: dict, vr_stats: dict) -> dict:
        from demo.__main__ import fresh

        log = read_mechanism_columns(self.log_path)
        sd = signed_distances_m(log.tip_m, self.scene.shapes)
        tip = tip_metrics(log.t_s, sd, log.resisting)
        self.plot_note = self._plot_tip(log, sd)
        duration = float(log.t_s[-1] - log.t_s[0]) if len(log) > 1 else math.nan
        exchanges = int(np.count_nonzero(log.exchange))
        lever = (
            getattr(self.scene.geometry, "lever_m", None)
            if self.args.mechanism == ("revolute")
            else None
        )
        deg = (
            (lambda mm: None if mm is None else math.degrees(1e-3 * mm / lever))
            if lever
            else (lambda mm: None)
        )
        ctl = self.scene.loop
        started = self.args.started_epoch_s
        return {
            "mechanism": self.args.mechanism,
            "scene": self.scene.name,
            "scene_file": self.args.scene_path,
            "controller": self.controller,
            "brake": bool(self.args.brake and self.controller != "traditional"),
            "device": "simulated",
            **tip,
            "contact_error_deg": deg(tip["contact_error_mm"]),
            "max_penetration_deg": deg(tip["max_penetration_mm"]),
            "rest_penetration_deg": deg(max(0.0, -tip["rest_error_mm"])),
            "oscillation_deg": deg(tip["oscillation_mm"]),
            "presses": tip["contacts"],
            "exchanges_per_s": exchanges / duration if duration > 0 else math.nan,
            "exchanges": exchanges,
            "reply_latency_ms_p50": 1e3
            * vr_stats.get("reply_latency", {}).get("median_s", math.nan),
            "reply_latency_ms_p99": 1e3 * vr_stats.get("reply_latency", {}).get("p99_s", math.nan),
            "invalid_bytes": int(haptic_stats.get("invalid_bytes", 0))
            + int(vr_stats.get("invalid", 0)),
            "frames_lost": haptic_stats.get("frames_lost"),
            "surface_deg": None,
            "stiffness_n_per_m": ctl.wall_stiffness_n_per_m,
            "damping_n_s_per_m": ctl.wall_damping_n_s_per_m,
            "exchange_hz": self.args.exchange_hz,
            "seconds": duration,
            "loop_achieved_hz": haptic_stats.get("achieved_hz"),
            "loop_missed_fraction": haptic_stats.get("missed_fraction"),
            "safe_reason": haptic_stats.get("safe_reason"),
            "started_utc": datetime.datetime.fromtimestamp(started, datetime.UTC).isoformat(
                timespec="seconds"
            ),
            "log": fresh(self.log_path, started),
            "screenshot": fresh(self.screenshot, started),
            "plot": fresh(self.plot_path, started),
            **({"plot_note": self.plot_note} if self.plot_note else {}),
        }

    def _plot_tip(self, log: MechanismLog, sd: np.ndarray) -> str | None:
        """The tip's signed distance against time, the device's resistance shaded."""
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt
        except ImportError as exc:
            return f"no plot: matplotlib is not installed ({exc}); {install_hint('experiments')}"
        from experiments.palette import REAL_WALL, controller_colour

        t = log.t_s - log.t_s[0]
        fig, ax = plt.subplots(figsize=(9.0, 3.6))
        ax.plot(t, 1e3 * sd, "-", color=controller_colour(self.controller), lw=1,
                label="tip's distance to the surface")  # fmt: skip
        ax.axhline(0.0, color=REAL_WALL, ls="--", lw=1, label="surface")
        ax.fill_between(t, 0, 1, where=log.resisting, transform=ax.get_xaxis_transform(),
                        color="0.85", lw=0, label="device resisting")  # fmt: skip
        ax.set_xlabel("time (s)")
        ax.set_ylabel("distance (mm; < 0 inside)")
        ax.set_title(
            f"{self.args.mechanism}, {self.controller}: {self.scene.name}, "
            f"S {self.args.exchange_hz:g} Hz"
        )
        ax.legend(fontsize=7, loc="upper right")
        fig.tight_layout()
        fig.savefig(self.plot_path, dpi=110)
        plt.close(fig)
        return None
