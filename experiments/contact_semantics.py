"""Contact semantics measured: penetration, oscillation and force tracking per surface class.

Rules of this module: every number comes from an in-process lockstep run
(:func:`lockstep.run_simulated`: simulated device, the real haptic
core and controllers, vr_pc's contact model and the byte codec). It uses only
APIs that existed before the contact-semantics change (issue 10), so the same
code measured the code base before it (``before``) and after it (``after``);
both sets are kept in ``experiments/data/`` (``contact_semantics_*.json``:
the factorial grid below; ``contact_bound_*.json``: DECAFF-B's bound,
:func:`bound_point`; ``accuracy_rigid_*.json``: the accuracy sweep's own
rigid scenes, :func:`measure_accuracy_rigid`) and the tables are in the
docs/contact_semantics.md. Run: ``python -m experiments.contact_semantics
[bound|matched|rigid] OUT.json``
(``matched`` reads ``contact_bound_after.json``).

The grid: controllers DECAFF-A, DECAFF-B, traditional x the source's
factorial cells (K 7142 or 71.42 N/m; B "hi" 650 / "lo" 6.5 N·s/m at
S <= 11 Hz, 246 / 2.46 above, the source's pairing) x S = 11, 29, 100 Hz.
The operator is ``press_and_hold`` (start 20 deg, peak 150 deg/s) pressing
``PRESS_DEG`` = 20 deg past the surface at 60 deg with the nominal hand, held
for 2 s, so the press never caps the penetration.

Measured on the world's *true* finger:

* ``penetration_deg``: mean of ``true beta - surface`` over the last 0.5 s;
  ``equilibrium_deg``: the physical equilibrium the finger should reach,
  ``k_eff / (k_eff + K) * PRESS_DEG`` with ``k_eff`` the hand and the finger
  pad in series (the display's F = K x balances the hand through the pad);
* ``peak_penetration_deg``: ``max(true beta) - surface``;
* ``osc_reports_deg``: max - min of the last 10 betas sent (the source's measure);
* ``force_error_n`` (soft surfaces): RMS over the cycles in contact of the
  force the device applies to the finger minus what the contact model
  prescribes for the true penetration and velocity, ``clip(K x + B x', 0,
  F_max)``; ``force_error_pct`` is the same in % of F_max;
* ``force_fraction``: fraction of cycles in PWM force mode.

DECAFF-B's bound (:func:`bound_point`) is measured on two approaches — from
rest (the finger still accelerating across the last exchanges at high speed
and low S) and *cruise* (:func:`cruise_surface_deg`: at constant speed for
two steps and the drum's braking gap before the surface, the bound's
premise) — for DECAFF-B as shipped, with the zone's braking term, without
the drum braking (as before), traditional, and a drum held at the surface
from the start (:func:`surface_oracle`, the hardware's own limit);
:func:`measure_matched` runs DECAFF-B at the speed traditional's finger
really arrives at. :func:`contact_loop_spectral_radius` is the oracle of
the sampled soft-surface force loop (above 1: the surface swings).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from shared.spec import DEVICE

SURFACE_DEG = 60.0
PRESS_DEG = 20.0
HOLD_S = 2.0
CONTROLLERS = ("decaff-a", "decaff-b", "traditional")
EXCHANGE_HZ = (11.0, 29.0, 100.0)
K_LEVELS = {"Khi": 7142.0, "Klo": 71.42}
F_MAX_N = DEVICE.f_max_n
RADIUS_M = DEVICE.fingertip_radius_m


def damping_levels(exchange_hz: float) -> dict[str, float]:
    """The source's B levels for an exchange rate, N·s/m."""
    return {"Bhi": 650.0, "Blo": 6.5} if exchange_hz <= 11.0 else {"Bhi": 246.0, "Blo": 2.46}


def equilibrium_deg(k_surface: float, press_deg: float = PRESS_DEG) -> float:
    """Static penetration of a surface of stiffness ``k_surface`` (N/m) under a press, deg."""
    from simulation.params import FingerParams

    f = FingerParams()
    k_eff = 1.0 / (1.0 / f.hand_stiffness_n_per_m + 1.0 / f.pad_stiffness_n_per_m)
    return k_eff / (k_eff + k_surface) * press_deg


def point(controller: str, cell_k: str, cell_b: str, exchange_hz: float) -> dict:
    """One run of the grid."""
    from lockstep import run_simulated
    from vr_pc.contact_model import Surface

    k = K_LEVELS[cell_k]
    b = damping_levels(exchange_hz)[cell_b]
    surface = Surface(SURFACE_DEG, k, b)
    op = {
        "start_deg": 20.0,
        "surface_deg": SURFACE_DEG,
        "depth_deg": PRESS_DEG,
        "peak_speed_deg_s": 150.0,
        "hold_s": HOLD_S,
    }

    def probe(d):
        return {"true_deg": d.world.finger_deg, "force_n": d.world.finger_force_n()}

    seconds = 1.875 * (SURFACE_DEG + PRESS_DEG - 20.0) / 150.0 + HOLD_S
    res = run_simulated(
        controller,
        surface,
        "hold",
        seconds=seconds,
        exchange_hz=exchange_hz,
        operator_params=op,
        world_options={"slew_limit_m_per_s": 1.5},
        probe=probe,
    )
    true = np.asarray(res.probes["true_deg"])
    felt = np.asarray(res.probes["force_n"])
    t = res.t_s
    pen = np.maximum(true - SURFACE_DEG, 0.0)
    x = RADIUS_M * np.radians(pen)
    v = np.gradient(RADIUS_M * np.radians(true), t)
    model = np.where(pen > 0, np.clip(k * x + b * v, 0.0, F_MAX_N), 0.0)
    inside = pen > 0
    err = float(np.sqrt(np.mean((felt[inside] - model[inside]) ** 2))) if inside.any() else 0.0
    last = t >= t[-1] - 0.5
    return {
        "controller": controller,
        "cell": f"{cell_k}_{cell_b}",
        "K": k,
        "B": b,
        "exchange_hz": exchange_hz,
        "penetration_deg": float(np.mean(true[last]) - SURFACE_DEG),
        "equilibrium_deg": equilibrium_deg(k),
        "peak_penetration_deg": float(max(0.0, true.max() - SURFACE_DEG)),
        "osc_reports_deg": res.oscillation_last_reports_deg(10),
        "force_error_n": err,
        "force_error_pct": 100.0 * err / F_MAX_N,
        "force_fraction": res.mode_fraction("force"),
        "hold_fraction": res.mode_fraction("hold"),
    }


def grid() -> list[tuple[str, str, str, float]]:
    return [
        (c, kk, bb, hz)
        for c in CONTROLLERS
        for kk in K_LEVELS
        for bb in ("Bhi", "Blo")
        for hz in EXCHANGE_HZ
    ]


def measure() -> list[dict]:
    return [point(*g) for g in grid()]


def table(rows: list[dict], before: list[dict] | None = None) -> str:
    """A markdown table (with the before figures beside, when given)."""
    key = lambda r: (r["controller"], r["cell"], r["exchange_hz"])  # noqa: E731
    old = {key(r): r for r in before or []}
    head = (
        "| controller | cell | S Hz | pen. deg (equil.) | osc. last 10 deg "
        "| F err N (% F_max) | force cycles |"
    )
    lines = [head, "|" + "---|" * 7]
    for r in rows:
        o = old.get(key(r))

        def both(fmt: str, name: str, o=o, r=r) -> str:
            now = format(r[name], fmt)
            return f"{format(o[name], fmt)} -> {now}" if o else now

        soft = r["K"] < 1000
        ferr = f"{both('.2f', 'force_error_n')} ({both('.1f', 'force_error_pct')})" if soft else "-"
        lines.append(
            f"| {r['controller']} | {r['cell']} | {r['exchange_hz']:g} | "
            f"{both('.2f', 'penetration_deg')} ({r['equilibrium_deg']:.2f}) | "
            f"{both('.1f', 'osc_reports_deg')} | {ferr} | {both('.0%', 'force_fraction')} |"
        )
    return "\n".join(lines)


BOUND_SURFACE_DEG = 120.0
BOUND_SPEEDS = (100.0, 500.0, 800.0, 1000.0, 1500.0, 2000.0)
BOUND_HZ = (11.0, 17.0, 29.0, 100.0)
#: The bound grid's controllers: DECAFF-B as shipped (speed zone with the drum's
#: braking term, T announced in the handshake), the plain speed zone (no braking
#: term: the default before the period announcement), as it was before the
#: braking-aware servo reference, traditional, and the drum pre-placed at the
#: surface (what the hardware allows with perfect knowledge).
BOUND_CONTROLLERS = ("decaff-b", "decaff-b-plain", "decaff-b-unshaped", "traditional", "oracle")
#: The cruise approach starts here and must end by here (the finger's range is 0..180).
CRUISE_START_DEG, CRUISE_LAST_DEG = 5.0, 175.0
#: Time the nominal hand (11 Hz, zeta 0.7) takes to bring the finger up to speed, s.
CRUISE_RAMP_S = 0.04


def surface_oracle(surface_deg: float):
    """Not a controller anyone could build: the drum held at the surface from the start.

    What the hardware (a 0.05 kg drum on a 10 N servo, the finger's own
    momentum) allows with perfect knowledge of the surface.
    """
    from haptic_pc.controllers import Controller, ControlMode, ControlOutput

    class _Oracle(Controller):
        name = "oracle"
        coding = "decaff-b"
        needs_coding = None

        def reset(self) -> None:
            pass

        def on_command(self, msg, ctx) -> None:
            pass

        def output(self, finger):
            return ControlOutput(ControlMode.HOLD, surface_deg)

        @property
        def outside_surfaces(self) -> bool:
            return True

    return _Oracle()


def bound_controller(name: str, surface_deg: float):
    """A controller of :data:`BOUND_CONTROLLERS`."""
    from haptic_pc.controllers import DecaffB

    if name == "decaff-b":
        return DecaffB()
    if name == "decaff-b-plain":
        return DecaffB(zone_braking=False)
    if name == "decaff-b-unshaped":
        return DecaffB(drum_brake_deg_s2=0.0, zone_braking=False)
    if name == "oracle":
        return surface_oracle(surface_deg)
    return name


def cruise_surface_deg(speed: float, exchange_hz: float) -> float:
    """Where a surface must be for the finger to reach it at constant speed, deg.

    The premise of the constant-speed bound: the finger is up to speed
    (``CRUISE_RAMP_S``), crosses two exchange steps at that speed (the zone
    learns the speed from two betas) and the drum's braking gap ``v**2 / a``,
    plus 5 deg, after starting at ``CRUISE_START_DEG``. Beyond
    ``CRUISE_LAST_DEG`` the finger's range cannot hold such an approach.
    """
    from haptic_pc.controllers import DRUM_BRAKE_DEG_S2

    period = round(1000.0 / exchange_hz) / 1000.0
    return (
        CRUISE_START_DEG + speed * CRUISE_RAMP_S + 2.0 * speed * period
        + speed * speed / DRUM_BRAKE_DEG_S2 + 5.0
    )  # fmt: skip


def bound_point(controller, speed: float, exchange_hz: float, approach: str = "rest") -> dict:
    """DECAFF-B's bound: a constant-speed intent onto a rigid surface.

    ``approach="rest"``: from rest at 10 deg to a surface at 120 deg (at high
    speed and low S the finger is still accelerating across the last
    exchanges); ``"cruise"``: from 5 deg to :func:`cruise_surface_deg` (the
    bound's premise; ``None`` returned where the range cannot hold it). The
    intent runs on to 180 deg, so the press never caps the error.
    ``error_deg`` is the first stop minus the surface (true finger);
    ``step_deg`` is beta' T with beta' the finger's largest speed in the
    exchange period before it reached the surface; ``controller`` is a name
    of :data:`BOUND_CONTROLLERS` or a controller.
    """
    from haptic_pc.simulated import make_operator
    from lockstep import run_simulated
    from simulation.operator import Subject
    from vr_pc.contact_model import Surface

    if approach == "rest":
        start, s = 10.0, BOUND_SURFACE_DEG
    elif approach == "cruise":
        start, s = CRUISE_START_DEG, cruise_surface_deg(speed, exchange_hz)
        if s > CRUISE_LAST_DEG:
            return None
    else:
        raise ValueError(f"approach must be 'rest' or 'cruise', got {approach!r}")
    name = controller if isinstance(controller, str) else controller.name
    ctl = bound_controller(controller, s) if isinstance(controller, str) else controller
    op = make_operator("slow", start_deg=start, target_deg=180.0, speed_deg_s=speed)
    op = op.with_subject(Subject(reaction_s=0.3))
    b = damping_levels(exchange_hz)["Bhi"]
    res = run_simulated(
        ctl, Surface(s, 7142.0, b), op, seconds=(180.0 - start) / speed + 0.9,
        exchange_hz=exchange_hz,
    )  # fmt: skip
    true = np.asarray(res.probes["true_deg"])
    i0 = int(np.flatnonzero(true >= start + 2.0)[0])
    falls = np.flatnonzero(np.diff(true[i0:]) <= 0)
    j = i0 + int(falls[0]) if len(falls) else len(true) - 1
    i = int(np.flatnonzero(true >= min(s, true[j]) - 1e-9)[0])
    period = round(1000.0 / exchange_hz) / 1000.0
    v = np.gradient(true, res.t_s)
    step = float(v[max(0, i - round(period * 1000)) : i + 1].max()) * period
    return {
        "controller": name,
        "approach": approach,
        "entry_half_width_deg": entry_half_width_deg(res, ctl, period),
        "speed_deg_s": speed,
        "exchange_hz": exchange_hz,
        "surface_deg": s,
        "error_deg": float(true[j]) - s,
        "step_deg": step,
        "arrival_deg_s": step / period,
        "bound_deg": max(step / 2, 1.0) + 1.0,
    }


def measure_matched(bound_rows: list[dict]) -> list[dict]:
    """DECAFF-B at the speed traditional's finger actually arrives at (rest approach, same S).

    Traditional's drum, a force-limited servo following 0.5 deg ahead, lags
    its reference by b/k * v and brakes the finger in free motion: it reaches
    the surface at 250-320 deg/s whatever the intent. Comparing contact
    errors at the same *intent* compares different finger speeds; this runs
    DECAFF-B with the intent speed equal to traditional's arrival speed.
    """
    rows = []
    for r in bound_rows:
        if r["controller"] != "traditional" or r.get("approach", "rest") != "rest":
            continue
        if r["speed_deg_s"] < 500.0:
            continue  # below, traditional's finger is not braked: same speed already
        v = float(round(r["arrival_deg_s"]))
        b = bound_point("decaff-b", v, r["exchange_hz"])
        rows.append(
            {
                "intent_deg_s": r["speed_deg_s"],
                "exchange_hz": r["exchange_hz"],
                "arrival_deg_s": v,
                "traditional_error_deg": r["error_deg"],
                "decaff_b_error_deg": b["error_deg"],
                "decaff_b_bound_deg": b["bound_deg"],
            }
        )
    return rows


def matched_table(rows: list[dict]) -> str:
    lines = [
        "| intent deg/s | S Hz | traditional arrives at deg/s | traditional error deg "
        "| DECAFF-B at that speed, error deg (bound) |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['intent_deg_s']:g} | {r['exchange_hz']:g} | {r['arrival_deg_s']:.0f} | "
            f"{r['traditional_error_deg']:+.1f} | {r['decaff_b_error_deg']:+.1f} "
            f"({r['decaff_b_bound_deg']:.1f}) |"
        )
    return "\n".join(lines)


def entry_half_width_deg(res, ctl, period_s: float) -> float | None:
    """Half the width of the interval a DECAFF-B zone entry leaves for the surface, deg.

    What the one-bit code can say: the surface is past the zone's edge one
    exchange earlier and within it now (:func:`protocol.zone_entry_latch_deg`
    latches the middle). At constant speed it is about ``beta' T / 2``; for a
    finger still accelerating across the entry the zone grows between the two
    exchanges and the interval with it. None for a law without zone codes.
    """
    import protocol

    if not hasattr(ctl, "zone_brake_deg") or getattr(ctl, "zone_rule", "") != "speed":
        return None
    entry = np.flatnonzero(res.command_byte == int(protocol.StatusCode.ZONE_OCCUPIED))
    if not len(entry):
        return None
    sent = np.flatnonzero((res.report_byte >= 0) & (np.arange(len(res)) < entry[0]))
    betas = tuple(float(b) for b in res.report_byte[sent[-3:]])
    alpha, brake = ctl.alpha_star_deg, ctl.zone_brake_deg(period_s)
    hi = betas[-1] + protocol.zone_depth_deg(alpha, betas, "speed", brake_deg=brake)
    lo = betas[-1] + 1.0
    if len(betas) >= 2:
        prev = betas[:-1]
        lo = max(lo, prev[-1] + protocol.zone_depth_deg(alpha, prev, "speed", brake_deg=brake))
    return (hi - min(lo, hi)) / 2.0


def measure_bound() -> list[dict]:
    rows = []
    for approach in ("rest", "cruise"):
        for c in BOUND_CONTROLLERS:
            for v in BOUND_SPEEDS:
                for hz in BOUND_HZ:
                    r = bound_point(c, v, hz, approach)
                    if r is not None:
                        rows.append(r)
    return rows


def contact_loop_spectral_radius(k: float, b: float, exchange_hz: float) -> float:
    """Spectral radius of the sampled force loop on a soft surface (1 or more: it oscillates).

    An oracle independent of the simulator: the world's finger (bone on the
    hand's spring-damper to a fixed intent, the pad between bone and thimble)
    with the drum riding on the thimble under PWM (``simulation.params``
    values), the display's ``F = K x + B (x_k - x_{k-1}) / T`` held over each
    exchange period, exact discretisation (matrix exponential). No wire
    rounding, no saturation, no delay: if this is above 1 the oscillation is
    the sampled loop's own, not the velocity estimate's or the integrator's.
    """
    import scipy.linalg

    from simulation.params import DrumParams, FingerParams

    f, d = FingerParams(), DrumParams()
    mb, mt = f.bone_mass_kg, f.thimble_mass_kg + d.mass_kg
    kh, bh = f.hand_stiffness_n_per_m, f.hand_damping_n_s_per_m
    kp, bp = f.pad_stiffness_n_per_m, f.pad_damping_n_s_per_m
    bt = f.thimble_damping_n_s_per_m + d.friction_damping_n_s_per_m
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-(kh + kp) / mb, -(bh + bp) / mb, kp / mb, bp / mb],
            [0.0, 0.0, 0.0, 1.0],
            [kp / mt, bp / mt, -kp / mt, -(bp + bt) / mt],
        ]
    )
    period = round(1000.0 / exchange_hz) / 1000.0
    aug = np.zeros((5, 5))
    aug[:4, :4] = a
    aug[3, 4] = -1.0 / mt  # the wall force pushes the thimble out
    e = scipy.linalg.expm(aug * period)
    law = np.zeros(5)
    law[2], law[4] = k + b / period, -b / period
    m = np.zeros((5, 5))
    m[:4, :4] = e[:4, :4]
    m[:4, :] += np.outer(e[:4, 4], law)
    m[4, 2] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def measure_accuracy_rigid() -> list[dict]:
    """The accuracy sweep's own rigid-surface scenes (:mod:`experiments.accuracy`) at S = 11,
    29, 100 Hz, 9600 baud, both speeds, meaned over its three surfaces."""
    from experiments import accuracy as acc
    from haptic_pc.simulated import simulated_calibration

    cal = simulated_calibration().to_dict()
    rows = []
    for ctl in CONTROLLERS:
        for hz in EXCHANGE_HZ:
            for speed in acc.SPEEDS_DEG_S:
                vals = []
                for surf in acc.SURFACES_DEG:
                    delay = acc.reply_delay_s(9600)
                    scene = acc.accuracy_scene(ctl, hz, delay, speed, surf, "byte")
                    scene["calibration"] = cal
                    vals.append(acc.accuracy_point(scene))
                n = len(vals)
                rows.append(
                    {
                        "controller": ctl,
                        "exchange_hz": hz,
                        "speed_deg_s": speed,
                        "contact_error_abs_deg": sum(abs(v["contact_error_deg"]) for v in vals) / n,
                        "peak_penetration_deg": sum(v["peak_penetration_deg"] for v in vals) / n,
                        "oscillation_deg": sum(v["oscillation_deg"] for v in vals) / n,
                        "osc_reports_deg": sum(v["osc_reports_deg"] for v in vals) / n,
                    }
                )
    return rows


def code_limit_deg(row: dict, oracle: dict) -> float:
    """The bound DECAFF-B achieves: what its one-bit code can say, plus the hardware's own limit.

    Half the interval the zone entry leaves for the surface (``entry_half_width_deg``;
    ``beta' T / 2`` at constant speed, wider for a finger still accelerating across the
    entry), the betas' last whole degree, and the overshoot of a drum already held at the
    surface (``oracle``: the finger's momentum into the drum; 1.4 deg at 2000 deg/s).
    """
    return row["entry_half_width_deg"] + 1.0 + max(0.0, oracle["error_deg"])


def bound_table(after: list[dict], before: list[dict], approach: str = "rest") -> str:
    """DECAFF-B's contact error against its bound, one approach, with the other laws beside.

    ``before`` is the source's fixed zone (commit f86380c, rest approach only).
    """
    key = lambda r: (r["controller"], r.get("approach", "rest"), r["speed_deg_s"], r["exchange_hz"])  # noqa: E731
    old = {key(r): r for r in before}
    new = {key(r): r for r in after}
    lines = [
        "| beta' deg/s | S Hz | beta'T deg | bound deg | entry half-width deg | code's limit deg "
        "| fixed zone | DECAFF-B unshaped | plain speed zone | **DECAFF-B** | drum at surface "
        "| traditional (arrives at deg/s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for v in BOUND_SPEEDS:
        for hz in BOUND_HZ:
            b = new.get(("decaff-b", approach, v, hz))
            if b is None:
                continue

            def err(name: str, v=v, hz=hz, b=b) -> str:
                r = new.get((name, approach, v, hz))
                if r is None:
                    return "-"
                mark = "" if abs(r["error_deg"]) <= b["bound_deg"] else " (over)"
                return f"{r['error_deg']:+.1f}{mark}"

            ob = old.get(("decaff-b", "rest", v, hz)) if approach == "rest" else None
            t = new[("traditional", approach, v, hz)]
            oracle = new[("oracle", approach, v, hz)]
            hw = b.get("entry_half_width_deg")
            limit = "-" if hw is None else format(code_limit_deg(b, oracle), ".1f")
            lines.append(
                f"| {v:g} | {hz:g} | {b['step_deg']:.1f} | {b['bound_deg']:.1f} | "
                f"{'-' if hw is None else format(hw, '.1f')} | {limit} | "
                f"{'-' if ob is None else format(ob['error_deg'], '+.1f')} | "
                f"{err('decaff-b-unshaped')} | {err('decaff-b-plain')} | **{err('decaff-b')}** | "
                f"{oracle['error_deg']:+.1f} | "
                f"{t['error_deg']:+.1f} ({t['arrival_deg_s']:.0f}) |"
            )
    return "\n".join(lines)


def rigid_table(after: list[dict], before: list[dict]) -> str:
    """The accuracy sweep's rigid scenes, before -> after."""
    key = lambda r: (r["controller"], r["exchange_hz"], r["speed_deg_s"])  # noqa: E731
    old = {key(r): r for r in before}
    lines = [
        "| controller | S Hz | peak deg/s | contact error deg | peak pen. deg | osc. last 0.5 s "
        "| osc. last 10 reports |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in after:
        o = old[key(r)]
        cells = [
            f"{o[k]:.2f} -> {r[k]:.2f}"
            for k in (
                "contact_error_abs_deg",
                "peak_penetration_deg",
                "oscillation_deg",
                "osc_reports_deg",
            )
        ]
        lines.append(
            f"| {r['controller']} | {r['exchange_hz']:g} | {r['speed_deg_s']:g} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines)


def markdown(data_dir: Path) -> str:
    """The three tables of docs/contact_semantics.md from the JSON files in ``data_dir``."""

    def load(name: str) -> list[dict]:
        return json.loads((data_dir / name).read_text())

    return "\n\n".join(
        (
            table(load("contact_semantics_after.json"), load("contact_semantics_before.json")),
            bound_table(load("contact_bound_after.json"), load("contact_bound_before.json")),
            bound_table(
                load("contact_bound_after.json"), load("contact_bound_before.json"), "cruise"
            ),
            matched_table(load("contact_bound_matched.json")),
            rigid_table(load("accuracy_rigid_after.json"), load("accuracy_rigid_before.json")),
        )
    )


def main(argv: list[str]) -> int:
    if argv and argv[0] == "tables":
        print(markdown(Path(argv[1]) if len(argv) > 1 else Path(__file__).parent / "data"))
        return 0
    if argv and argv[0] == "rigid":
        Path(argv[1]).write_text(json.dumps(measure_accuracy_rigid(), indent=1) + "\n")
        return 0
    if argv and argv[0] == "matched":
        data = Path(__file__).parent / "data"
        bound = json.loads((data / "contact_bound_after.json").read_text())
        Path(argv[1]).write_text(json.dumps(measure_matched(bound), indent=1) + "\n")
        return 0
    if argv and argv[0] == "bound":
        rows = measure_bound()
        Path(argv[1]).write_text(json.dumps(rows, indent=1) + "\n")
        return 0
    out = Path(argv[0]) if argv else None
    rows = measure()
    text = json.dumps(rows, indent=1)
    if out is not None:
        out.write_text(text + "\n")
    else:
        print(text)
    return 0 if all(math.isfinite(r["penetration_deg"]) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
