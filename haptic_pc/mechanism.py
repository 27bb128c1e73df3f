"""A mechanism's per-joint control: one reply's per-joint inputs in, carrier
targets, brakes and direct link forces out (DECAFF-A, DECAFF-B with or
without the brake, traditional).

Rules of this module: pure, no I/O, no clock (the cycle's ``dt_s`` and the
exchange period are parameters). SI inside: each joint in its own coordinate
(m for a prismatic joint, rad for a revolute one), link forces in N or N m.
Both closed loops drive this one implementation: the lockstep loop in
simulated time (:func:`experiments.multidof_loop.run_loop`, whose display
answers in floats) and the live device (``haptic-pc --mechanism``, whose
display answers in codes, decoded by :func:`decode_reply`).

**What a reply gives each joint** (:class:`JointInputs`, one per reply):

* ``q_sent``: the joint positions the reply answers (the report it pairs with);
* DECAFF-A: ``upper`` / ``lower``, the free distance to the nearest surface
  toward higher / lower q from ``q_sent`` (``inf``: nothing in range). The
  device turns them into surface positions (``q_sent + upper``, ``q_sent -
  lower``) and gives the law the distance from where the link is *now*;
* DECAFF-B: ``zone_upper`` / ``zone_lower``, the bounding zone flags; the
  latch depth is the device's own (:func:`zone_depths`: ``J^+ (zone_m u)``,
  the joint motion carrying the tip the zone's depth along its direction of
  motion ``u``);
* either: ``force_pct`` per joint, the contact (0 free, 100 rigid: hold the
  latch), and with the brake the law's brake command closes the brake;
* traditional: either ``depth_upper`` / ``depth_lower`` (the lockstep
  display's penetration per joint: the device's per-joint spring-damper
  computes the force at each reply, its rate differenced over the exchange
  period) or ``link_force`` (the live display's Force codes: ``(lower_pct -
  upper_pct) / 100 * motor_force_max``); either is held until the next reply.

**The live reply** (:func:`decode_reply`): slot 2j is joint j's upper stop
(A: resists motion toward higher q), slot 2j+1 its lower stop (B). Per
controller, what each byte kind means (``None`` below: the slot says nothing
this reply and the joint keeps what it had, as an invalid byte is ignored):

=================  ======================  =====================  ====================
slot               decaff-a                decaff-b               traditional
=================  ======================  =====================  ====================
``PreContact(c)``  free distance ``gap(c)``  None (counted)        None (counted)
``ZONE_EMPTY``     None (counted)          zone empty             None (counted)
``ZONE_OCCUPIED``  None (counted)          zone occupied          None (counted)
``Force(p)``       contact: distance 0,    contact: occupied,     ``p`` % of the motor
                   ``p`` % force           ``p`` % force          limit against the stop
any other status   None (counted)          None (counted)         None (counted)
=================  ======================  =====================  ====================

A joint's ``force_pct`` is the larger of its two stops' Force codes (0 when
the slots it understands carry none; kept when it understands neither). A
kept DECAFF-A distance keeps its surface position, not its length.
"Counted" slots are returned as ``unexpected`` (the code of another
controller, or a status no reply carries): the loop reports their number.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinematics.mechanisms import MechanismGeometry
from protocol import Force, JointCode, PreContact, Status, StatusCode, decode_positions

from .bilateral import (
    BilateralConfig,
    BilateralDecaffA,
    BilateralDecaffB,
    TraditionalConfig,
    TraditionalJoint,
)

__all__ = [
    "CONTROLLERS",
    "DecodedReply",
    "JointInputs",
    "MechanismCommand",
    "MechanismControlConfig",
    "MechanismController",
    "checked_mechanism_command",
    "control_config",
    "decode_reply",
    "traditional_link_forces",
    "zone_depths",
]

CONTROLLERS = ("decaff-a", "decaff-b", "traditional")


@dataclass(frozen=True, slots=True)
class MechanismControlConfig:
    """One mechanism's controller (joint units where per joint; one value for every joint).

    ``alpha_star``, ``alpha_max``, ``trailing_margin``, ``brake_epsilon``: the
    bilateral laws' geometry (m or rad); ``zone_m``: DECAFF-B's zone at the tip
    (m); ``brake``: close the brake when the law says so; traditional's
    per-joint spring and damper (``wall_stiffness_n_per_m``,
    ``wall_damping_n_s_per_m``, the lockstep display's surface) and the joint
    motor's limit ``motor_force_max`` (N or N m); ``exchange_period_s``: T.
    """

    controller: str
    alpha_star: float
    alpha_max: float
    trailing_margin: float
    brake_epsilon: float
    zone_m: float
    exchange_period_s: float
    brake: bool = False
    wall_stiffness_n_per_m: float = 2000.0
    wall_damping_n_s_per_m: float = 5.0
    motor_force_max: float = 10.0

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}")
        for name in ("zone_m", "exchange_period_s", "motor_force_max"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")


def control_config(loop) -> MechanismControlConfig:
    """The per-joint controller a scene's loop settings describe
    (:class:`simulation.mechanisms.scene.LoopConfig`: the exchange period is
    ``1 / exchange_rate_hz``)."""
    return MechanismControlConfig(
        controller=loop.controller,
        alpha_star=loop.alpha_star,
        alpha_max=loop.alpha_max,
        trailing_margin=loop.trailing_margin,
        brake_epsilon=loop.brake_epsilon,
        zone_m=loop.zone_m,
        exchange_period_s=1.0 / loop.exchange_rate_hz,
        brake=loop.brake,
        wall_stiffness_n_per_m=loop.wall_stiffness_n_per_m,
        wall_damping_n_s_per_m=loop.wall_damping_n_s_per_m,
        motor_force_max=loop.motor_force_max,
    )


@dataclass(frozen=True, slots=True)
class JointInputs:
    """What one reply tells each joint (see the module docstring); tuples of one
    value per joint. A NaN distance or depth, or a None flag or force, keeps the
    joint's previous value."""

    q_sent: tuple[float, ...]
    upper: tuple[float, ...]
    lower: tuple[float, ...]
    zone_upper: tuple[bool | None, ...]
    zone_lower: tuple[bool | None, ...]
    force_pct: tuple[float, ...]
    depth_upper: tuple[float, ...] = ()
    depth_lower: tuple[float, ...] = ()
    link_force: tuple[float | None, ...] | None = None


@dataclass(frozen=True, slots=True)
class MechanismCommand:
    """One cycle's command for every joint.

    ``targets``: carrier servo targets (m or rad); ``brakes``: engaged per
    joint; ``link_forces``: the motor's force on each link (N or N m, +
    toward higher q); ``park``: the stops out of the way, each carrier centred
    on its link (traditional, and the safe state), ``targets`` then unused.
    """

    targets: tuple[float, ...]
    brakes: tuple[bool, ...]
    link_forces: tuple[float, ...]
    park: bool = False

    @classmethod
    def safe(cls, n_joints: int) -> MechanismCommand:
        """Motors off: stops parked, brakes open, no link force."""
        return cls((0.0,) * n_joints, (False,) * n_joints, (0.0,) * n_joints, park=True)


def checked_mechanism_command(
    cmd: MechanismCommand, n_joints: int, force_max: float
) -> MechanismCommand:
    """``cmd`` if every value may reach the actuator, else ValueError naming the first
    that may not: ``n_joints`` of each, targets finite, brakes booleans, link
    forces finite and within ``+-force_max``."""
    for name in ("targets", "brakes", "link_forces"):
        if len(getattr(cmd, name)) != n_joints:
            raise ValueError(f"{name}: {n_joints} values expected, got {getattr(cmd, name)!r}")
    for i, g in enumerate(cmd.targets):
        if not math.isfinite(g):
            raise ValueError(f"joint {i}: carrier target {g!r} is not finite")
    for i, b in enumerate(cmd.brakes):
        if not isinstance(b, bool):
            raise ValueError(f"joint {i}: brake {b!r} is not a boolean")
    for i, f in enumerate(cmd.link_forces):
        if not (math.isfinite(f) and abs(f) <= force_max):
            raise ValueError(f"joint {i}: link force {f!r} outside +-{force_max:g}")
    return cmd


def zone_depths(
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


class MechanismController:
    """The per-joint laws of one mechanism (see the module docstring).

    Args:
        config: the controller and its parameters.
        faces: each joint's ``(lower_face, upper_face)``: its stops sit at
            ``carrier + face`` (the plant's).
        geometry: the device's own kinematics (DECAFF-B's zone depth).
    """

    def __init__(
        self,
        config: MechanismControlConfig,
        faces: Sequence[tuple[float, float]],
        geometry: MechanismGeometry,
    ) -> None:
        self.config = config
        self.geometry = geometry
        self.n_joints = len(faces)
        c = config
        self.laws: list = []
        if c.controller == "traditional":
            trad = TraditionalConfig(
                c.wall_stiffness_n_per_m, c.wall_damping_n_s_per_m, c.motor_force_max
            )
            self.laws = [TraditionalJoint(trad) for _ in range(self.n_joints)]
        else:
            cls = BilateralDecaffA if c.controller == "decaff-a" else BilateralDecaffB
            for lower_face, upper_face in faces:
                self.laws.append(
                    cls(
                        BilateralConfig(
                            lower_face=lower_face,
                            upper_face=upper_face,
                            alpha_star=c.alpha_star,
                            alpha_max=c.alpha_max,
                            trailing_margin=c.trailing_margin,
                            brake_epsilon=c.brake_epsilon,
                            exchange_period_s=c.exchange_period_s,
                        )
                    )
                )
        self._force = [0.0] * self.n_joints
        self._zone_depth: list[float | None] = [None] * self.n_joints
        #: the latest reply's inputs with every "keep" resolved (None before any)
        self._held: JointInputs | None = None

    @property
    def link_forces(self) -> tuple[float, ...]:
        """The link forces held now (traditional)."""
        return tuple(self._force)

    def _hold(self, new: JointInputs) -> JointInputs:
        """``new`` with each NaN / None taken from the last reply (before any:
        nothing in range, zones empty, no force). A kept distance keeps its
        surface where it was (``q_sent + upper`` of the old reply), not its length."""
        n = self.n_joints
        old = self._held

        def keep(vals, olds, default):
            if not vals:
                return olds if old is not None else (default,) * n
            return tuple(
                (olds[i] if old is not None else default) if _missing(v) else v
                for i, v in enumerate(vals)
            )

        def surface(vals, sign):
            out = []
            for i, v in enumerate(vals):
                if not _missing(v):
                    out.append(v)
                elif old is None:
                    out.append(math.inf)
                else:
                    was = old.upper[i] if sign > 0 else old.lower[i]
                    out.append(max(0.0, was + sign * (old.q_sent[i] - new.q_sent[i])))
            return tuple(out)

        o = old or new
        return JointInputs(
            q_sent=new.q_sent,
            upper=surface(new.upper, 1) if new.upper else (math.inf,) * n,
            lower=surface(new.lower, -1) if new.lower else (math.inf,) * n,
            zone_upper=keep(new.zone_upper, o.zone_upper, False),
            zone_lower=keep(new.zone_lower, o.zone_lower, False),
            force_pct=keep(new.force_pct, o.force_pct, 0.0),
            depth_upper=new.depth_upper,
            depth_lower=new.depth_lower,
            link_force=new.link_force,
        )

    def step(
        self,
        q: Sequence[float],
        carriers: Sequence[float],
        q_prev: Sequence[float],
        reply: JointInputs | None,
        fresh: bool,
        dt_s: float,
    ) -> MechanismCommand:
        """One control cycle: the joints at ``q`` (their carriers at ``carriers``;
        ``q_prev`` the last cycle's), ``reply`` the latest reply's inputs (None
        before any), ``fresh`` when it arrived since the last cycle."""
        c = self.config
        n = self.n_joints
        if fresh and reply is not None:
            reply = self._held = self._hold(reply)
        else:
            reply = self._held if reply is not None else None
        if c.controller == "traditional":
            if fresh and reply is not None:
                if reply.link_force is not None:
                    self._force = [
                        self._force[i] if f is None else float(f)
                        for i, f in enumerate(reply.link_force)
                    ]
                else:
                    period = c.exchange_period_s
                    self._force = [
                        self.laws[i]
                        .step(reply.depth_upper[i], reply.depth_lower[i], period)
                        .force
                        for i in range(n)
                    ]
            return MechanismCommand((0.0,) * n, (False,) * n, tuple(self._force), park=True)
        binary = c.controller == "decaff-b"
        depths = zone_depths(self.geometry, q, q_prev, c.zone_m) if binary else None
        if depths is not None:
            self._zone_depth = depths
        targets, brakes = [], []
        for i in range(n):
            if reply is None:
                up = down = math.inf
                zu = zl = False
                pct = 0.0
            else:
                up = reply.q_sent[i] + reply.upper[i] - q[i]
                down = q[i] - (reply.q_sent[i] - reply.lower[i])
                zu, zl = bool(reply.zone_upper[i]), bool(reply.zone_lower[i])
                pct = reply.force_pct[i]
            if binary:
                cmd = self.laws[i].step(q[i], carriers[i], zu, zl, pct, dt_s, self._zone_depth[i])
            else:
                cmd = self.laws[i].step(q[i], carriers[i], max(0.0, up), max(0.0, down), pct, dt_s)
            targets.append(cmd.target)
            brakes.append(bool(c.brake and cmd.brake))
        return MechanismCommand(tuple(targets), tuple(brakes), (0.0,) * n)


def _missing(v: object) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


@dataclass(frozen=True, slots=True)
class DecodedReply:
    """A live reply frame decoded for one controller: the per-joint ``inputs`` and
    how many slots said nothing this controller understands (``unexpected``)."""

    inputs: JointInputs
    unexpected: int


def traditional_link_forces(
    upper_pct: float | None, lower_pct: float | None, motor_force_max: float
) -> float | None:
    """Traditional's link force from one joint's two Force codes: ``(lower_pct -
    upper_pct) / 100 * motor_force_max`` (the upper stop pushes toward lower q).
    A stop with no Force code counts 0 when the other has one; None when neither has."""
    if upper_pct is None and lower_pct is None:
        return None
    return ((lower_pct or 0.0) - (upper_pct or 0.0)) / 100.0 * motor_force_max


def decode_reply(
    controller: str,
    mechanism: str,
    codes: Sequence[JointCode],
    commands: Sequence[object],
    betas: Sequence[int],
    motor_force_max: float,
) -> DecodedReply:
    """A reply frame's ``commands`` (slot 2j: joint j's upper stop, 2j+1 its lower)
    and the report bytes ``betas`` it answers, as the per-joint inputs of
    ``controller`` (the table in the module docstring).

    Raises ValueError when the frame does not have two slots a joint (the
    connection never delivers such a frame: a caller's bug).
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}")
    n = len(codes)
    if len(commands) != 2 * n or len(betas) != 2 * n:
        raise ValueError(
            f"a {mechanism} reply has {2 * n} slots and answers {2 * n} report bytes, "
            f"got {len(commands)} and {len(betas)}"
        )
    q_sent = decode_positions(mechanism, betas)
    dist: list[float] = []
    zone: list[bool | None] = []
    pct: list[float | None] = []
    unexpected = 0
    for s, cmd in enumerate(commands):
        code = codes[s // 2]
        d, z, p = math.nan, None, None  # nothing understood: keep
        if isinstance(cmd, Force):
            d, z, p = 0.0, True, float(cmd.percent)  # contact on this stop
        elif isinstance(cmd, PreContact) and controller == "decaff-a":
            d, p = code.gap(cmd.alpha_deg), 0.0
        elif (
            isinstance(cmd, Status)
            and controller == "decaff-b"
            and cmd.code in (StatusCode.ZONE_EMPTY, StatusCode.ZONE_OCCUPIED)
        ):
            z, p = cmd.code is StatusCode.ZONE_OCCUPIED, 0.0
        else:
            unexpected += 1
        dist.append(d if controller == "decaff-a" else math.nan)
        zone.append(z if controller == "decaff-b" else None)
        pct.append(p)
    force_pct = []
    link_force: list[float | None] = []
    for j in range(n):
        up, low = pct[2 * j], pct[2 * j + 1]
        known = [v for v in (up, low) if v is not None]
        force_pct.append(max(known) if known else math.nan)
        link_force.append(traditional_link_forces(up, low, motor_force_max))
    inputs = JointInputs(
        q_sent=q_sent,
        upper=tuple(dist[0::2]),
        lower=tuple(dist[1::2]),
        zone_upper=tuple(zone[0::2]),
        zone_lower=tuple(zone[1::2]),
        force_pct=tuple(force_pct),
        link_force=tuple(link_force) if controller == "traditional" else None,
    )
    return DecodedReply(inputs, unexpected)
