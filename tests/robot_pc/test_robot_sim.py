"""robot_pc: the MuJoCo robot (sim), its servo and sensors, the sensor-to-code mapping."""

from __future__ import annotations

import math
import time

import pytest

pytest.importorskip("mujoco")

import mujoco  # noqa: E402

import protocol  # noqa: E402
from protocol import Force, PreContact, Status, StatusCode  # noqa: E402
from robot_pc.delay import DelayedLink  # noqa: E402
from robot_pc.model import RobotModel  # noqa: E402
from robot_pc.scene import FingerSpec, ObjectSpec, RobotScene  # noqa: E402
from robot_pc.sensing import (  # noqa: E402
    RobotReading,
    SensorFault,
    gap_deg,
    reply_for,
    trip_distance_m,
)
from robot_pc.sim import RobotSim  # noqa: E402
from shared.link import memory_link_pair  # noqa: E402

EPS = 2.2e-16
SCENE = RobotScene()


def _set_angle(sim: RobotSim, deg: float) -> None:
    sim.data.qpos[0] = math.radians(deg)
    sim.data.qvel[0] = 0.0
    mujoco.mj_forward(sim.model, sim.data)


@pytest.mark.parametrize("q_deg", [20.0, 35.0, 45.5, 50.0, 55.0, 59.0, 59.9])
def test_the_rangefinder_gap_is_the_angle_to_contact(q_deg: float) -> None:
    sim = RobotSim(SCENE)
    _set_angle(sim, q_deg)
    r = sim.reading()
    f = SCENE.finger
    gap = gap_deg(r.range_m, f.finger_length_m, f.tip_radius_m)
    # float32 sensor data: ~1e-7 relative on a distance of up to 0.08 m
    assert gap == pytest.approx(SCENE.object.angle_deg - q_deg, abs=1e-4)
    assert trip_distance_m(gap, f.finger_length_m, f.tip_radius_m) == pytest.approx(
        r.range_m, rel=1e-5
    )


def test_the_proximity_sensor_trips_at_its_range_within_one_step() -> None:
    sim = RobotSim(SCENE)
    sim.command(20.0, 0.0)
    sim.advance(0.2)
    sim.command(80.0, 0.2)  # a step to 80 deg: the reference slews at the velocity limit
    assert sim.trip_step is None
    rng = SCENE.sensor.proximity_range_deg
    angles = []
    t = 0.2
    while sim.trip_step is None and t < 2.0:
        angles.append(math.degrees(sim.data.qpos[0]))  # the state this step starts from
        t += sim.dt
        sim.advance(t)
    assert sim.trip_step is not None, "the sensor never tripped"
    gaps = [SCENE.object.angle_deg - a for a in angles[-2:]]
    step_deg = gaps[0] - gaps[1]
    assert step_deg > 0.05  # the finger moves (about 0.5 deg a step here)
    # it trips at the first step within its range, not a step early or late (float32 ray)
    assert gaps[1] <= rng + 1e-4 and gaps[0] > rng - 1e-4
    assert sim.reading().proximity is True  # latched for the next exchange
    assert sim.reading().proximity is True  # and still within range


def test_an_impact_meets_the_objects_stiffness() -> None:
    """The object's K (N/m) as MuJoCo's soft contact: an undamped impact at v penetrates
    v sqrt(m_tip / K), the mass-spring figure (the servo off)."""
    K = 20000.0
    scene = RobotScene(
        finger=FingerSpec(torque_limit_n_m=1e-9), object=ObjectSpec(stiffness_n_per_m=K,
                                                                     damping_ratio=0.0)
    )  # fmt: skip
    sim = RobotSim(scene)
    v = math.radians(500.0)
    sim.data.qpos[0], sim.data.qvel[0] = math.radians(55.0), v
    q_max = 0.0
    for _ in range(400):
        mujoco.mj_step(sim.model, sim.data)
        q_max = max(q_max, float(sim.data.qpos[0]))
    L = scene.finger.finger_length_m
    pen = (q_max - math.radians(scene.object.angle_deg)) * L
    expect = v * L * math.sqrt(scene.finger.tip_mass_kg / K)
    # 1 % and a step's travel (the peak falls between steps)
    assert pen == pytest.approx(expect, rel=0.01, abs=v * L * sim.dt)


def test_a_held_push_is_the_servos_torque_over_the_finger_length() -> None:
    sim = RobotSim(SCENE)
    for k in range(1, 201):  # a slow ramp to 80 deg: the object holds the finger at 60
        sim.command(min(80.0, 20.0 + 60.0 * k * 0.01), k * 0.01)
        sim.advance(k * 0.01)
    sim.advance(4.0)
    r = sim.reading()
    assert r.in_contact
    assert r.q_deg == pytest.approx(60.0, abs=0.05)
    assert r.touch_n == pytest.approx(r.torque_n_m / SCENE.finger.finger_length_m, rel=0.01)
    assert abs(r.qdot_deg_s) < 0.1  # at rest: no integrator oscillation


def test_the_servo_is_critically_damped_without_contact() -> None:
    """A 10 deg step far from the object: no overshoot beyond rounding (zeta = 1), so an
    oscillation the grasp shows is the loop's, not the integrator's."""
    scene = RobotScene(object=ObjectSpec(angle_deg=170.0))
    sim = RobotSim(scene)
    sim.command(30.0, 0.0)
    peak = 0.0
    for k in range(1, 3001):
        sim.advance(k * sim.dt)
        peak = max(peak, math.degrees(sim.data.qpos[0]))
    final = math.degrees(sim.data.qpos[0])
    assert final == pytest.approx(30.0, abs=0.01)
    assert peak <= 30.0 + 0.01 + 3000 * EPS * 30


def _reading(**kw) -> RobotReading:
    base = dict(t_s=0.0, q_deg=40.0, qdot_deg_s=0.0, range_m=-1.0, touch_n=0.0)
    return RobotReading(**{**base, **kw})


def _reply(coding, beta, reading, scale=1.0):
    f = SCENE.finger
    return reply_for(
        coding, beta, reading, finger_length_m=f.finger_length_m, tip_radius_m=f.tip_radius_m,
        proximity_range_deg=10.0, force_scale=scale, f_max_n=10.0,
    )[0]  # fmt: skip


def test_the_sensor_to_code_mapping() -> None:
    f = SCENE.finger
    d15 = trip_distance_m(15.0, f.finger_length_m, f.tip_radius_m)
    d5 = trip_distance_m(5.0, f.finger_length_m, f.tip_radius_m)
    far, near = _reading(range_m=d15), _reading(range_m=d5)
    # DECAFF-B: the binary sensor, thresholded at its range (or latched since the last read)
    assert _reply("decaff-b", 44, far) == Status(StatusCode.ZONE_EMPTY)
    assert _reply("decaff-b", 44, near) == Status(StatusCode.ZONE_OCCUPIED)
    assert _reply("decaff-b", 44, _reading(range_m=d15, proximity=True)) == Status(
        StatusCode.ZONE_OCCUPIED
    )
    assert _reply("decaff-b", 44, _reading()) == Status(StatusCode.ZONE_EMPTY)
    # DECAFF-A: alpha in the operator's frame: robot 40 + gap 15 = 55, operator at 47
    assert _reply("decaff-a", 47, far) == PreContact(8)
    assert _reply("decaff-a", 60, far) == PreContact(0)  # the operator already past it
    assert _reply("decaff-a", 47, _reading()) == PreContact(protocol.ALPHA_MAX_DEG)
    # traditional: alpha out of contact (it only tells "outside"), the force in contact
    assert _reply(None, 47, far) == PreContact(8)
    # in contact, every coding: the force, scaled, capped at 100 %
    for coding in ("decaff-a", "decaff-b", None):
        assert _reply(coding, 47, _reading(touch_n=2.0), scale=0.5) == Force(10)
        assert _reply(coding, 47, _reading(touch_n=50.0)) == Force(100)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(SensorFault):
            _reply("decaff-a", 47, _reading(range_m=bad))
        with pytest.raises(SensorFault):
            _reply("decaff-b", 47, _reading(touch_n=bad))


@pytest.mark.parametrize("fault", ["range-nan", "touch-nan", "range-stuck"])
def test_a_failing_sensor_puts_the_robot_in_its_safe_state(fault: str) -> None:
    model = RobotModel(SCENE, coding="decaff-b")
    model.sim.inject(fault, 0.1)
    t, beta = 0.0, 20
    while model.fault is None and t < 2.0:
        t += 1 / 29
        beta = min(58, beta + 2)
        state = model.update(beta, t)
    assert model.fault is not None and "\n" not in model.fault
    assert state.reply_byte == protocol.encode_command(Force(0))
    q = model.sim.reading().q_deg
    for _ in range(10):  # the servo holds where the finger was: nothing moves on
        t += 1 / 29
        assert model.update(90, t).reply_byte == protocol.encode_command(Force(0))
    assert abs(model.sim.reading().q_deg - q) < 1.0


def test_the_model_refuses_what_the_wire_cannot_carry() -> None:
    model = RobotModel(SCENE)
    for bad in (181, -1, 1.5, True, "40"):
        with pytest.raises(ValueError):
            model.update(bad, 0.0)  # type: ignore[arg-type]
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError):
            model.update(40, bad)
    for bad in (math.nan, math.inf, 0.0, -1.0):
        with pytest.raises(ValueError):
            RobotModel(SCENE, force_scale=bad)


def test_the_delayed_link_holds_each_direction() -> None:
    a, b = memory_link_pair()
    delay = 0.05
    d = DelayedLink(a, delay)
    try:
        t0 = time.monotonic()
        d.send_bytes(b"\x10\x11")
        assert b.receive(0.0) == b""  # not before its time
        got = b.receive(1.0)
        assert got == b"\x10\x11" and time.monotonic() - t0 >= delay
        b.send_bytes(b"\x20")
        b.send_bytes(b"\x21")
        t1 = time.monotonic()
        assert d.receive(0.0) == b""
        out = bytearray()
        while len(out) < 2 and time.monotonic() - t1 < 2.0:
            out += d.receive(0.5)
        assert bytes(out) == b"\x20\x21" and time.monotonic() - t1 >= delay
        d.send(int(StatusCode.STOP))
    finally:
        d.close()  # what was sent before close still goes out
    assert b.receive(1.0) == bytes((int(StatusCode.STOP),))
