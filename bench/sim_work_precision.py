"""What accuracy costs in time: the simulator's work-precision benchmark.

Run: ``.venv/bin/python -m bench.sim_work_precision`` (or ``python
bench/sim_work_precision.py``). Writes ``out/bench/sim_work_precision.json``
(one row per run), ``.md`` (the tables) and ``.png`` (work-precision
diagrams). Under two minutes on two cores.

Five scenes, each integrated by the exact stepper (the product path) and by
the usual alternatives on the *same* piecewise-linear problem
(:mod:`simulation.integrators`): explicit, semi-implicit and implicit Euler
and RK4 at fixed steps, scipy's Radau and LSODA with events at several
tolerances. The reference is the exact stepper with its segments cut ten
times finer (``max_step_s = 1e-4``). Error measures, in degrees at the
finger (1 deg = 1.4 mm at the fingertip):

* ``sample_err_deg`` — max |thimble angle - reference| at the 1 kHz samples;
* ``peak_err_deg`` — error of the true peak (largest thimble angle, i.e. the
  peak penetration where there is a surface) — between samples;
* ``contact_time_err_s`` — error of the first-contact time (contact scenes);
* ``energy_added_j`` — max over samples of (mechanical energy - reference's).

Cost: the minimum of five runs (runs over 0.1 s are timed once) divided by
the exact stepper's time on the same scene, timed in the same process just
before. Then: the real-time factor of a 1 kHz trial with every effect on,
the cost of each effect alone, and the vectorised batch throughput.
"""

from __future__ import annotations

import os

# Tiny matrices: OpenBLAS threads only contend for the two cores (a 9x9 expm
# took 7 ms instead of 0.1 ms while another process was busy). Set before numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from simulation.batch import BatchWalls  # noqa: E402
from simulation.effects import EFFECTS  # noqa: E402
from simulation.integrators import ComparisonWorld  # noqa: E402
from simulation.params import DrumParams, WallParams, WorldParams, deg_to_m  # noqa: E402
from simulation.scene import load_scene  # noqa: E402
from simulation.world import World  # noqa: E402

R = 0.08
OUT = REPO / "out" / "bench"
SAMPLE_S = 1e-3
FIXED_STEPS = (1e-3, 1e-4, 1e-5)
RTOLS = (1e-3, 1e-5, 1e-7, 1e-8)  # Radau stalls at 1e-9 on a resting finger (scipy)
GOAL_EXACT_PEAK_DEG = 1e-9
GOAL_RADAU_PEAK_DEG = 1e-6


def grasp(start: float, stop: float, peak_deg_s: float, t0: float = 0.02) -> Callable:
    """Minimum-jerk intent (fingertip metres)."""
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


def out_and_back(t: float) -> tuple[float, float]:
    w = 2 * math.pi * 2.0
    amp = deg_to_m(40.0, R)
    return deg_to_m(20.0, R) + amp * 0.5 * (1 - math.cos(w * t)), amp * 0.5 * w * math.sin(w * t)


def _graze_drum_deg() -> float:
    free = World(WorldParams(drum="fixed", fixed_drum_deg=179.0), out_and_back, track_peak=True)
    free.advance_to(0.4)
    return math.degrees((free.peak_thimble_m - 1e-6) / R)  # 1 µm below the free peak


def scenes() -> dict[str, tuple[WorldParams, Callable, float, float | None]]:
    """name -> (params, intent, duration_s, surface_deg or None)."""
    stiff = DrumParams(contact_stiffness_n_per_m=1e6, contact_damping_n_s_per_m=0.5)
    graze = _graze_drum_deg()
    return {
        "free_finger": (WorldParams(drum="none"), grasp(20, 90, 974), 0.2, None),
        "wall_stable": (
            WorldParams(
                drum="none",
                coupled=True,
                wall=WallParams(45.0, 71.42, 6.5, 1000.0),
            ),
            grasp(20, 70, 600),
            0.25,
            45.0,
        ),
        "wall_active_b650_1khz": (
            WorldParams(drum="none", coupled=True, wall=WallParams(45.0, 7142.0, 650.0, 1000.0)),
            grasp(20, 55, 300),
            0.25,
            45.0,
        ),
        "stiff_wall_1e6_bounces": (
            WorldParams(drum="fixed", fixed_drum_deg=45.0, drum_params=stiff),
            grasp(20, 70, 974),
            0.2,
            45.0,
        ),
        "grazing_1um_drum": (
            WorldParams(drum="fixed", fixed_drum_deg=graze),
            out_and_back,
            0.4,
            graze,
        ),
    }


def mech_energy(w: World) -> float:
    """Mode-independent mechanical energy (J): kinetic, pad, hand, contact spring."""
    fp, dp = w.finger, w.drum
    xb, vb, xt, vt, xd, vd = w.s
    mt = fp.thimble_mass_kg + (dp.coupled_inertia_kg if w.params.coupled else 0.0)
    e = 0.5 * (fp.bone_mass_kg * vb * vb + mt * vt * vt)
    e += 0.5 * fp.pad_stiffness_n_per_m * (xb - xt) ** 2
    e += 0.5 * fp.hand_stiffness_n_per_m * (w._x_intent_m - xb) ** 2
    if w.params.drum != "none" and xt > xd:
        e += 0.5 * dp.contact_stiffness_n_per_m * (xt - xd) ** 2
    return e


def run_once(make: Callable[[], World], duration: float) -> tuple[dict, float]:
    world = make()
    n = int(round(duration / SAMPLE_S))
    xs = np.empty(n)
    es = np.empty(n)
    diverged = False
    t0 = time.perf_counter()
    for k in range(1, n + 1):
        world.advance_to(k * SAMPLE_S)
        if not all(abs(v) < 1e6 for v in world.s):  # also catches nan
            diverged = True
            break
        xs[k - 1] = world.s[2]
        es[k - 1] = mech_energy(world)
    elapsed = time.perf_counter() - t0
    return {
        "x": xs,
        "e": es,
        "peak": world.peak_thimble_m,
        "tc": world.first_contact_s,
        "events": world.n_events,
        "diverged": diverged,
    }, elapsed


def timed(make: Callable[[], World], duration: float) -> tuple[dict, float]:
    res, best = run_once(make, duration)
    if best < 0.1:
        for _ in range(4):
            _, t = run_once(make, duration)
            best = min(best, t)
    return res, best


def work_precision() -> tuple[list[dict], dict]:
    rows: list[dict] = []
    goals: dict = {}
    for name, (params, intent, duration, _surface) in scenes().items():
        scene_rows, goal = bench_scene(name, params, intent, duration)
        rows += scene_rows
        goals[name] = goal
        print(f"{name}: exact {goal['exact_time_s'] * 1e3:.1f} ms, goal {goal}", file=sys.stderr)
    return rows, goals


def bench_scene(
    name: str, params: WorldParams, intent: Callable, duration: float
) -> tuple[list[dict], dict]:
    """Every method on one scene: rows, and the goal check."""
    rows: list[dict] = []
    ref_params = _with(params, max_step_s=1e-4)
    ref, _ = run_once(lambda: World(ref_params, intent, track_peak=True), duration)
    exact_res, exact_t = timed(lambda: World(params, intent, track_peak=True), duration)
    to_deg = 180 / math.pi / R

    def row(method: str, setting: float | None, res: dict, t: float) -> dict:
        out = {
            "scene": name,
            "method": method,
            "setting": setting,
            "events": res["events"],
            "time_s": t,
            "cost_ratio": t / exact_t,
            "diverged": res["diverged"],
        }
        if res["diverged"]:
            out.update(
                sample_err_deg=None, peak_err_deg=None, contact_time_err_s=None, energy_added_j=None
            )
            return out
        tc_err = None
        if ref["tc"] is not None:
            tc_err = None if res["tc"] is None else abs(res["tc"] - ref["tc"])
        out.update(
            sample_err_deg=float(np.max(np.abs(res["x"] - ref["x"])) * to_deg),
            peak_err_deg=abs(res["peak"] - ref["peak"]) * to_deg,
            contact_time_err_s=tc_err,
            energy_added_j=float(np.max(res["e"] - ref["e"])),
        )
        return out

    exact_row = row("exact", params.max_step_s, exact_res, exact_t)
    rows.append(exact_row)
    for method in ("euler", "semi_implicit", "implicit", "rk4"):
        for h in FIXED_STEPS:
            res, t = timed(
                lambda m=method, h=h: ComparisonWorld(
                    params, intent, method=m, step_s=h, track_peak=True
                ),
                duration,
            )
            rows.append(row(method, h, res, t))
            print(f"  {name} {method} h={h:g}: {t * 1e3:.1f} ms", file=sys.stderr, flush=True)
    for method in ("radau", "lsoda"):
        for rtol in RTOLS:
            res, t = timed(
                lambda m=method, r=rtol: ComparisonWorld(
                    params, intent, method=m, rtol=r, track_peak=True
                ),
                duration,
            )
            rows.append(row(method, rtol, res, t))
            print(f"  {name} {method} rtol={rtol:g}: {t * 1e3:.1f} ms", file=sys.stderr, flush=True)
            if t > 4.0:
                break  # tighter tolerances only cost more
    radau_ok = [
        r["time_s"]
        for r in rows
        if r["method"] == "radau"
        and r["peak_err_deg"] is not None
        and r["peak_err_deg"] <= GOAL_RADAU_PEAK_DEG
    ]
    radau_t = min(radau_ok, default=None)
    goal = {
        "exact_peak_err_deg": exact_row["peak_err_deg"],
        "exact_time_s": exact_t,
        "radau_time_for_1e-6_s": radau_t,
        "exact_over_radau": None if radau_t is None else exact_t / radau_t,
        "met": exact_row["peak_err_deg"] <= GOAL_EXACT_PEAK_DEG
        and (radau_t is None or exact_t <= radau_t / 20),
    }
    return rows, goal


def _with(params: WorldParams, **changes) -> WorldParams:
    import dataclasses

    return dataclasses.replace(params, **changes)


def real_time_factors() -> dict:
    """Steady-state real-time factor of 1 kHz trials, by effect.

    Each configuration runs in lockstep like ``experiments run`` (peak and
    energy tracking on): 1 s of warm-up, then five 3 s windows; three
    interleaved rounds over all configurations, best window kept (the
    machine is shared: the best window is the least disturbed one).
    """
    base = REPO / "scenes" / "all_effects_1khz.toml"
    configs: dict[str, list[str] | None] = {"all": None, "none": []}
    configs.update({name: [name] for name in EFFECTS})
    best: dict[str, float] = dict.fromkeys(configs, 0.0)
    for _round in range(3):
        for name, only in configs.items():
            scene = load_scene(base, ["scene.duration_s=100"])
            if only is not None:
                scene = _only_effects(scene, only)
            dev = scene.build_device(track_peak=True, track_energy=True)
            for k in range(1, 1001):
                dev.read(k / 1000)
            k0 = 1001
            for _ in range(5):
                t0 = time.perf_counter()
                for k in range(k0, k0 + 3000):
                    dev.read(k / 1000)
                best[name] = max(best[name], 3.0 / (time.perf_counter() - t0))
                k0 += 3000
    return best


def _only_effects(scene, names: list[str]):
    import dataclasses

    return dataclasses.replace(
        scene, effects={k: v for k, v in scene.effects.items() if k in names}
    )


def batch_throughput() -> dict:
    n = 10000
    rng = np.random.default_rng(0)
    k = rng.uniform(50, 8000, n)
    b = rng.uniform(0, 700, n)
    s = rng.uniform(40, 70, n)
    v = deg_to_m(1.0, R) * rng.uniform(50, 974, n)
    x0, x1 = deg_to_m(20, R), deg_to_m(90, R)

    def intent(t: float):
        x = np.minimum(x0 + v * t, x1)
        return x, np.where(x < x1, v, 0.0)

    bw = BatchWalls(k, b, s, intent, delay_samples=1)
    bw.step(50)
    t0 = time.perf_counter()
    bw.step(1000)
    el = time.perf_counter() - t0
    return {"scenes": n, "steps": 1000, "scene_steps_per_s": n * 1000 / el}


def write_outputs(rows: list[dict], goals: dict, rtf: dict, batch: dict, total_s: float) -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    data = {
        "rows": rows,
        "goals": goals,
        "real_time_factor": rtf,
        "batch": batch,
        "total_seconds": total_s,
    }
    (OUT / "sim_work_precision.json").write_text(json.dumps(data, indent=1))
    lines = ["# Simulator work-precision benchmark", ""]
    lines += [
        "| scene | method | step/rtol | sample err (deg) | peak err (deg) | contact-time err (s) "
        "| energy added (J) | time (ms) | cost / exact |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def g(x):
        return "–" if x is None else f"{x:.2g}"

    def err(r, key):
        return "diverged" if r["diverged"] else g(r[key])

    for r in rows:
        lines.append(
            f"| {r['scene']} | {r['method']} | {g(r['setting'])} | {err(r, 'sample_err_deg')} "
            f"| {err(r, 'peak_err_deg')} | {g(r['contact_time_err_s'])} "
            f"| {err(r, 'energy_added_j')} "
            f"| {r['time_s'] * 1e3:.1f} | {r['cost_ratio']:.3g} |"
        )
    lines += ["", "## Goal: exact <= 1e-9 deg peak error in <= 1/20 of Radau's time for 1e-6", ""]
    lines += [
        "| scene | exact peak err (deg) | exact (ms) | Radau for 1e-6 (ms) | ratio | met |",
        "|---|---|---|---|---|---|",
    ]
    for name, gl in goals.items():
        rt = gl["radau_time_for_1e-6_s"]
        lines.append(
            f"| {name} | {g(gl['exact_peak_err_deg'])} | {gl['exact_time_s'] * 1e3:.1f} "
            f"| {'not reached' if rt is None else f'{rt * 1e3:.0f}'} "
            f"| {g(gl['exact_over_radau'])} | {'yes' if gl['met'] else 'NO'} |"
        )
    lines += ["", "## Real-time factor of a 1 kHz trial (steady state), by effect", ""]
    lines += ["| effects | real-time factor |", "|---|---|"]
    for name, val in rtf.items():
        lines.append(f"| {name if name in ('all', 'none') else 'only ' + name} | {val:.0f}x |")
    lines += [
        "",
        "## Vectorised batch (traditional-wall scenes)",
        "",
        f"{batch['scenes']} scenes x {batch['steps']} steps: "
        f"{batch['scene_steps_per_s']:.3g} scene-steps/s",
        "",
        f"Benchmark wall time: {total_s:.0f} s.",
    ]
    (OUT / "sim_work_precision.md").write_text("\n".join(lines) + "\n")
    _plot(rows)


def _plot(rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 3.6), sharey=True)
    markers = {
        "exact": "*",
        "euler": "o",
        "semi_implicit": "s",
        "implicit": "v",
        "rk4": "^",
        "radau": "D",
        "lsoda": "P",
    }
    for ax, name in zip(axes, names, strict=True):
        for method, marker in markers.items():
            pts = [
                (r["cost_ratio"], max(r["peak_err_deg"], 1e-16))
                for r in rows
                if r["scene"] == name and r["method"] == method and not r["diverged"]
            ]
            if pts:
                ax.loglog(
                    *zip(*pts, strict=True),
                    marker=marker,
                    label=method,
                    ms=12 if method == "exact" else 5,
                )
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("cost / exact stepper")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].set_ylabel("peak error (deg)")
    axes[-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT / "sim_work_precision.png", dpi=110)


def main() -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    t0 = time.perf_counter()
    rows, goals = work_precision()
    rtf = real_time_factors()
    print(f"real-time factors: {rtf}", file=sys.stderr)
    batch = batch_throughput()
    print(f"batch: {batch}", file=sys.stderr)
    write_outputs(rows, goals, rtf, batch, time.perf_counter() - t0)
    print((OUT / "sim_work_precision.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
