"""A multi-DOF closed loop in simulated time: the display's per-joint
pre-contact over a delayed exchange, the per-joint laws at the control rate,
a mechanism from :mod:`simulation.mechanisms.plants`, and the tip measured.

Rules of this module: no sleeping, no port; one cycle per ``1 /
control_rate_hz``. Exchange ``k`` happens at the first control cycle at or
after ``k / exchange_rate_hz``: the device's joint coordinates are sampled
then, the display answers from them (:mod:`kinematics.joint_precontact`),
and the reply is applied from the first control cycle at or after
``wire_delay_s`` later (the lockstep runner's convention: 2 bytes at 9600
baud, 2.08 ms, by default). Between replies the device holds the last one.

Per controller, per joint (:class:`haptic_pc.mechanism.MechanismController`,
the live device's implementation too; the laws are :mod:`haptic_pc.bilateral`):

* ``decaff-a``: the reply's distances are paired with the coordinates they
  were computed from, so the device turns them into surface positions
  (``x_sent + alpha``) and gives the law the distance from where the link is
  now (the finger's ``use_sent_beta``);
* ``decaff-b``: the zone flags as sent; the latch is placed by the law
  (``alpha_star - |x'| T / 2`` ahead), with each joint's ``alpha_star`` the
  device's own: the joint motion ``J^+ (zone_m u)`` that carries the tip the
  zone's depth along its direction of motion ``u`` (the haptic side knows
  its mechanism; one fixed joint angle per joint does not match a Cartesian
  zone on the RRR arm, where it stopped the tip 2.4-3.4 mm short);
* either, ``force_pct`` 100 while the reply says the tip is inside a shape
  (rigid surfaces), and with ``brake`` the law's brake command closes the
  brake;
* ``traditional``: the stops parked around the link, the law's link force
  updated at each reply (its rate differenced over the exchange period) and
  held.

Measured at the tip, every control cycle (m, reported in mm):
``contact_error_mm`` the tip's signed distance from the surface when the
device first resists it (a stop touches, or the first non-zero motor force;
< 0 inside, null if never), ``max_penetration_mm`` the deepest sample inside
any shape, ``oscillation_mm`` max - min of the signed distance over the
run's last ``settle_window_s`` and ``rest_error_mm`` its mean (where the tip
rests: < 0 inside, > 0 held short); ``peak_force_n`` the hand's largest force on
the tip (the press the device resisted).

:func:`run_multidof` runs a scene (:mod:`simulation.mechanisms.scene`) and adds
the finger scenes' keys (``scene``, ``effects`` (none here),
``peak_penetration_deg``, ``contact_error_deg``, ``oscillation_deg``: the tip
figures as angles on the revolute joint's lever, null for the other
mechanisms), plus ``mechanism`` and ``tip_start_mm``.
"""

from __future__ import annotations

import collections
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from haptic_pc.mechanism import (
    JointInputs,
    MechanismController,
    control_config,
)
from kinematics.joint_precontact import analog_precontact, traditional_depths, zone_flags
from kinematics.mechanisms import MechanismGeometry
from kinematics.zones import Shape
from simulation.mechanisms.bilateral import LEVER_M
from simulation.mechanisms.device import apply_command
from simulation.mechanisms.scene import (
    CONTROLLERS,
    DEFAULT_WIRE_DELAY_S,
    LoopConfig,
    MultidofScene,
)

__all__ = ["CONTROLLERS", "DEFAULT_WIRE_DELAY_S", "LoopConfig", "run_loop", "run_multidof"]


def _display(
    cfg: LoopConfig, geom: MechanismGeometry, shapes: Sequence[Shape], q: tuple[float, ...]
) -> JointInputs:
    """The lockstep display's answer to positions ``q``, in floats."""
    n = geom.n_joints
    tip = geom.tip(q)
    inside = min(s.signed_distance_m(tip) for s in shapes) <= 0.0
    up = down = (math.inf,) * n
    zu = zl = (False,) * n
    du = dl = (-1.0,) * n
    if cfg.controller == "decaff-a":
        d = analog_precontact(geom, shapes, q)
        up, down = d.upper, d.lower
    elif cfg.controller == "decaff-b":
        zu, zl = zone_flags(geom, shapes, q, cfg.zone_m, kind=cfg.zone_kind)
    else:
        du, dl, _ = traditional_depths(geom, shapes, q)
    pct = (100.0 if inside else 0.0,) * n
    return JointInputs(q, up, down, zu, zl, pct, du, dl)


def run_loop(
    plant: Any,
    geom: MechanismGeometry,
    shapes: Sequence[Shape],
    cfg: LoopConfig,
    *,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """Run ``plant`` (a :mod:`simulation.mechanisms.plants` plant) closed by
    ``cfg``'s controller against ``shapes``; the report (module docstring)."""
    t0 = time.perf_counter()
    n = plant.n_joints
    control = control_config(cfg)
    ctl = MechanismController(control, plant.faces, geom)
    dt = 1.0 / cfg.control_rate_hz
    cycles = int(math.floor(cfg.duration_s * cfg.control_rate_hz + 1e-9))
    pending: collections.deque[tuple[float, JointInputs]] = collections.deque()
    reply: JointInputs | None = None
    next_exchange = 0.0
    exchanges = 0
    first_resist: float | None = None
    contacts_before = plant.stop_contacts()
    max_pen = 0.0
    peak_force = 0.0
    trace: list[tuple[float, float]] = []
    hand_k = _hand_stiffness(plant)
    force: tuple[float, ...] = (0.0,) * n
    braked_cycles = 0
    q_prev = plant.q()
    for k in range(cycles):
        t = k * dt
        q = plant.q()
        if t + 1e-12 >= next_exchange:
            pending.append((t + cfg.wire_delay_s, _display(cfg, geom, shapes, q)))
            exchanges += 1
            next_exchange += 1.0 / cfg.exchange_rate_hz
        fresh = False
        while pending and pending[0][0] <= t + 1e-12:
            reply = pending.popleft()[1]
            fresh = True
        carriers = plant.carriers() if cfg.controller != "traditional" else q
        cmd = ctl.step(q, carriers, q_prev, reply, fresh, dt)
        apply_command(plant, cmd.targets, cmd.brakes, cmd.link_forces, cmd.park)
        force = cmd.link_forces
        braked_cycles += any(cmd.brakes)
        q_prev = q
        plant.advance(t + dt)
        tip = geom.tip(plant.q())
        sd = min(s.signed_distance_m(tip) for s in shapes)
        max_pen = max(max_pen, -sd)
        if first_resist is None and (
            plant.stop_contacts() > contacts_before or any(f != 0.0 for f in force)
        ):
            first_resist = sd
        p_h, _ = plant_path(plant)(t + dt)
        peak_force = max(peak_force, hand_k * math.dist(p_h, tip))
        trace.append((t + dt, sd))
        if progress is not None and k % 500 == 0:
            progress((k + 1) / cycles)
    wall_s = time.perf_counter() - t0
    settle = [sd for tt, sd in trace if tt >= cycles * dt - cfg.settle_window_s] or [0.0]
    injected, exchanged = plant.energy
    return {
        "controller": cfg.controller,
        "brake": cfg.brake,
        "exchange_rate_hz": cfg.exchange_rate_hz,
        "contact_error_mm": None if first_resist is None else 1e3 * first_resist,
        "max_penetration_mm": 1e3 * max(0.0, max_pen),
        "oscillation_mm": 1e3 * (max(settle) - min(settle)),
        "rest_error_mm": 1e3 * sum(settle) / len(settle),
        "peak_force_n": peak_force,
        "finite": plant.finite() and all(math.isfinite(sd) for _, sd in trace),
        "sim_seconds": plant.t_s,
        "wall_seconds": wall_s,
        "real_time_factor": plant.t_s / wall_s if wall_s > 0 else math.inf,
        "events": plant.n_events,
        "segments": cycles,
        "sticks": plant.sticks,
        "exchanges": exchanges,
        "braked_cycles": braked_cycles,
        "brake_slips": plant.brake_slips,
        "overloads": plant.overloads,
        "energy_injected_j": injected,
        "energy_exchanged_j": exchanged,
        "energy_injected_fraction": injected / exchanged if exchanged > 0.0 else 0.0,
    }


def plant_path(plant: Any) -> Callable[[float], tuple[tuple[float, ...], tuple[float, ...]]]:
    return plant.path


def _hand_stiffness(plant: Any) -> float:
    """The hand's stiffness at the tip (N/m)."""
    if hasattr(plant, "joints"):
        p = plant.joints[0].params
        lever = getattr(plant, "lever_m", None)
        return p.hand_stiffness / (lever * lever) if lever else p.hand_stiffness
    return plant.params.hand_stiffness_n_per_m


def run_multidof(scene: MultidofScene, progress=None) -> dict[str, Any]:
    """Run ``scene`` closed loop; the report (module docstring)."""
    plant = scene.build_plant()
    report = run_loop(plant, scene.geometry, scene.shapes, scene.loop, progress=progress)
    lever = LEVER_M if scene.mechanism == "revolute" else None

    def deg(mm: float | None) -> float | None:
        return None if (lever is None or mm is None) else math.degrees(1e-3 * mm / lever)

    out = {
        "scene": scene.name,
        "mechanism": scene.mechanism,
        "effects": [],
        "tip_start_mm": [1e3 * v for v in scene.tip_start()],
        "peak_penetration_deg": deg(report["max_penetration_mm"]),
        "contact_error_deg": deg(report["contact_error_mm"]),
        "oscillation_deg": deg(report["oscillation_mm"]),
    }
    out.update(report)
    return {k: (float(v) if hasattr(v, "dtype") else v) for k, v in out.items()}
