"""A run's finger angle, drum angle and force against time, as a PNG (one per controller).

Drawn from haptic_pc's cycle log (read with :func:`demo.summary.read_cycle_log`):
beta with the surface position, the drum angle (beta faint beside it), and the
latest force code (% of F_max; a gap where the latest code was an alpha code, the
drum positioned instead of pressing), on one time axis. The controller's colour is
the one every figure of the project gives it (:mod:`experiments.palette`). matplotlib comes with the
``experiments`` extra; without it :func:`plot_cycle_trace` raises
:class:`PlotUnavailable` and the demo says so instead of drawing.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from demo.summary import CycleTrace
from shared.extras import install_hint

__all__ = ["PlotUnavailable", "plot_cycle_trace"]


class PlotUnavailable(RuntimeError):
    """matplotlib is not installed; the message says how to get it."""


def plot_cycle_trace(
    trace: CycleTrace,
    path: str | Path,
    *,
    controller: str,
    surface_deg: float,
    title: str = "",
) -> Path:
    """Write the three-panel PNG to ``path`` and return it. ValueError on an empty trace."""
    if len(trace) == 0:
        raise ValueError("plot_cycle_trace: the cycle log has no rows")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise PlotUnavailable(
            f"no plot: matplotlib is not installed ({exc}); {install_hint('experiments')}"
        ) from None
    from experiments.palette import REAL_WALL, controller_colour, controller_label

    colour = controller_colour(controller)
    t = trace.t_s - trace.t_s[0]
    fig, (ax_b, ax_d, ax_f) = plt.subplots(3, 1, figsize=(9.0, 6.0), sharex=True)
    ax_b.plot(t, trace.beta_deg, "-", color=colour, lw=1, label="finger angle beta")
    ax_b.axhline(surface_deg, color=REAL_WALL, ls="--", lw=1, label=f"surface {surface_deg:g} deg")
    ax_b.set_ylabel("beta (deg)")
    ax_b.legend(fontsize=7, loc="upper right")
    nan = np.full(len(trace), math.nan)
    drum = trace.drum_deg if trace.drum_deg is not None else nan
    force = trace.force_pct if trace.force_pct is not None else nan
    ax_d.plot(t, trace.beta_deg, "-", color="0.75", lw=1, label="beta")
    ax_d.plot(t, drum, "-", color=colour, lw=1, label="drum angle")
    ax_d.set_ylabel("drum (deg)")
    ax_d.legend(fontsize=7, loc="upper right")
    if not np.isfinite(drum).any():
        ax_d.text(0.5, 0.5, "no drum_deg in this log", transform=ax_d.transAxes, ha="center")
    ax_f.plot(t, force, "-", color=colour, lw=1, drawstyle="steps-post", label="force code")
    ax_f.set_ylim(-5, 105)
    ax_f.set_ylabel("force (% F_max)")
    ax_f.legend(
        fontsize=7,
        loc="upper right",
        title="gaps: an alpha code (drum positioned)",
        title_fontsize=7,
    )
    ax_f.set_xlabel("time since the log's first cycle (s)")
    if not np.isfinite(force).any():
        ax_f.text(0.5, 0.5, "no force_pct in this log", transform=ax_f.transAxes, ha="center")
    for ax in (ax_b, ax_d, ax_f):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title or f"{controller_label(controller)}: beta, drum and force", fontsize=10)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
