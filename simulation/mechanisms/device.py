"""A simulated mechanism device: a :mod:`.plants` plant read and commanded
once a control cycle, for the live device side (``haptic-pc --mechanism``)
and the lockstep loop alike.

Rules of this module: an adapter only (no control law). Time is the
reader's: :meth:`MechanismDevice.read` advances the plant to ``t_s`` under the
last command (a real DAQ stamps its samples; here the plant steps to the
cycle's scheduled time), then returns the joint positions and carriers (SI:
m or rad per joint). :meth:`MechanismDevice.write` applies one command:
carrier targets and brakes, or (``park``) the stops out of the way with a
link force per joint (traditional's motor on the link, and the safe state:
link force 0, brakes open). :func:`apply_command` is that step on a bare
plant (the lockstep loop's).

The simulated carriers have no unpowered mode: "motor off" is modelled as
the stops parked (each carrier centred on its link, the RRR's discs
removed), so the device cannot resist the hand, which is what drive-off
means to the operator.

**Slower than real time.** The plants are exact and not free (the RRR arm's
joint-space dynamics cost about 0.24 ms of computing per ms simulated here; a
loaded machine can still make a cycle overrun).
With ``max_advance_s`` set, one read advances the plant by at most that much:
a plant that cannot keep up runs in slow motion (its own time is the
reading's ``t_s``, every cycle one control period of simulated time) instead
of falling further behind with every longer advance. ``lag_s`` says how far
its time trails the reader's.

A sensor fault can be injected for tests (``fault``: joint, from when, what
it reads: NaN, inf or an out-of-range value); the plant itself is unaffected.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["MechanismDevice", "MechanismReading", "SensorFault", "apply_command"]


@dataclass(frozen=True, slots=True)
class MechanismReading:
    """One cycle's sensors: the time (s), joint positions and carriers (m or rad)."""

    t_s: float
    q: tuple[float, ...]
    carriers: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class SensorFault:
    """Joint ``joint``'s position sensor reads ``value`` from ``from_s`` on."""

    joint: int
    from_s: float
    value: float


def apply_command(
    plant: Any,
    targets: Sequence[float],
    brakes: Sequence[bool],
    link_forces: Sequence[float],
    park: bool,
) -> None:
    """One command on ``plant``: ``park`` puts the stops out of the way and sets the
    link forces; otherwise the carrier targets and the brakes."""
    if park:
        plant.park()
        plant.set_link_forces(link_forces)
    else:
        plant.set_targets(targets)
        plant.set_brakes(brakes)


class MechanismDevice:
    """A plant as a device read and written once a cycle (see the module docstring).

    Args:
        plant: a :mod:`.plants` plant (built from a scene:
            :meth:`~.scene.MultidofScene.build_plant`).
        geometry: its kinematics (the tip, for the log).
        fault: an injected sensor fault, or None.
    """

    name = "simulated-mechanism"

    def __init__(
        self,
        plant: Any,
        geometry: Any,
        fault: SensorFault | None = None,
        max_advance_s: float | None = None,
    ) -> None:
        if max_advance_s is not None and not (math.isfinite(max_advance_s) and max_advance_s > 0):
            raise ValueError(f"max_advance_s must be positive, got {max_advance_s!r}")
        self.max_advance_s = max_advance_s
        #: how far the plant's time trails the last read's (s)
        self.lag_s = 0.0
        self.max_lag_s = 0.0
        self.plant = plant
        self.geometry = geometry
        self.n_joints = int(plant.n_joints)
        if fault is not None and not 0 <= fault.joint < self.n_joints:
            raise ValueError(f"sensor fault: joint {fault.joint} of 0..{self.n_joints - 1}")
        self.fault = fault
        self._braked = False
        self.writes = 0

    @property
    def faces(self) -> tuple[tuple[float, float], ...]:
        return tuple(self.plant.faces)

    def read(self, t_s: float) -> MechanismReading:
        """Advance the plant toward ``t_s`` (never backwards; at most
        ``max_advance_s``) and read it; the reading's time is the plant's."""
        if not math.isfinite(t_s):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        goal = t_s
        if self.max_advance_s is not None:
            goal = min(goal, self.plant.t_s + self.max_advance_s)
        if goal > self.plant.t_s:
            self.plant.advance(goal)
        now = float(self.plant.t_s)
        self.lag_s = max(0.0, t_s - now)
        self.max_lag_s = max(self.max_lag_s, self.lag_s)
        q = list(self.plant.q())
        f = self.fault
        if f is not None and now >= f.from_s:
            q[f.joint] = f.value
        return MechanismReading(now, tuple(float(v) for v in q), self.plant.carriers())

    def write(
        self,
        targets: Sequence[float],
        brakes: Sequence[bool],
        link_forces: Sequence[float],
        park: bool,
    ) -> None:
        """Apply one (already checked) command; parking opens any closed brake first."""
        if park and self._braked:
            self.plant.set_brakes((False,) * self.n_joints)
        apply_command(self.plant, targets, brakes, link_forces, park)
        self._braked = (not park) and any(brakes)
        self.writes += 1

    def write_safe(self) -> None:
        """Motors off: stops parked, brakes open, no link force."""
        self.write((0.0,) * self.n_joints, (False,) * self.n_joints, (0.0,) * self.n_joints, True)

    def stop_contacts(self) -> tuple[bool, ...]:
        """Per joint: a stop touches the link now."""
        p = self.plant
        if hasattr(p, "joints"):
            return tuple(j.contact != 0 for j in p.joints)
        return tuple(bool(c != 0) for c in p.arm.contact)

    def tip(self, q: Sequence[float]) -> tuple[float, float, float]:
        return self.geometry.tip(q)

    def close(self) -> None:
        pass

    def __enter__(self) -> MechanismDevice:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
