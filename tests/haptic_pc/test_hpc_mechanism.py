"""The live mechanism's pure parts: the reply decoding (every byte kind, per
controller), the shared per-joint controller, the command check, the core's
safety and exchange, the cycle log and the simulated device."""

from __future__ import annotations

import math

import pytest

import protocol
from haptic_pc.core import CoreConfig
from haptic_pc.mechanism import (
    JointInputs,
    MechanismCommand,
    MechanismControlConfig,
    MechanismController,
    checked_mechanism_command,
    control_config,
    decode_reply,
    traditional_link_forces,
)
from haptic_pc.mechanism_core import SAFE_START, MechanismCore, MechanismInputs
from haptic_pc.mechanism_log import MechanismCycleLog, mechanism_columns, read_mechanism_log
from haptic_pc.safety import SafetyConfig
from protocol import Force, FrameReply, PeerStopped, PreContact, Status, StatusCode
from simulation.mechanisms.device import MechanismDevice, SensorFault
from simulation.mechanisms.scene import load_multidof

EMPTY, OCCUPIED = Status(StatusCode.ZONE_EMPTY), Status(StatusCode.ZONE_OCCUPIED)
OTHER = Status(StatusCode.MODE_FREE)  # a status no reply carries
PRISMATIC = protocol.joint_codes("prismatic")
RRR = protocol.joint_codes("rrr")


def _betas(mech: str, q) -> tuple[int, ...]:
    return protocol.encode_positions(mech, q)


# -- decoding -------------------------------------------------------------------------


def test_decaff_a_reads_gaps_contact_and_counts_the_rest() -> None:
    betas = _betas("rrr", (0.5, -0.25, 0.125))
    cmds = [PreContact(0), PreContact(10), PreContact(50), Force(100), EMPTY, OTHER]
    dec = decode_reply("decaff-a", "rrr", RRR, cmds, betas, 0.8)
    step = RRR[0].gap_step
    assert dec.inputs.q_sent == protocol.decode_positions("rrr", betas)
    assert abs(dec.inputs.q_sent[0] - 0.5) <= RRR[0].position_step / 2
    assert dec.inputs.upper[0] == 0.0 and dec.inputs.lower[0] == pytest.approx(10 * step)
    assert dec.inputs.upper[1] == math.inf  # 50: nothing in range
    assert dec.inputs.lower[1] == 0.0  # Force: contact on that stop
    assert math.isnan(dec.inputs.upper[2]) and math.isnan(dec.inputs.lower[2])  # kept
    assert dec.inputs.force_pct[:2] == (0.0, 100.0) and math.isnan(dec.inputs.force_pct[2])
    assert dec.unexpected == 2 and dec.inputs.link_force is None
    assert dec.inputs.zone_upper == (None,) * 3


def test_decaff_b_reads_zones_and_contact_and_counts_gaps() -> None:
    betas = _betas("rrr", (0.0, 0.0, 0.0))
    cmds = [EMPTY, OCCUPIED, Force(40), PreContact(3), OTHER, OCCUPIED]
    dec = decode_reply("decaff-b", "rrr", RRR, cmds, betas, 0.8)
    assert dec.inputs.zone_upper == (False, True, None)
    assert dec.inputs.zone_lower == (True, None, True)
    assert dec.inputs.force_pct[0] == 0.0 and dec.inputs.force_pct[1] == 40.0
    assert dec.inputs.force_pct[2] == 0.0  # one stop understood: no force
    assert dec.unexpected == 2
    assert all(math.isnan(v) for v in dec.inputs.upper + dec.inputs.lower)


def test_traditional_reads_force_codes_as_link_force() -> None:
    betas = _betas("rrr", (0.0, 0.0, 0.0))
    cmds = [Force(100), Force(0), Force(0), Force(25), PreContact(4), EMPTY]
    dec = decode_reply("traditional", "rrr", RRR, cmds, betas, 0.8)
    f = dec.inputs.link_force
    assert f is not None
    assert f[0] == pytest.approx(-0.8)  # the upper stop pushes toward lower q
    assert f[1] == pytest.approx(0.2)
    assert f[2] is None and dec.unexpected == 2  # keep the held force


def test_traditional_link_force_formula() -> None:
    assert traditional_link_forces(30.0, 10.0, 10.0) == pytest.approx(-2.0)
    assert traditional_link_forces(None, 50.0, 10.0) == pytest.approx(5.0)
    assert traditional_link_forces(None, None, 10.0) is None


def test_a_frame_of_the_wrong_size_or_bad_report_bytes_is_refused() -> None:
    betas = _betas("prismatic", (0.0,))
    with pytest.raises(ValueError, match="2 slots"):
        decode_reply("decaff-a", "prismatic", PRISMATIC, [PreContact(1)], betas, 10.0)
    with pytest.raises(ValueError, match="digit"):
        decode_reply("decaff-a", "prismatic", PRISMATIC, [EMPTY, EMPTY], (181, 0), 10.0)
    with pytest.raises(ValueError, match="controller"):
        decode_reply("bogus", "prismatic", PRISMATIC, [EMPTY, EMPTY], betas, 10.0)


# -- the controller -------------------------------------------------------------------


def _config(controller: str, **kw) -> MechanismControlConfig:
    base = dict(alpha_star=0.01, alpha_max=0.05, trailing_margin=0.005, brake_epsilon=1e-5,
                zone_m=0.01, exchange_period_s=1 / 29, motor_force_max=10.0)  # fmt: skip
    base.update(kw)
    return MechanismControlConfig(controller=controller, **base)  # type: ignore[arg-type]


def _prismatic_ctl(controller: str, **kw) -> MechanismController:
    scene = load_multidof("scenes/multidof_prismatic_wall.toml")
    faces = scene.build_plant().faces
    return MechanismController(_config(controller, **kw), faces, scene.geometry)


def test_decaff_a_places_the_surface_from_the_positions_the_reply_answers() -> None:
    ctl = _prismatic_ctl("decaff-a")
    _, upper_face = ctl.laws[0].config.lower_face, ctl.laws[0].config.upper_face
    # the reply answers q = 0: a surface 8 mm up; the link is now at 2 mm, moving up
    reply = JointInputs((0.0,), (0.008,), (math.inf,), (None,), (None,), (0.0,))
    ctl.step((0.0015,), (0.0,), (0.0010,), None, False, 1e-3)
    cmd = ctl.step((0.002,), (0.0,), (0.0015,), reply, True, 1e-3)
    # within alpha_star (10 mm): latched with the upper stop on the surface at 8 mm
    assert cmd.targets[0] + upper_face == pytest.approx(0.008)
    # a later reply that says nothing (NaN) keeps the surface where it was
    blank = JointInputs((0.004,), (math.nan,), (math.nan,), (None,), (None,), (math.nan,))
    cmd2 = ctl.step((0.004,), (cmd.targets[0],), (0.002,), blank, True, 1e-3)
    assert cmd2.targets[0] + upper_face == pytest.approx(0.008)
    assert not cmd2.park and cmd2.link_forces == (0.0,)


def test_traditional_holds_the_live_force_until_the_next_reply() -> None:
    ctl = _prismatic_ctl("traditional")
    live = JointInputs((0.0,), (), (), (), (), (), link_force=(-4.0,))
    assert ctl.step((0.0,), (0.0,), (0.0,), live, True, 1e-3).link_forces == (-4.0,)
    held = ctl.step((0.0,), (0.0,), (0.0,), live, False, 1e-3)
    assert held.link_forces == (-4.0,) and held.park
    keep = JointInputs((0.0,), (), (), (), (), (), link_force=(None,))
    assert ctl.step((0.0,), (0.0,), (0.0,), keep, True, 1e-3).link_forces == (-4.0,)


def test_the_command_check_refuses_what_may_not_reach_the_actuator() -> None:
    ok = MechanismCommand((0.0,), (False,), (1.0,))
    assert checked_mechanism_command(ok, 1, 10.0) is ok
    for bad, says in [
        (MechanismCommand((math.nan,), (False,), (0.0,)), "carrier target"),
        (MechanismCommand((0.0,), (False,), (math.inf,)), "link force"),
        (MechanismCommand((0.0,), (False,), (10.5,)), "link force"),
        (MechanismCommand((0.0,), (1,), (0.0,)), "brake"),  # type: ignore[arg-type]
        (MechanismCommand((0.0, 0.0), (False,), (0.0,)), "targets"),
    ]:
        with pytest.raises(ValueError, match=says):
            checked_mechanism_command(bad, 1, 10.0)


# -- the core -------------------------------------------------------------------------


def _core(mech: str = "prismatic", controller: str = "decaff-a") -> MechanismCore:
    scene = load_multidof(f"scenes/multidof_{mech}_wall.toml")
    cfg = CoreConfig(rate_hz=1000.0, exchange_every=34, safety=SafetyConfig(watchdog_s=0.25))
    faces = scene.build_plant().faces
    import dataclasses

    loop = dataclasses.replace(scene.loop, controller=controller)
    return MechanismCore(mech, control_config(loop), faces, scene.geometry, cfg)


def _reading(t: float, q: float, carrier: float = 0.0) -> MechanismInputs:
    return MechanismInputs(t, (q,), (carrier,), (False,))


def test_the_core_reports_each_exchange_and_applies_replies() -> None:
    core = _core()
    frames = []
    for k in range(100):
        res = core.cycle(_reading(k * 1e-3, 1e-4 * k), heard=True)
        assert res.safe and res.safe_reason == SAFE_START  # no reply yet
        if res.report_frame is not None:
            frames.append(res.report_frame)
            assert protocol.decode_positions("prismatic", res.report_frame)[0] == pytest.approx(
                1e-4 * k, abs=1e-5
            )
    assert len(frames) == 3  # t = 0, 34, 68 ms
    reply = FrameReply((PreContact(4), PreContact(50)), frames[-1], 0.0, 2)
    res = core.cycle(_reading(0.1, 0.01), [reply], heard=True)
    assert res.reply and not res.safe and core.replies_applied == 1
    assert core.first_safe_reason == ""  # the safe start is not a fault
    # a reply of contact does not arm a safe core; one of free space does
    core2 = _core()
    touch = FrameReply((Force(100), PreContact(50)), frames[-1], 0.0, 2)
    assert core2.cycle(_reading(0.0, 0.01), [touch], heard=True).safe
    assert not core2.cycle(_reading(0.001, 0.01), [reply], heard=True).safe


def _armed(mech: str = "prismatic", controller: str = "decaff-a") -> MechanismCore:
    core = _core(mech, controller)
    free = FrameReply((PreContact(50), PreContact(50)), _betas("prismatic", (0.0,)), 0.0, 0)
    assert not core.cycle(_reading(0.0, 0.0), [free], heard=True).safe
    return core


@pytest.mark.parametrize("bad", [math.nan, math.inf, 0.2])
def test_a_sensor_fault_latches_the_safe_state_and_the_display_is_told(bad: float) -> None:
    core = _armed()
    res = core.cycle(_reading(0.001, bad), heard=True)
    assert res.safe and res.command == MechanismCommand.safe(1)
    assert "sensor fault: joint x" in res.safe_reason and "latched" in res.safe_reason
    modes = None
    frame = None
    for k in range(2, 80):
        free = FrameReply((PreContact(50), PreContact(50)), _betas("prismatic", (0.0,)), 0.0, 0)
        r = core.cycle(_reading(k * 1e-3, 0.001 if k > 10 else bad), [free], heard=True)
        assert r.safe and r.command.park and r.command.link_forces == (0.0,)
        if r.report_frame is not None and frame is None:
            frame, modes = r.report_frame, r.mode_frame
    # the next report (the sensor reads again; the fault stays latched) carries a valid
    # position, then MODE_SAFE in every slot
    assert protocol.decode_positions("prismatic", frame)[0] == pytest.approx(0.001)
    assert modes == (StatusCode.MODE_SAFE,) * 2
    assert core.first_safe_reason.startswith("sensor fault")


def test_watchdog_goes_safe_and_recovers_with_a_clean_controller() -> None:
    core = _armed()
    ctl_before = core.controller
    res = core.cycle(_reading(0.3, 0.0), heard=False)
    assert res.safe and res.safe_reason.startswith("watchdog")
    assert any("safe state: watchdog" in e for e in res.events)
    res = core.cycle(_reading(0.301, 0.0), heard=True)  # bytes again, no reply yet
    assert res.safe and res.safe_reason == SAFE_START
    free = FrameReply((PreContact(50), PreContact(50)), _betas("prismatic", (0.0,)), 0.0, 1)
    res = core.cycle(_reading(0.302, 0.0), [free], heard=True)
    assert not res.safe and res.reply and core.controller is not ctl_before
    assert any("safe state cleared" in e for e in res.events)
    assert core.latched == "" and core.first_safe_reason.startswith("watchdog")


def test_kill_and_foot_switch_make_it_safe_and_stop_is_seen() -> None:
    core = _armed()
    r = core.cycle(MechanismInputs(0.0, (0.0,), (0.0,), (), kill=True), heard=True)
    assert r.safe and r.safe_reason == "kill"
    r = core.cycle(MechanismInputs(0.001, (0.0,), (0.0,), (), foot_switch=False), heard=True)
    assert r.safe and r.safe_reason == "foot switch released"
    r = core.cycle(_reading(0.002, 0.0), [PeerStopped()], heard=True)
    assert r.peer_stopped and r.safe_reason == SAFE_START


# -- the log and the device -----------------------------------------------------------


def test_the_log_round_trips_and_skips_a_row_cut_short(tmp_path) -> None:
    core = _core("rrr")
    path = tmp_path / "m.csv"
    with MechanismCycleLog(path, 3) as log:
        for k in range(5):
            q = (0.7, -0.35, 0.001 * k)
            res = core.cycle(MechanismInputs(k * 1e-3, q, (0.0,) * 3, (False, True, False)),
                             heard=True)  # fmt: skip
            log.write(None, res)
        log.write(None, res.made_safe(0.006, "end"))
    with open(path, "a") as f:
        f.write("0.007,0.7,")  # a crash mid-row
    cols = read_mechanism_log(path)
    assert tuple(cols) == mechanism_columns(3)
    assert len(cols["t_s"]) == 6
    assert cols["q2"][4] == pytest.approx(0.004) and cols["stop_contact1"][0] == 1.0
    assert cols["exchange"][0] == 1.0 and cols["exchange"][1] == 0.0
    assert cols["safe"][-1] == 1.0 and math.isnan(cols["target0"][-1])  # parked
    tip = core.geometry.tip((0.7, -0.35, 0.004))
    assert cols["tip_x_m"][4] == pytest.approx(tip[0])
    with pytest.raises(ValueError, match="not a mechanism log"):
        (tmp_path / "x.csv").write_text("a,b\n1,2\n")
        read_mechanism_log(tmp_path / "x.csv")


def test_the_device_slows_down_rather_than_falling_behind_and_injects_faults() -> None:
    scene = load_multidof("scenes/multidof_prismatic_wall.toml")
    dev = MechanismDevice(scene.build_plant(), scene.geometry,
                          SensorFault(0, 0.002, math.nan), max_advance_s=1e-3)  # fmt: skip
    r = dev.read(0.0005)
    assert r.t_s == pytest.approx(0.0005) and r.q == (0.0,)
    r = dev.read(0.5)  # far behind: one step only
    assert r.t_s == pytest.approx(0.0015) and dev.lag_s == pytest.approx(0.4985)
    r = dev.read(0.5)
    assert r.t_s == pytest.approx(0.0025) and math.isnan(r.q[0])
    dev.write((0.0,), (True,), (0.0,), False)
    dev.write_safe()
    assert dev.writes == 2 and dev.stop_contacts() == (False,)
