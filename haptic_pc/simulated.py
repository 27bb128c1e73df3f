"""The ``simulated`` backend: :mod:`simulation`'s world behind the Device interface.

Rules of this module: it is imported only when the simulated backend is
opened (:func:`haptic_pc.backends.open_device`), because it imports the
simulation (numpy, scipy). It builds a :class:`simulation.device.SimulatedDevice`
from an operator script name and its parameters, and runs the scripted
calibration against a simulated operator who calibrates the way the source
asks a person to: extend and retract fully, then rest the finger on the drum
while it advances. (Both machines in one process, the lockstep runs, are
built by the top-level :mod:`lockstep` package, not here.)

Operator names: the simulation's script names (``fast_grasp``,
``slow_approach``, ``tapping``, ``press_and_hold``, ``edge_sweep``) or the CLI
short forms ``grasp``, ``slow``, ``tap``, ``hold``, ``edge``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from simulation.device import SimulatedDevice
from simulation.operator import SCRIPTS, OperatorScript, make_script
from simulation.params import WorldParams
from simulation.world import World

from .calibration import Calibration, calibrate_scripted

__all__ = [
    "OPERATOR_ALIASES",
    "CalibrationOperator",
    "make_operator",
    "open_simulated",
    "simulated_calibration",
]

OPERATOR_ALIASES = {
    "grasp": "fast_grasp",
    "slow": "slow_approach",
    "tap": "tapping",
    "hold": "press_and_hold",
    "edge": "edge_sweep",
}


def make_operator(name: str, **params: float) -> OperatorScript:
    """The operator script ``name`` (alias or simulation name) with ``params``."""
    full = OPERATOR_ALIASES.get(name, name)
    if full not in SCRIPTS:
        known = sorted(set(OPERATOR_ALIASES) | set(SCRIPTS))
        raise ValueError(f"unknown operator {name!r}; known: {', '.join(known)}")
    return make_script(full, **params)


def _start_deg(script: OperatorScript) -> float:
    angle, _ = script.intent_deg(0.0)
    return float(angle)


def open_simulated(
    operator: str | OperatorScript = "grasp",
    *,
    scene: str | None = None,
    scene_overrides: tuple[str, ...] = (),
    operator_params: dict[str, float] | None = None,
    world_params: WorldParams | None = None,
    foot_switch: Callable[[float], bool] | None = None,
    kill: Callable[[float], bool] | None = None,
    **world_options: object,
) -> SimulatedDevice:
    """A simulated device whose operator follows ``operator``.

    ``world_options`` go to :class:`simulation.world.World` (effects such as
    ``actuator_lag_s``, ``slew_limit_m_per_s``). The finger starts at the
    script's start angle with the drum retracted. With ``scene`` (a TOML
    file, :func:`simulation.scene.load_scene`, with ``scene_overrides`` as
    ``KEY=VALUE``) the scene's world, operator, effects and foot switch are
    used instead and ``operator`` is ignored.
    """
    if scene is not None:
        from simulation.scene import load_scene

        return load_scene(scene, scene_overrides).build_device(**world_options)
    script = (
        operator
        if isinstance(operator, OperatorScript)
        else make_operator(operator, **(operator_params or {}))
    )
    params = world_params or WorldParams(initial_deg=_start_deg(script))
    subject = getattr(script, "subject", None)
    if subject is not None and world_params is None:  # the subject's own hand
        params = dataclasses.replace(
            params,
            finger=dataclasses.replace(
                params.finger,
                hand_stiffness_n_per_m=subject.hand_stiffness_n_per_m,
                hand_damping_n_s_per_m=subject.hand_damping_n_s_per_m,
            ),
        )
    world = World(params, script.intent_m(params.finger.radius_m), **world_options)
    return SimulatedDevice(
        world,
        foot_switch=foot_switch if foot_switch is not None else script.foot_switch,
        kill=kill,
    )


class CalibrationOperator(OperatorScript):
    """A simulated person calibrating: extend/retract ``cycles`` times, then a loose grasp.

    Phase 1 (``0 <= t < finger_s``): minimum-jerk moves between full
    extension and full retraction with short holds at each end. Phase 2: the
    intent stays ``press_deg`` beyond the drum (read from the world) — the
    finger rests lightly on the drum and follows it.
    """

    def __init__(self, finger_s: float = 3.0, cycles: int = 2, press_deg: float = 3.0) -> None:
        self.finger_s = finger_s
        self.cycles = cycles
        self.press_deg = press_deg
        self.world: World | None = None
        self.duration_s = finger_s

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        if t_s < self.finger_s:
            seg = self.finger_s / (2 * self.cycles)
            k, tau = divmod(t_s, seg)
            a0, a1 = (0.0, 180.0) if int(k) % 2 == 0 else (180.0, 0.0)
            move = 0.6 * seg
            if tau >= move:
                return a1, 0.0
            s = tau / move
            pos = 10 * s**3 - 15 * s**4 + 6 * s**5
            vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / move
            return a0 + (a1 - a0) * pos, (a1 - a0) * vel
        drum = self.world.drum_deg if self.world is not None else 180.0
        return min(drum + self.press_deg, 180.0 + self.press_deg), 0.0


def simulated_calibration(
    *, finger_s: float = 3.0, sweep_s: float = 3.0, world_params: WorldParams | None = None
) -> Calibration:
    """Run the scripted calibration against a fresh simulated operator (its own session).

    The recorded calibration is what a person would have produced on this
    simulated hardware; it is not the simulation's true pot curves.
    """
    op = CalibrationOperator(finger_s=finger_s)
    params = world_params or WorldParams(initial_deg=0.0)
    world = World(params, op.intent_m(params.finger.radius_m))
    op.world = world
    device = SimulatedDevice(world)
    cal, _ = calibrate_scripted(device, finger_s=finger_s, sweep_s=sweep_s)
    return cal
