"""``SimulatedHand``: a :class:`~simulation.hand.Hand` behind the hand device contract.

Rules of this module: it composes what exists. Each finger is a
:class:`~simulation.device.SimulatedDevice` on its own world (so each finger's
pots, sensor effects and drum command are exactly one finger's); the
:class:`~simulation.hand.Hand` advances all the worlds together, each with its
own exact stepper. The hand has one foot switch and one kill input
(``t_s -> bool``), as the real device has one pedal. A sensor fault is a
per-finger sensor hook (e.g. the finger pot reading 6 V from some time on):
the controller then sees an out-of-range reading on that finger only.

:func:`staggered_hand` builds the common case: every finger follows the same
operator script, finger i started ``i * stagger_s`` later (a hand whose
fingers arrive one after another), each finger with its own drum.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

from shared.device import ActuatorCommand, HandDevice, HandReading

from .device import SensorHook, SimulatedDevice
from .hand import MAX_FINGERS, Hand
from .operator import OperatorScript
from .params import WorldParams
from .world import World

__all__ = ["Delayed", "SimulatedHand", "staggered_hand"]


class Delayed(OperatorScript):
    """``base`` started ``delay_s`` later: before that the intent is ``base``'s start, at rest."""

    def __init__(self, base: OperatorScript, delay_s: float) -> None:
        if not delay_s >= 0:
            raise ValueError(f"delay_s must be >= 0, got {delay_s!r}")
        self.base, self.delay_s = base, float(delay_s)
        self.duration_s = base.duration_s + self.delay_s

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        if t_s < self.delay_s:
            return self.base.intent_deg(0.0)[0], 0.0
        return self.base.intent_deg(t_s - self.delay_s)

    def foot_switch(self, t_s: float) -> bool:
        return self.base.foot_switch(max(0.0, t_s - self.delay_s))


class SimulatedHand(HandDevice):
    """N simulated fingers, one pedal, one kill (see the module docstring).

    Args:
        fingers: one :class:`SimulatedDevice` per finger, each on its own world, all
            at the same time.
        foot_switch: the hand's pedal, ``t_s -> pressed`` (default always pressed).
        kill: the hand's kill input, ``t_s -> active`` (default never).
    """

    name = "simulated"

    def __init__(
        self,
        fingers: Sequence[SimulatedDevice],
        *,
        foot_switch: Callable[[float], bool] | None = None,
        kill: Callable[[float], bool] | None = None,
    ) -> None:
        self.devices = tuple(fingers)
        self.hand = Hand([d.world for d in self.devices])
        self._foot = foot_switch
        self._kill = kill
        self.closed = False

    @property
    def fingers(self) -> int:
        return len(self.devices)

    @property
    def servo_min_v(self) -> tuple[float, ...]:
        return tuple(d.servo_min_v for d in self.devices)

    @property
    def servo_max_v(self) -> tuple[float, ...]:
        return tuple(d.servo_max_v for d in self.devices)

    def read_hand(self, t_s: float) -> HandReading:
        if t_s > self.hand.t_s:
            self.hand.advance_to(t_s)
        readings = [d.read(t_s) for d in self.devices]
        t = self.hand.t_s
        return HandReading(
            t,
            tuple(r.finger_pot_v for r in readings),
            tuple(r.drum_pot_v for r in readings),
            True if self._foot is None else bool(self._foot(t)),
            False if self._kill is None else bool(self._kill(t)),
        )

    def write_hand(self, commands: tuple[ActuatorCommand, ...]) -> None:
        if len(commands) != self.fingers:
            raise ValueError(f"{self.fingers} fingers need {self.fingers} commands, got "
                             f"{len(commands)}")  # fmt: skip
        for d, cmd in zip(self.devices, commands, strict=True):
            d.write(cmd)

    def close(self) -> None:
        for d in self.devices:
            d.close()
        self.closed = True


def staggered_hand(
    scripts: Sequence[OperatorScript],
    *,
    stagger_s: float = 0.0,
    sensor_hooks: Sequence[Sequence[SensorHook]] | None = None,
    foot_switch: Callable[[float], bool] | None = None,
    kill: Callable[[float], bool] | None = None,
    world_params: WorldParams | None = None,
    **world_options: object,
) -> SimulatedHand:
    """A hand of ``len(scripts)`` fingers; finger i follows ``scripts[i]`` started
    ``i * stagger_s`` s later, on its own world (``world_options`` as for
    :class:`~simulation.world.World`, the same for every finger) with the drum
    retracted. ``sensor_hooks[i]``: finger i's sensor effects. The pedal is the
    first script's unless ``foot_switch`` is given."""
    n = len(scripts)
    if not 1 <= n <= MAX_FINGERS:
        raise ValueError(f"a hand has 1..{MAX_FINGERS} fingers, got {n}")
    if not stagger_s >= 0:
        raise ValueError(f"stagger_s must be >= 0, got {stagger_s!r}")
    hooks = tuple(sensor_hooks) if sensor_hooks is not None else ((),) * n
    if len(hooks) != n:
        raise ValueError(f"one list of sensor hooks per finger: {n} fingers, {len(hooks)} lists")
    devices = []
    for i, script in enumerate(scripts):
        delayed = Delayed(script, i * stagger_s) if stagger_s else script
        start = float(delayed.intent_deg(0.0)[0])
        params = replace(world_params or WorldParams(), initial_deg=start)
        world = World(params, delayed.intent_m(params.finger.radius_m), **world_options)
        devices.append(SimulatedDevice(world, sensor_hooks=hooks[i]))
    pedal = foot_switch if foot_switch is not None else scripts[0].foot_switch
    return SimulatedHand(devices, foot_switch=pedal, kill=kill)
