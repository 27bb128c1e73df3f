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

Per controller, per joint (:mod:`haptic_pc.bilateral`):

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
"""

from __future__ import annotations

import collections
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from haptic_pc.bilateral import (
    BilateralConfig,
    BilateralDecaffA,
    BilateralDecaffB,
    TraditionalConfig,
    TraditionalJoint,
)
from kinematics.joint_precontact import analog_precontact, traditional_depths, zone_flags
from kinematics.mechanisms import MechanismGeometry
from kinematics.zones import Shape

__all__ = ["CONTROLLERS", "LoopConfig", "run_loop"]

CONTROLLERS = ("decaff-a", "decaff-b", "traditional")
#: the lockstep runner's default round trip: 2 bytes at 9600 baud.
DEFAULT_WIRE_DELAY_S = 2 * 10 / 9600


@dataclass(frozen=True, slots=True)
class LoopConfig:
    """One closed loop's controller and timing (joint units where per joint)."""

    controller: str
    exchange_rate_hz: float
    duration_s: float
    #: per-joint laws' geometry: alpha_star, alpha_max, trailing margin and
    #: brake epsilon in joint units (one value for every joint).
    alpha_star: float
    alpha_max: float
    trailing_margin: float
    brake_epsilon: float
    #: DECAFF-B's zone at the tip (m) and its shape for the RRR arm.
    zone_m: float
    zone_kind: str = "cube"
    brake: bool = False
    #: traditional: the display's surface spring and damper (N/m, N s/m)
    #: and the joint motor's limit (N or N m).
    wall_stiffness_n_per_m: float = 2000.0
    wall_damping_n_s_per_m: float = 5.0
    motor_force_max: float = 10.0
    control_rate_hz: float = 1000.0
    wire_delay_s: float = DEFAULT_WIRE_DELAY_S
    settle_window_s: float = 0.25

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}")
        for name in ("exchange_rate_hz", "duration_s", "control_rate_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        if self.exchange_rate_hz > self.control_rate_hz:
            raise ValueError("exchange_rate_hz cannot exceed control_rate_hz")
        if not (math.isfinite(self.wire_delay_s) and self.wire_delay_s >= 0.0):
            raise ValueError(f"wire_delay_s must be >= 0, got {self.wire_delay_s!r}")


@dataclass(frozen=True, slots=True)
class _Reply:
    q_sent: tuple[float, ...]
    upper: tuple[float, ...]
    lower: tuple[float, ...]
    zone_upper: tuple[bool, ...]
    zone_lower: tuple[bool, ...]
    inside: bool
    depth_upper: tuple[float, ...]
    depth_lower: tuple[float, ...]


def _display(
    cfg: LoopConfig, geom: MechanismGeometry, shapes: Sequence[Shape], q: tuple[float, ...]
) -> _Reply:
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
    return _Reply(q, up, down, zu, zl, inside, du, dl)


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
    laws: list[Any] = []
    if cfg.controller == "traditional":
        trad = TraditionalConfig(
            cfg.wall_stiffness_n_per_m, cfg.wall_damping_n_s_per_m, cfg.motor_force_max
        )
        laws = [TraditionalJoint(trad) for _ in range(n)]
    else:
        cls = BilateralDecaffA if cfg.controller == "decaff-a" else BilateralDecaffB
        for lower_face, upper_face in plant.faces:
            laws.append(
                cls(
                    BilateralConfig(
                        lower_face=lower_face,
                        upper_face=upper_face,
                        alpha_star=cfg.alpha_star,
                        alpha_max=cfg.alpha_max,
                        trailing_margin=cfg.trailing_margin,
                        brake_epsilon=cfg.brake_epsilon,
                        exchange_period_s=1.0 / cfg.exchange_rate_hz,
                    )
                )
            )
    dt = 1.0 / cfg.control_rate_hz
    cycles = int(math.floor(cfg.duration_s * cfg.control_rate_hz + 1e-9))
    pending: collections.deque[tuple[float, _Reply]] = collections.deque()
    reply: _Reply | None = None
    next_exchange = 0.0
    exchanges = 0
    first_resist: float | None = None
    contacts_before = plant.stop_contacts()
    max_pen = 0.0
    peak_force = 0.0
    trace: list[tuple[float, float]] = []
    hand_k = _hand_stiffness(plant)
    force = [0.0] * n
    braked_cycles = 0
    q_prev = plant.q()
    zone_depth: list[float | None] = [None] * n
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
        if cfg.controller == "traditional":
            plant.park()
            if fresh and reply is not None:
                period = 1.0 / cfg.exchange_rate_hz
                force = [
                    laws[i].step(reply.depth_upper[i], reply.depth_lower[i], period).force
                    for i in range(n)
                ]
            plant.set_link_forces(force)
        else:
            carriers = plant.carriers()
            targets, brakes = [], []
            pct = 100.0 if (reply is not None and reply.inside) else 0.0
            binary = cfg.controller == "decaff-b"
            depths = _zone_depths(geom, q, q_prev, cfg.zone_m) if binary else None
            if depths is not None:
                zone_depth = depths
            for i in range(n):
                if reply is None:
                    up = down = math.inf
                    zu = zl = False
                else:
                    up = reply.q_sent[i] + reply.upper[i] - q[i]
                    down = q[i] - (reply.q_sent[i] - reply.lower[i])
                    zu, zl = reply.zone_upper[i], reply.zone_lower[i]
                if cfg.controller == "decaff-a":
                    cmd = laws[i].step(q[i], carriers[i], max(0.0, up), max(0.0, down), pct, dt)
                else:
                    cmd = laws[i].step(q[i], carriers[i], zu, zl, pct, dt, zone_depth[i])
                targets.append(cmd.target)
                brakes.append(cfg.brake and cmd.brake)
            plant.set_targets(targets)
            plant.set_brakes(brakes)
            braked_cycles += any(brakes)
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


def _zone_depths(
    geom: MechanismGeometry, q: Sequence[float], q_prev: Sequence[float], zone_m: float
) -> list[float | None] | None:
    """DECAFF-B's zone depth per joint from the device's own kinematics: the
    joint motion ``J^+ (zone_m u)`` that carries the tip ``zone_m`` along its
    direction of motion ``u`` (None while the tip is still)."""
    j = np.array(geom.jacobian(q), dtype=float)
    dq = np.array(q, dtype=float) - np.array(q_prev, dtype=float)
    v = j @ dq
    speed = float(np.linalg.norm(v))
    if not speed > 0.0:
        return None
    step, *_ = np.linalg.lstsq(j, zone_m * v / speed, rcond=None)
    return [float(abs(a)) for a in step]


def plant_path(plant: Any) -> Callable[[float], tuple[tuple[float, ...], tuple[float, ...]]]:
    return plant.path


def _hand_stiffness(plant: Any) -> float:
    """The hand's stiffness at the tip (N/m)."""
    if hasattr(plant, "joints"):
        p = plant.joints[0].params
        lever = getattr(plant, "lever_m", None)
        return p.hand_stiffness / (lever * lever) if lever else p.hand_stiffness
    return plant.params.hand_stiffness_n_per_m
