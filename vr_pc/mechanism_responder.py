"""The display's answer to one report frame of a mechanism: joint positions in, 2 J codes out.

Rules of this module: pure (no port, no thread, no clock: the arrival time
comes in with each frame). SI inside: joint positions in m or rad, the tip
in m, forces in N (prismatic joints) or N m (revolute joints).

Per exchange: the report frame's 2 J beta bytes are the joint positions
(:func:`protocol.decode_positions`, two base-181 digits a joint); the tip
follows from the mechanism's geometry; the reply frame holds, per joint j,
slot 2j for its *upper* stop (resists motion toward higher q) and slot 2j+1
for its *lower* stop. What each slot says depends on the coding in use:

* ``decaff-a``: the free distance to the surface in that direction
  (:func:`kinematics.joint_precontact.analog_precontact`), as
  ``PreContact(JointCode.gap_code(d))`` (0.5 mm or 0.2 deg steps, 50 for
  nothing within 50 steps);
* ``decaff-b``: ``ZONE_OCCUPIED`` / ``ZONE_EMPTY`` per stop
  (:func:`kinematics.joint_precontact.zone_flags` with the scene's zone size
  and kind);
* either, while the tip is inside (or on) a shape: ``Force(100)`` on each
  stop that resists (the surfaces are rigid), the other stop as above;
* ``traditional``: per stop ``F = K depth + B depth'``
  (:func:`kinematics.joint_precontact.traditional_depths`: the tip's
  penetration times the joint's Jacobian column along the surface normal,
  so ``F`` is the joint torque ``J^T`` of the Cartesian spring-damper), the
  depth rate by differencing successive exchanges, the damper never pulls,
  sent as ``Force(p)`` with ``p = F / motor_force_max`` in percent (rounded,
  0..100); ``Force(0)`` on every free stop.

The traditional depth rate uses the exchange period haptic_pc announced
(:attr:`MechanismResponder.period_s`) when it announced one, else the time
between the two frames' arrivals (at least :data:`MIN_DT_S`); a frame more
than :data:`RESET_GAP_S` after the previous one, or after :meth:`reset`
(the peer stopped, went silent or said HELLO), is not differenced.

Nothing non-finite leaves here: a distance that is NaN (it never should be)
is sent as 0, a stop at the joint's present position, and counted in
:attr:`MechanismResponder.nonfinite`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from kinematics.joint_precontact import (
    analog_precontact,
    nearest_surface,
    traditional_depths,
    zone_flags,
)
from protocol import (
    FORCE_MAX_PERCENT,
    Force,
    JointCode,
    PreContact,
    Status,
    StatusCode,
    decode_positions,
    encode_command,
    joint_codes,
)

from .mechanism_config import CONTROLLERS, MechanismConfig

__all__ = [
    "MIN_DT_S",
    "RESET_GAP_S",
    "MechanismReply",
    "MechanismResponder",
    "describe_command",
]

Vec3 = tuple[float, float, float]
Command = PreContact | Force | Status
#: The shortest interval the traditional law differences over, s.
MIN_DT_S = 1e-3
#: Frames further apart than this are not differenced, s (the display's watchdog).
RESET_GAP_S = 0.5
_ZONE = {True: Status(StatusCode.ZONE_OCCUPIED), False: Status(StatusCode.ZONE_EMPTY)}
_RIGID = Force(FORCE_MAX_PERCENT)


@dataclass(frozen=True, slots=True)
class MechanismReply:
    """One exchange: what was received, where the tip is, and the reply frame's codes.

    ``signed_distance_m``: the tip to the nearest shape (> 0 free, <= 0 inside);
    ``precontact_m``: the vector from the tip to the nearest surface point;
    ``commands`` / ``codes``: the 2 J replies and their bytes, joint j's upper stop
    in slot 2j, its lower stop in 2j+1; ``forces``: per slot, the force asked
    (N or N m; traditional only, else 0).
    """

    q: tuple[float, ...]
    tip_m: Vec3
    signed_distance_m: float
    precontact_m: Vec3
    coding: str
    commands: tuple[Command, ...]
    codes: tuple[int, ...]
    forces: tuple[float, ...]

    @property
    def inside(self) -> bool:
        return self.signed_distance_m <= 0.0


def describe_command(cmd: Command) -> str:
    """A reply for a person, short: ``12`` (gap steps), ``F100%``, ``occ``, ``empty`` (zone)."""
    if isinstance(cmd, PreContact):
        return str(cmd.alpha_deg)
    if isinstance(cmd, Force):
        return f"F{cmd.percent}%"
    return "occ" if cmd.code is StatusCode.ZONE_OCCUPIED else "empty"


class MechanismResponder:
    """Answers report frames of ``config.mechanism`` (see the module docstring).

    Args:
        config: the scene (mechanism, shapes, zone, K, B, motor limit).
        coding: ``decaff-a``, ``decaff-b`` or ``traditional``; default the
            scene's controller. Settable (haptic_pc's announcement).
    """

    def __init__(self, config: MechanismConfig, coding: str | None = None) -> None:
        self.config = config
        self.geometry = config.geometry
        self.joints: tuple[JointCode, ...] = joint_codes(config.mechanism)
        self._coding = config.controller
        if coding is not None:
            self.coding = coding
        #: The exchange period haptic_pc announced, s (None: none; arrivals are differenced).
        self.period_s: float | None = None
        #: Distances that were NaN, sent as 0 (never expected).
        self.nonfinite = 0
        #: Frames answered.
        self.frames = 0
        self._prev: tuple[float, tuple[float, ...]] | None = None

    @property
    def coding(self) -> str:
        return self._coding

    @coding.setter
    def coding(self, value: str) -> None:
        if value not in CONTROLLERS:
            raise ValueError(f"coding must be one of {', '.join(CONTROLLERS)}, got {value!r}")
        if value != self._coding:
            self._prev = None
        self._coding = value

    @property
    def slots(self) -> int:
        return 2 * len(self.joints)

    def reset(self) -> None:
        """Forget the previous frame: the next depth rate is not differenced across a pause."""
        self._prev = None

    def reply(self, slots: Sequence[object], t_s: float) -> MechanismReply:
        """The answer to one report frame's slots (beta bytes or :class:`protocol.FingerAngle`)
        arriving at ``t_s`` (s, any monotonic clock)."""
        q = decode_positions(self.config.mechanism, slots)
        geom, shapes = self.geometry, self.config.shapes
        tip = geom.tip(q)
        near = nearest_surface(shapes, tip)
        sd = math.inf if near is None else near.signed_distance_m
        pre = (0.0, 0.0, 0.0) if near is None else near.displacement_m
        inside = sd <= 0.0
        n = len(self.joints)
        forces = [0.0] * (2 * n)
        cmds: list[Command] = []
        if self._coding == "decaff-a":
            d = analog_precontact(geom, shapes, q)
            for j, code in enumerate(self.joints):
                for dist in (d.upper[j], d.lower[j]):
                    if inside and dist == 0.0:
                        cmds.append(_RIGID)
                    else:
                        cmds.append(PreContact(code.gap_code(self._finite(dist))))
        elif self._coding == "decaff-b":
            up, down = zone_flags(geom, shapes, q, self.config.zone_m, kind=self.config.zone_kind)
            for j in range(n):
                for flag in (up[j], down[j]):
                    cmds.append(_RIGID if inside and flag else _ZONE[bool(flag)])
        else:
            cmds = self._traditional(q, t_s, forces)
        self.frames += 1
        commands = tuple(cmds)
        return MechanismReply(
            q=q,
            tip_m=tip,
            signed_distance_m=sd,
            precontact_m=pre,
            coding=self._coding,
            commands=commands,
            codes=tuple(encode_command(c) for c in commands),
            forces=tuple(forces),
        )

    def _finite(self, dist: float) -> float:
        if math.isnan(dist):
            self.nonfinite += 1
            return 0.0
        return dist

    def _traditional(self, q: tuple[float, ...], t_s: float, forces: list[float]) -> list[Command]:
        cfg = self.config
        up, down, _ = traditional_depths(self.geometry, cfg.shapes, q)
        pairs = zip(up, down, strict=True)
        depths = tuple(max(0.0, self._finite(d)) for pair in pairs for d in pair)
        prev = self._prev
        dt = None
        if prev is not None and 0.0 <= t_s - prev[0] <= RESET_GAP_S:
            dt = self.period_s if self.period_s is not None else max(MIN_DT_S, t_s - prev[0])
        self._prev = (t_s, depths)
        cmds: list[Command] = []
        for i, d in enumerate(depths):
            rate = (d - prev[1][i]) / dt if (dt is not None and prev is not None) else 0.0
            push = 0.0
            if d > 0.0:  # force only after penetration; the damper never pulls
                push = max(0.0, cfg.stiffness_n_per_m * d + cfg.damping_n_s_per_m * rate)
            forces[i] = min(push, cfg.motor_force_max)
            pct = round(FORCE_MAX_PERCENT * push / cfg.motor_force_max)
            cmds.append(Force(min(max(pct, 0), FORCE_MAX_PERCENT)))
        return cmds
