"""What accuracy costs in time: contact error, penetration and oscillation vs S and baud.

Rules of this module: every number comes from an in-process lockstep run
(:func:`lockstep.run_simulated`: simulated device, the real haptic
core and controllers, vr_pc's contact model and the real byte codec, no
serial port, no sleeping). One grid point is one run, computed by the
module-level :func:`accuracy_point` (a pure function of its JSON scene) and
run in parallel and cached by :func:`experiments.sweep.sweep`.
:func:`build` is what ``experiments/report.py`` calls.

The scene (every run)
---------------------

* Rigid surface: K = 7142 N/m, B = 650 N·s/m for S <= 11 Hz and 246 N·s/m
  above (the source's pairing of B with its two exchange rates, extended to
  the whole S axis: "low" rates take the low-rate B). B hardly matters here:
  K alone saturates F_max = 10 N within about one degree.
* Surfaces at 41.3, 52.6 and 63.7 deg (inside the source's 40–70 deg,
  with different fractional parts so the one-degree rounding is averaged,
  and different contact instants so the exchange phase is too). Numbers are
  means over the surfaces. ``quick`` (for tests) keeps the surfaces and the
  fast grasp but runs S = 11, 29, 100 Hz and 9600 baud only.
* Operator: :class:`simulation.operator.FastGrasp` from 20 deg to 20 deg past
  the surface (so the hand keeps pressing, about 2.8 N, after contact) with a
  peak speed of 500 deg/s (fast) or 150 deg/s (slow), starting at
  ``start_s = 0.3`` s so the drum, which starts retracted at 180 deg, has
  settled. The run lasts until 1.0 s after the intended move ends.
* World effect: ``slew_limit_m_per_s = 1.5`` on the drum servo reference
  (1074 deg/s at r = 0.08 m), so the unlimited position servo does not
  overshoot on the first big swing.

What is measured (on the world's *true* finger angle, ``probes["true_deg"]``)
------------------------------------------------------------------------------

* **contact error** = the finger's angle at its *first stop* minus the
  surface, deg (signed: negative = stopped short, e.g. by DECAFF's drum
  calibration or DECAFF-B's early latch; positive = past the surface). The
  first stop is the first cycle, after the finger has moved 2 deg from its
  start, at which it stops advancing. Tables give the mean of ``|error|``
  over the surfaces (the signed mean is in ``data``).
* **peak penetration** = ``max(true beta) - surface`` over the run, >= 0.
* **oscillation** = max - min of the true finger angle over the last 0.5 s
  (the finger pressing on the surface); the source's measure, max - min of
  the last 10 betas sent, is in ``data`` as ``osc_reports_deg``.

Exchange rate and baud rate
---------------------------

The core exchanges every ``round(1000 / S)`` cycles of its 1 kHz loop, so the
S actually run is ``1000 / round(1000 / S)`` (29 -> 29.4 Hz). The reply
arrives after two bytes of wire time, ``delay = 2 * 10 bits / baud`` (2.08 ms
at 9600). The fastest usable exchange at a baud rate is the wire limit
``1 / delay`` capped by the loop: the exchange period must be a whole number
of cycles no shorter than the round trip, ``every = ceil(delay * 1000)``
(9600 -> 3 cycles = 333 Hz; 19200 -> 2 = 500 Hz; 38400 and faster -> 1 =
1000 Hz). The baud table runs each baud at S = 29 Hz (the delay alone) and
at its fastest S.

The cost of the one-degree byte (the "fine wire", ``wire = "fine"``) is
explained and built in :mod:`experiments.fine_wire`; the tables, figures and
the report text are written by :mod:`experiments.accuracy_report`.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from experiments.fine_wire import run_fine
from shared.blas import pin_blas_threads
from vr_pc.contact_model import Surface

__all__ = [
    "BAUDS",
    "EXCHANGE_HZ",
    "accuracy_point",
    "accuracy_scene",
    "build",
    "grids",
    "max_exchange_hz",
    "reply_delay_s",
]

VERSION = "3"

#: Exchange rates of the S sweep (Hz, before rounding to whole loop cycles).
EXCHANGE_HZ = (5.0, 8.0, 11.0, 15.0, 20.0, 29.0, 40.0, 60.0, 100.0, 150.0, 200.0, 333.0)
#: Baud rates of the baud sweep.
BAUDS = (9600, 19200, 38400, 57600, 115200)
CONTROLLERS = ("decaff-a", "decaff-b", "traditional")
SPEEDS_DEG_S = (500.0, 150.0)
SURFACES_DEG = (41.3, 52.6, 63.7)
K_RIGID = 7142.0
LOOP_HZ = 1000.0
START_DEG = 20.0
START_S = 0.3
PRESS_DEG = 20.0
SETTLE_S = 1.0
OSC_WINDOW_S = 0.5
SLEW_M_PER_S = 1.5
#: DECAFF-B's zone depth (deg): its latch needs beta' T below it (eq. 5.5).
ZONE_DEG = 10.0

#: Exchange rates of the one-degree comparison.
FINE_HZ = (29.0,)
#: Surfaces of the one-degree comparison (fractional parts spread over 0..1).
FINE_SURFACES_DEG = (41.3, 44.9, 48.1, 52.6, 56.45, 59.8, 63.7, 66.2)

QUICK_EXCHANGE_HZ = (11.0, 29.0, 100.0)
QUICK_BAUDS = (9600,)


def damping_for(exchange_hz: float) -> float:
    """The source's B for an exchange rate: 650 at <= 11 Hz, else 246 N·s/m."""
    return 650.0 if exchange_hz <= 11.0 else 246.0


def reply_delay_s(baud: float) -> float:
    """Round trip of one byte each way at ``baud`` (8N1), s."""
    from shared.spec import LinkSpec

    return LinkSpec(baud=int(baud)).round_trip_s


def max_exchange_hz(baud: float, loop_hz: float = LOOP_HZ) -> float:
    """The fastest usable exchange rate: the wire limit, on whole loop cycles, Hz."""
    every = max(1, math.ceil(reply_delay_s(baud) * loop_hz - 1e-9))
    return loop_hz / every


def actual_exchange_hz(exchange_hz: float, loop_hz: float = LOOP_HZ) -> float:
    """The exchange rate the core really runs for a requested one."""
    return loop_hz / max(1, round(loop_hz / exchange_hz))


def calibration_point(scene: Mapping[str, Any]) -> dict:
    """The scripted calibration every run uses, as a dict (swept so it is disk-cached).

    The same one :func:`lockstep.run_simulated` records by default
    (a simulated person calibrating the simulated device, about 10–25 s of
    computing); ``scene`` is ``{"calibration": "default"}``.
    """
    from haptic_pc.simulated import simulated_calibration

    return simulated_calibration().to_dict()


@functools.cache
def _calibration(frozen: str) -> Any:
    import json

    from haptic_pc.calibration import Calibration

    return Calibration.from_dict(json.loads(frozen))


# -- one grid point -----------------------------------------------------------------


def first_stop_index(true_deg: np.ndarray, start_deg: float, moved_deg: float = 2.0) -> int:
    """The cycle the finger first stops advancing after moving ``moved_deg`` (-1: never)."""
    moving = np.flatnonzero(true_deg > start_deg + moved_deg)
    if not moving.size:
        return -1
    i = int(moving[0])
    d = np.diff(true_deg[i:])
    stop = np.flatnonzero(d <= 0)
    return i + (int(stop[0]) if stop.size else len(d))


def accuracy_point(scene: Mapping[str, Any]) -> dict[str, Any]:
    """One lockstep run; ``scene``: controller, exchange_hz, delay_s, speed_deg_s,
    surface_deg, damping (N·s/m), wire ("byte" or "fine")."""
    from lockstep import run_simulated

    s = float(scene["surface_deg"])
    speed = float(scene["speed_deg_s"])
    hz = float(scene["exchange_hz"])
    surface = Surface(s, K_RIGID, float(scene["damping"]))
    op = {
        "start_deg": START_DEG,
        "target_deg": s + PRESS_DEG,
        "peak_speed_deg_s": speed,
        "start_s": START_S,
    }
    move_s = 1.875 * (s + PRESS_DEG - START_DEG) / speed
    seconds = round(START_S + move_s + SETTLE_S, 3)
    world_options = {"slew_limit_m_per_s": SLEW_M_PER_S}
    import json

    cal = _calibration(json.dumps(scene["calibration"], sort_keys=True))
    kw = {
        "seconds": seconds,
        "exchange_hz": hz,
        "delay_s": float(scene["delay_s"]),
        "calibration": cal,
    }
    if scene.get("wire", "byte") == "fine":
        res = run_fine(
            scene["controller"], surface, op, world_options=world_options, rate_hz=LOOP_HZ, **kw
        )
    else:
        res = run_simulated(
            scene["controller"],
            surface,
            "fast_grasp",
            operator_params=op,
            world_options=world_options,
            **kw,
        )
    true = np.asarray(res.probes["true_deg"])
    j = first_stop_index(true, START_DEG)
    stop = float(true[j]) if j >= 0 else math.nan
    sel = res.t_s >= res.t_s[-1] - OSC_WINDOW_S
    period = 1.0 / actual_exchange_hz(hz)
    return {
        "actual_hz": actual_exchange_hz(hz),
        "contact_error_deg": stop - s,
        "stop_deg": stop,
        # the drum target the controller commanded when the finger stopped (its frame)
        "gamma_at_stop_deg": float(res.gamma_deg[j]) - s if j >= 0 else math.nan,
        "peak_penetration_deg": float(max(0.0, true.max() - s)),
        "oscillation_deg": float(np.ptp(true[sel])),
        "rest_error_deg": float(np.mean(true[sel])) - s,
        "osc_reports_deg": res.oscillation_last_reports_deg(10),
        "beta_dot_T_deg": speed * period,
        "ended_early": res.ended_early,
    }


# -- the grids -----------------------------------------------------------------------


def accuracy_scene(
    ctl: str, hz: float, delay: float, speed: float, surf: float, wire: str
) -> dict:
    """One run of the sweep as its JSON scene (:func:`accuracy_point`'s input, no calibration)."""
    return {
        "controller": ctl,
        "exchange_hz": float(hz),
        "delay_s": float(delay),
        "speed_deg_s": float(speed),
        "surface_deg": float(surf),
        "damping": damping_for(hz),
        "wire": wire,
    }


def grids(quick: bool, calibration: dict) -> dict[str, list[dict]]:
    """The three sweeps' scenes (``rate``, ``baud``, ``fine``), each with ``calibration``."""
    rates = QUICK_EXCHANGE_HZ if quick else EXCHANGE_HZ
    bauds = QUICK_BAUDS if quick else BAUDS
    speeds = SPEEDS_DEG_S[:1] if quick else SPEEDS_DEG_S
    surfaces = SURFACES_DEG
    d9600 = reply_delay_s(9600)
    out: dict[str, list[dict]] = {"rate": [], "baud": [], "fine": []}
    for ctl in CONTROLLERS:
        for v in speeds:
            for hz in rates:
                for s in surfaces:
                    out["rate"].append(accuracy_scene(ctl, hz, d9600, v, s, "byte"))
            for baud in bauds if v == speeds[0] else ():
                for hz in sorted({29.0, max_exchange_hz(baud)}):
                    for s in surfaces:
                        delay = reply_delay_s(baud)
                        out["baud"].append(accuracy_scene(ctl, hz, delay, v, s, "byte"))
            for hz in FINE_HZ:
                for s in FINE_SURFACES_DEG[:2] if quick else FINE_SURFACES_DEG:
                    for wire in ("byte", "fine"):
                        out["fine"].append(accuracy_scene(ctl, hz, d9600, v, s, wire))
    for scenes in out.values():
        for sc in scenes:
            sc["calibration"] = calibration
    return out


def build(out_dir: Path, *, quick: bool = False, sweep_options: Any = None) -> dict[str, Any]:
    """Run the sweeps, write the figures into ``out_dir``, return the section."""
    from experiments.accuracy_report import write_section
    from experiments.sweep import sweep

    # one BLAS thread in the sweep's worker processes (they inherit the
    # environment): measured, the full grid took 3.7 min instead of 30 s with a
    # thread pool fighting the other worker for 2 cores
    pin_blas_threads()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cal = sweep(
        calibration_point,
        [{"calibration": "default"}],
        version=VERSION,
        options=sweep_options,
        workers=1,
        raise_on_error=True,
        desc="calibration",
    )[0]
    by_grid = grids(quick, cal)
    allscenes = [sc for scenes in by_grid.values() for sc in scenes]
    result = sweep(
        accuracy_point, allscenes, version=VERSION, options=sweep_options, desc="accuracy"
    )
    return write_section(out_dir, by_grid, result, quick=quick, t0=t0)
