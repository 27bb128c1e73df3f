"""The machinery of the work-precision benchmark: scenes, runs, reference, errors.

Rules of this module: every method — the exact stepper (the product path,
:class:`simulation.world.World`) and the baselines
(:class:`simulation.integrators.ComparisonWorld`) — runs the same scene
through the same loop (``advance_to`` each 1 kHz sample), and every error is
measured the same way against one **independent reference**: scipy's DOP853
at ``rtol = 1e-13`` (``atol = 1e-16``), restarted at every breakpoint,
contacts located as events on its dense output, the peak at the zero of the
velocity on its dense output. Its own error floor is estimated from its
self-convergence (the same run at ``rtol = 1e-12``).

Error measures (degrees at the finger; 1 deg = 1.4 mm at the fingertip):

* ``sample_err_deg`` — max |thimble angle - reference| at the 1 kHz samples;
* ``peak_err_deg`` — error of the located peak (largest thimble angle: the
  peak penetration where there is a surface);
* ``err_deg`` — the larger of the two: the figure every diagram and table uses;
* ``contact_time_err_s`` — error of the first-contact instant.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import statistics
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from shared.spec import DEVICE
from simulation.integrators import ComparisonWorld
from simulation.linear import LinearMode
from simulation.params import DrumParams, WallParams, WorldParams, deg_to_m
from simulation.reference_driver import ReferenceWorld
from simulation.scene import load_scene
from simulation.world import World

SCENES_DIR = Path(__file__).resolve().parent.parent / "scenes"
#: the hard scenes from ``scenes/`` in the benchmark, with its (shorter) durations (s).
HARD_SCENES = {
    "hard_wall_11hz_fractional_delay": 0.4,
    "hard_stiff_damping_1e5": 0.4,
    "hard_toggled_graze": 0.1,
    "hard_toggling_1ms": 0.25,
    "hard_wall_1khz_delay_1ms": 0.25,
}
#: contact damping (N s/m) from which the reference is Radau (DOP853 would need 1e-7 s steps).
STIFF_DAMPING = 1e4

R = DEVICE.fingertip_radius_m
SAMPLE_S = 1e-3
TO_DEG = 180.0 / math.pi / R
REF_RTOL = 1e-13
REF_ATOL = 1e-16
#: a run is abandoned once it has taken this long (s): tighter settings of
#: that method only cost more, and the table says "abandoned".
RUN_CAP_S = 6.0

Intent = Callable[[float], tuple[float, float]]


@dataclasses.dataclass(frozen=True)
class Scene:
    name: str
    params: WorldParams
    intent: Intent
    duration_s: float
    about: str


def grasp(start: float, stop: float, peak_deg_s: float, t0: float = 0.02) -> Intent:
    """Minimum-jerk intent from ``start`` to ``stop`` deg (fingertip metres)."""
    dur = 1.875 * abs(stop - start) / peak_deg_s
    x0, x1 = deg_to_m(start, R), deg_to_m(stop, R)

    def intent(t: float) -> tuple[float, float]:
        if t <= t0:
            return x0, 0.0
        if t >= t0 + dur:
            return x1, 0.0
        s = (t - t0) / dur
        return (
            x0 + (x1 - x0) * (10 * s**3 - 15 * s**4 + 6 * s**5),
            (x1 - x0) * (30 * s**2 - 60 * s**3 + 30 * s**4) / dur,
        )

    return intent


def tapping(lo_deg: float, hi_deg: float, hz: float) -> Intent:
    """``lo`` to ``hi`` and back, ``hz`` times a second (a cosine)."""
    w = 2 * math.pi * hz
    lo, amp = deg_to_m(lo_deg, R), deg_to_m(hi_deg - lo_deg, R)

    def intent(t: float) -> tuple[float, float]:
        return lo + amp * 0.5 * (1 - math.cos(w * t)), amp * 0.5 * w * math.sin(w * t)

    return intent


def _graze_drum_deg() -> float:
    free = World(
        WorldParams(drum="fixed", fixed_drum_deg=179.0), tapping(20, 60, 2), track_peak=True
    )
    free.advance_to(0.4)
    return math.degrees((free.observer.peak_thimble_m - 1e-6) / R)  # 1 µm below the free peak


def benchmark_scenes(quick: bool = False) -> list[Scene]:
    stiff = DrumParams(contact_stiffness_n_per_m=1e6, contact_damping_n_s_per_m=0.5)
    out = [
        Scene(
            "free_finger",
            WorldParams(drum="none"),
            grasp(20, 90, 974),
            0.2,
            "no contact, the source's fastest grasp (974 deg/s)",
        ),
        Scene(
            "stiff_wall_1e6_bounces",
            WorldParams(drum="fixed", fixed_drum_deg=45.0, drum_params=stiff),
            grasp(20, 70, 974),
            0.2,
            "fixed drum, contact 1e6 N/m, 0.5 N s/m: the thimble bounces",
        ),
    ]
    if quick:
        return out
    graze = _graze_drum_deg()
    out[1:1] = [
        Scene(
            "wall_stable_1khz",
            WorldParams(drum="none", coupled=True, wall=WallParams(45.0, 71.42, 6.5, 1000.0)),
            grasp(20, 70, 600),
            0.25,
            "sampled wall K = 71.42, B = 6.5, 1 kHz",
        ),
        Scene(
            "wall_300hz_offgrid",
            WorldParams(drum="none", coupled=True, wall=WallParams(45.0, 714.2, 6.5, 300.0)),
            grasp(20, 70, 600),
            0.25,
            "sampled wall at 300 Hz beside the 1 kHz operator: steps that do not divide 1 ms",
        ),
        Scene(
            "wall_active_b650_1khz",
            WorldParams(drum="none", coupled=True, wall=WallParams(45.0, 7142.0, 650.0, 1000.0)),
            grasp(20, 55, 300),
            0.25,
            "sampled wall K = 7142, B = 650, 1 kHz: active (grows per sample until F_max)",
        ),
    ]
    for name, duration_s in HARD_SCENES.items():
        sc = load_scene(SCENES_DIR / f"{name}.toml")
        out.append(Scene(name, sc.world_params, sc.script.intent_m(R), duration_s, sc.description))
    out.insert(
        len(out) - len(HARD_SCENES),
        Scene(
            "grazing_1um_drum",
            WorldParams(drum="fixed", fixed_drum_deg=graze),
            tapping(20, 60, 2),
            0.4,
            "fixed drum 1 µm below the free peak: a graze",
        ),
    )
    return out


def with_params(params: WorldParams, **changes: Any) -> WorldParams:
    return dataclasses.replace(params, **changes)


@contextlib.contextmanager
def residual_off() -> Iterator[None]:
    """The exact stepper as it was: the 1e-12 s cache quantum's residual not stepped."""
    saved = LinearMode.DEBT_LIMIT_S
    LinearMode.DEBT_LIMIT_S = math.inf
    try:
        yield
    finally:
        LinearMode.DEBT_LIMIT_S = saved


def maker(scene: Scene, method: str, setting: float | None) -> Callable[[], World]:
    """A factory of fresh worlds for ``method`` at ``setting`` (step, rtol or segment)."""
    p, intent = scene.params, scene.intent
    if method in ("exact", "exact_no_residual"):
        params = p if setting is None else with_params(p, max_step_s=setting)
        return lambda: World(params, intent, track_peak=True)
    if method in ("independent", "independent_small_steps"):
        stiff = p.drum_params.contact_damping_n_s_per_m >= STIFF_DAMPING and p.drum != "none"
        small = method == "independent_small_steps"
        if stiff:
            step = 1e-4 if small else 1e-3
            return lambda: ReferenceWorld(
                p, intent, rtol=setting, atol=1e-16, method="Radau", solver_max_step_s=step
            )
        step = 1e-5 if small else 2e-5
        return lambda: ReferenceWorld(
            p, intent, rtol=setting, atol=REF_ATOL, solver_max_step_s=step
        )
    if method in ("reference", "reference_small_steps"):
        max_step = 1e-4 if method == "reference_small_steps" else math.inf
        return lambda: ComparisonWorld(
            p,
            intent,
            method="dop853",
            rtol=setting,
            atol=setting * 1e-3,
            solver_max_step_s=max_step,
            track_peak=True,
        )
    if method in ("euler", "semi_implicit", "implicit", "rk4"):
        return lambda: ComparisonWorld(p, intent, method=method, step_s=setting, track_peak=True)
    return lambda: ComparisonWorld(p, intent, method=method, rtol=setting, track_peak=True)


def run_once(make: Callable[[], World], duration_s: float, cap_s: float = RUN_CAP_S) -> dict:
    """One timed run: samples, peak, first contact, counters (``seconds``)."""
    world = make()
    n = int(round(duration_s / SAMPLE_S))
    xs = np.full(n, np.nan)
    status = "ok"
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        try:
            world.advance_to(k * SAMPLE_S)
        except (RuntimeError, ValueError, OverflowError, FloatingPointError):
            status = "failed"
            break
        if not all(abs(v) < 1e6 for v in world.s):  # also catches nan
            status = "diverged"
            break
        xs[k - 1] = world.s[2]
        if time.perf_counter() - t0 > cap_s and k < n:
            status = "abandoned"
            break
    elapsed = time.perf_counter() - t0
    return {
        "x": xs,
        "peak": world.observer.peak_thimble_m,
        "tc": world.observer.first_contact_s,
        "events": world.observer.n_events,
        "segments": world.observer.n_segments,
        "steps": getattr(world, "n_steps", world.observer.n_segments),
        "starts": getattr(world, "n_starts", 0),
        "setup_s": getattr(world, "setup_s", 0.0),
        "stepping_s": getattr(world, "stepping_s", 0.0),
        "status": status,
        "seconds": elapsed,
    }


def timed(make: Callable[[], World], duration_s: float, repeats: int) -> tuple[dict, list[float]]:
    """The first run's results and the times of ``repeats`` runs (one if slow)."""
    first = run_once(make, duration_s)
    times = [first["seconds"]]
    if first["status"] == "ok" and first["seconds"] < 1.0:
        for _ in range(repeats - 1):
            times.append(run_once(make, duration_s)["seconds"])
    return first, times


def errors(res: dict, ref: dict) -> dict:
    """The same error measures for every method, against the reference."""
    if res["status"] != "ok":
        return {
            "sample_err_deg": None,
            "peak_err_deg": None,
            "err_deg": None,
            "contact_time_err_s": None,
        }
    sample = float(np.max(np.abs(res["x"] - ref["x"]))) * TO_DEG
    peak = abs(res["peak"] - ref["peak"]) * TO_DEG
    tc = None
    if ref["tc"] is not None:
        tc = math.inf if res["tc"] is None else abs(res["tc"] - ref["tc"])
    return {
        "sample_err_deg": sample,
        "peak_err_deg": peak,
        "err_deg": max(sample, peak),
        "contact_time_err_s": tc,
    }


def reference(scene: Scene) -> tuple[dict, dict]:
    """The reference run and its self-convergence.

    The reference is :class:`simulation.reference_driver.ReferenceWorld`:
    independent of the stepper's loop and matrices (its own breakpoints,
    forces written out, contacts located on DOP853's dense output), at rtol
    1e-13 with steps of at most 2e-5 s; on a stiff contact (damping >= 1e4
    N s/m: an eigenvalue near -2e7 1/s) Radau at rtol 1e-11. Its floor is the
    larger difference to the same driver at a 10x looser rtol and at half
    the largest step (a different step sequence)."""
    stiff = (
        scene.params.drum_params.contact_damping_n_s_per_m >= STIFF_DAMPING
        and scene.params.drum != "none"
    )
    rtol = 1e-11 if stiff else REF_RTOL
    ref = run_once(maker(scene, "independent", rtol), scene.duration_s, cap_s=math.inf)
    conv = {}
    for key, method, r in (
        ("10x rtol", "independent", rtol * 10),
        ("small steps", "independent_small_steps", rtol),
    ):
        other = run_once(maker(scene, method, r), scene.duration_s, cap_s=math.inf)
        conv[key] = errors(other, ref)
    floor = max(conv["10x rtol"]["err_deg"], conv["small steps"]["err_deg"])
    return ref, {
        "driver": "Radau" if stiff else "DOP853",
        "rtol": rtol,
        "atol": 1e-16 if stiff else REF_ATOL,
        "seconds": ref["seconds"],
        "events": ref["events"],
        "vs_rtol": conv,
        "floor_deg": floor,
    }


def spread(times: list[float]) -> dict:
    return {
        "time_min_s": min(times),
        "time_median_s": statistics.median(times),
        "time_max_s": max(times),
        "repeats": len(times),
    }
