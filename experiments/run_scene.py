"""``python -m experiments run SCENE.toml``: run one scene offline, report JSON.

Rules of this module: it builds the scene's :class:`SimulatedDevice`, runs it
for the scene's duration in lockstep (one cycle per ``1 / record_rate_hz``),
and measures what the source measures. It reads nothing outside the repository.

**The controller.** A scene names its controller (``scene.controller``);
the one a scene file can name is ``"none"``: the world as it is (a fixed
drum, a drum held at ``world.drum_target_deg``, or a sampled virtual wall).
:data:`CONTROLLERS` maps a name to ``factory(scene, device)`` returning a
``callable(SensorReading) -> ActuatorCommand`` (or None); each cycle of
:func:`drive` reads the device, asks it, and writes the checked command. A
haptic_pc controller with vr_pc's display in the loop is a lockstep run
(``lockstep.build_lockstep`` with the scene's device, ``rig.run``), not a
scene controller.

A scene whose ``[scene]`` names a ``mechanism`` is a multi-DOF scene
(``scenes/multidof_*.toml``): :mod:`simulation.mechanisms.scene` loads and
runs it, with these keys and the tip's ``contact_error_mm``,
``max_penetration_mm`` and ``oscillation_mm``.

JSON keys: ``peak_penetration_deg`` (true peak between samples, past the
surface, >= 0), ``contact_error_deg`` (first-contact position minus surface;
null without contact), ``oscillation_deg`` (max - min of the last 10 finger
positions), ``peak_force_n``, ``finite``, ``sim_seconds``,
``wall_seconds``, and ``real_time_factor``, ``events``, ``segments``,
``sticks``, ``scene``, ``controller``, ``effects``. Only when the scene names
the ``energy_observer`` effect (otherwise no observer is built and nothing is
paid for it): ``energy_injected_j`` (energy the integrator added beyond the
work of the modelled forces), ``energy_exchanged_j`` (the sum of |work in and
out| of the held inputs over every piece) and ``energy_injected_fraction``
(their ratio: the figure to judge, ~1e-16 per piece).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from shared.device import ActuatorCommand, SensorReading, checked_command
from simulation import SimulatedDevice
from simulation.params import m_to_deg
from simulation.scene import Scene, SceneError, load_scene

__all__ = ["CONTROLLERS", "drive", "main", "run_scene"]

Controller = Callable[[SensorReading], ActuatorCommand]
ControllerFactory = Callable[[Scene, SimulatedDevice], Controller | None]


def _no_controller(_scene: Scene, _device: SimulatedDevice) -> None:
    return None


#: name -> factory(scene, device) returning a controller (or None: no commands).
CONTROLLERS: dict[str, ControllerFactory] = {"none": _no_controller}


def drive(
    device: SimulatedDevice,
    controller: Controller | None,
    *,
    duration_s: float,
    rate_hz: float,
    on_cycle: Callable[[int, SensorReading], None] | None = None,
) -> int:
    """Lockstep: cycle k reads the device at ``k / rate_hz``, asks the
    controller (if any), writes the checked command. Returns the cycle count."""
    n = int(math.floor(duration_s * rate_hz + 1e-9))
    for k in range(1, n + 1):
        reading = device.read(k / rate_hz)
        if controller is not None:
            cmd = controller(reading)
            device.write(
                checked_command(cmd, servo_min_v=device.servo_min_v, servo_max_v=device.servo_max_v)
            )
        if on_cycle is not None:
            on_cycle(k, reading)
    return n


def run_scene(scene: Scene) -> dict[str, Any]:
    """Run ``scene`` and return the report (see the module docstring)."""
    t0 = time.perf_counter()
    # the peak only if the scene's outputs ask for it, energy only if it names the observer
    device = scene.build_device(track_peak=scene.wants_peak)
    world = device.world
    controller = CONTROLLERS[scene.controller](scene, device)
    finger_deg: list[float] = []
    peak_force = [0.0]

    def record(_k: int, _reading: SensorReading) -> None:
        finger_deg.append(world.finger_deg)
        f = world.finger_force_n()
        if f > peak_force[0]:
            peak_force[0] = f

    drive(
        device,
        controller,
        duration_s=scene.duration_s,
        rate_hz=scene.record_rate_hz,
        on_cycle=record,
    )
    wall_s = time.perf_counter() - t0
    r = world.radius_m
    surface = scene.surface_deg
    obs = world.observer
    peak_deg = m_to_deg(obs.peak_thimble_m, r)
    last = finger_deg[-10:] or [world.finger_deg]
    first = obs.first_contact_m
    finite = all(math.isfinite(v) for v in world.s) and all(math.isfinite(v) for v in finger_deg)
    report = {
        "scene": scene.name,
        "controller": scene.controller,
        "effects": sorted(scene.effects),
        "peak_penetration_deg": max(0.0, peak_deg - surface) if scene.wants_peak else None,
        "contact_error_deg": None if first is None else m_to_deg(first, r) - surface,
        "oscillation_deg": max(last) - min(last),
        "peak_force_n": peak_force[0],
        "finite": finite,
        "sim_seconds": world.t_s,
        "wall_seconds": wall_s,
        "real_time_factor": world.t_s / wall_s if wall_s > 0 else math.inf,
        "events": obs.n_events,
        "segments": obs.n_segments,
        "sticks": obs.sticks,
    }
    if world.track_energy:  # the scene named energy_observer
        exchanged = obs.work_exchanged_j
        report["energy_injected_j"] = obs.energy_injected_j
        report["energy_exchanged_j"] = exchanged
        report["energy_injected_fraction"] = (
            obs.energy_injected_j / exchanged if exchanged > 0.0 else 0.0
        )
    return report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scene", type=Path, help="scene file (TOML)")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scene value by dotted key (repeatable): wall.stiffness_n_per_m=71.42",
    )
    parser.add_argument("--json", dest="json_out", type=Path, help="write the report here")


def run_from_args(args: argparse.Namespace) -> int:
    from simulation.mechanisms.scene import is_multidof, load_multidof

    from .multidof_loop import run_multidof

    multidof = is_multidof(args.scene)
    try:
        scene = (load_multidof if multidof else load_scene)(args.scene, args.overrides)
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    report = run_multidof(scene) if multidof else run_scene(scene)  # type: ignore[arg-type]
    text = json.dumps(report, indent=2)
    if args.json_out is not None:
        args.json_out.parent.mkdir(parents=True, exist_ok=True)
        args.json_out.write_text(text + "\n")
    print(text)
    return 0 if report["finite"] else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="experiments-run")
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))
