"""A tele-operated grasp in lockstep, per controller: haptic_pc's core and the simulated
operator against the MuJoCo robot through vr_pc's own lockstep peer."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from lockstep.robot import CONTROLLERS, run_robot_grasp  # noqa: E402
from protocol import StatusCode  # noqa: E402
from robot_pc.scene import RobotScene  # noqa: E402

SCENE = RobotScene()
ZONE = {int(StatusCode.ZONE_EMPTY), int(StatusCode.ZONE_OCCUPIED)}


@pytest.fixture(scope="module")
def grasps():
    return {
        c: run_robot_grasp(c, SCENE, seconds=1.5, force_scale=0.25, nominal_calibration=True)
        for c in CONTROLLERS
    }


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_each_controller_grasps_the_object(grasps, controller: str) -> None:
    g = grasps[controller]
    assert g.result.invalid_bytes == 0
    assert not g.result.ended_early
    m = g.metrics
    # the robot touched the object where it is (a stiff object: within a degree)
    assert m.touch_deg is not None and abs(m.touch_deg - SCENE.object.angle_deg) < 1.0
    assert m.robot_peak_force_n > 0.1 and math.isfinite(m.robot_peak_force_n)
    assert m.overshoot_deg is not None and math.isfinite(m.overshoot_deg)
    assert np.all(np.isfinite(g.force_n)) and np.all(np.isfinite(g.human_deg))
    replies = {s.reply_byte for s in g.robot.trace}
    force_codes = {b for b in replies if 51 <= b <= 151}
    assert force_codes - {51}, "no force was reflected"
    if controller == "decaff-b":  # the binary sensor: zone codes, both of them
        assert ZONE <= replies
        assert not {b for b in replies if b <= 50}
    else:  # alpha from the distance sensor (traditional ignores its value)
        assert not replies & ZONE
        assert {b for b in replies if b < 50}


def test_decaff_a_stops_the_operator_nearer_the_object_than_traditional(grasps) -> None:
    """The distance sensor places the drum at the object as the robot measures it: the
    operator's finger goes less far past the robot's touch than with force reflection."""
    a, t = grasps["decaff-a"].metrics, grasps["traditional"].metrics
    assert a.overshoot_deg < t.overshoot_deg
