"""A tele-operated grasp in lockstep: haptic_pc's core and simulated operator against the
slave robot (:class:`robot_pc.model.RobotModel` behind vr_pc's own lockstep peer).

Rules of this module: simulated time only (no port, no thread). The operator closes
from the robot's start angle toward ``depth_deg`` past the object at a peak speed of
``closing_deg_s`` (the ``fast_grasp`` script, a minimum-jerk flexion starting at
:data:`START_S`: an intent that would squeeze on, held back only by what the display
makes the operator feel). The controllers are the source's tele-operation
set: traditional force reflection (force codes only, the drum 0.5 deg ahead), DECAFF-B
with the binary proximity sensor (the source's fixed zone, alpha* = the sensor's range,
§5.2.1) and DECAFF-A from the distance sensor. The link delay (each way) is added to
the wire's round trip; the robot model steps at each exchange's arrival time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from haptic_pc.controllers import Controller, make_controller
from robot_pc.grasp import GraspMetrics, grasp_metrics
from robot_pc.model import RobotModel
from robot_pc.scene import RobotScene
from vr_pc.display_peer import DisplayPeer

from .builder import build_lockstep, true_angles_probe
from .runner import DEFAULT_DELAY_S, LockstepResult

__all__ = ["CONTROLLERS", "RobotGrasp", "robot_controller", "run_robot_grasp"]

#: The operator starts closing this long after the run starts (the device armed, its
#: drum in place), s.
START_S = 0.5
#: The three tele-operation controllers, in the order tables show them.
CONTROLLERS = ("traditional", "decaff-b", "decaff-a")


@dataclass
class RobotGrasp:
    """One lockstep grasp: the haptic side's trace, the robot's, and the figures."""

    controller: str
    result: LockstepResult
    robot: RobotModel
    metrics: GraspMetrics
    t_s: np.ndarray
    human_deg: np.ndarray
    robot_deg: np.ndarray
    force_n: np.ndarray


def robot_controller(name: str, scene: RobotScene) -> Controller:
    """The controller ``name`` as tele-operation uses it with ``scene``'s sensors."""
    if name == "decaff-b":
        return make_controller(
            name, alpha_star_deg=scene.sensor.proximity_range_deg, zone_rule="fixed"
        )
    return make_controller(name)


def run_robot_grasp(
    controller: str,
    scene: RobotScene,
    *,
    closing_deg_s: float = 600.0,
    depth_deg: float = 20.0,
    seconds: float = 3.0,
    link_delay_s: float = 0.0,
    exchange_hz: float = 29.0,
    force_scale: float = 1.0,
    nominal_calibration: bool = False,
) -> RobotGrasp:
    """One grasp (module docstring); the figures from the true finger angle at every cycle
    and the robot's state at every exchange (held between exchanges).

    ``nominal_calibration``: the device's nominal calibration instead of the scripted one
    (which a process records once, in about 25 s: the tests use the nominal one).
    """
    from haptic_pc.calibration import Calibration
    from haptic_pc.simulated import open_simulated

    ctl = robot_controller(controller, scene)
    start = scene.finger.start_deg
    target = min(180.0, scene.object.angle_deg + depth_deg)
    dev = open_simulated(
        "fast_grasp",
        operator_params={
            "start_deg": start,
            "target_deg": target,
            "peak_speed_deg_s": closing_deg_s,
            "start_s": START_S,
        },
    )
    cal = Calibration.nominal(dev.servo_min_v, dev.servo_max_v) if nominal_calibration else None
    rig = build_lockstep(ctl, _surface(scene), dev, exchange_hz=exchange_hz, calibration=cal)
    robot = RobotModel(
        scene,
        force_scale=force_scale,
        coding=ctl.coding if ctl.needs_coding else "decaff-a",
        force_only=ctl.needs_coding is None,
    )
    peer = DisplayPeer(robot)
    res = rig.run(
        seconds,
        peer=peer,
        delay_s=DEFAULT_DELAY_S + 2.0 * link_delay_s,
        probe=true_angles_probe,
    )
    t = res.t_s
    human = res.probes["true_deg"]
    rt = np.array([s.t_s for s in robot.trace])
    idx = np.clip(np.searchsorted(rt, t, side="right") - 1, 0, max(len(rt) - 1, 0))
    q = np.array([s.q_deg for s in robot.trace])[idx] if len(rt) else np.full(len(t), start)
    f = np.array([s.touch_n for s in robot.trace])[idx] if len(rt) else np.zeros(len(t))
    before = t < (rt[0] if len(rt) else np.inf)
    q = np.where(before, start, q)
    f = np.where(before, 0.0, f)
    peaks = [s.peak_touch_n for s in robot.trace]
    metrics = grasp_metrics(t, human, q, f, peak_force_n=np.asarray(peaks) if peaks else None)
    return RobotGrasp(controller, res, robot, metrics, t, human, q, f)


def _surface(scene: RobotScene):
    from vr_pc.contact_model import Surface

    o = scene.object
    return Surface(o.angle_deg, o.stiffness_n_per_m, 0.0)
