"""The mechanism responder (pure): report frame -> joint positions -> the reply frame's 2J codes,
per coding and per mechanism, and for hostile input (the code's ends, every pose, singular RRR
poses, the tip inside a shape). The display's scene reading is checked against the experiments'.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import protocol
from kinematics.joint_precontact import analog_precontact, traditional_depths, zone_flags
from kinematics.rrr import RRRArm, forward, geometric_ik
from kinematics.zones import Box, Plane
from protocol import Force, Invalid, PreContact, Status, StatusCode
from simulation.mechanisms.scene import load_multidof
from vr_pc.mechanism_config import (
    MechanismConfig,
    MechanismSceneError,
    load_mechanism_scene,
    parse_mechanism_scene,
)
from vr_pc.mechanism_responder import MechanismResponder, describe_command

REPO = Path(__file__).resolve().parents[2]
SCENES = sorted((REPO / "scenes").glob("multidof_*.toml"))
MECHS = ("prismatic", "revolute", "3p", "rrr")
CODINGS = ("decaff-a", "decaff-b", "traditional")
RIGID = Force(100)
EMPTY, OCC = Status(StatusCode.ZONE_EMPTY), Status(StatusCode.ZONE_OCCUPIED)


def _wall(mech: str) -> MechanismConfig:
    return load_mechanism_scene(REPO / "scenes" / f"multidof_{mech}_wall.toml")


def _frame(mech: str, q) -> tuple[int, ...]:
    return protocol.encode_positions(mech, q)


def _into_wall(cfg: MechanismConfig, n: int = 41, reach_m: float = 0.03):
    """Joint positions (as the wire carries them) carrying the tip ``reach_m`` along the
    wall's inward normal from the start tip, through the wall (20 mm ahead, or less)."""
    geom = cfg.geometry
    wall = cfg.shapes[0]
    assert isinstance(wall, Plane)
    p0 = geom.tip(cfg.q0)
    nrm = tuple(-c / math.sqrt(sum(x * x for x in wall.normal)) for c in wall.normal)
    out = []
    q = cfg.q0
    for k in range(n):
        target = tuple(p0[i] + reach_m * k / (n - 1) * nrm[i] for i in range(3))
        if cfg.mechanism == "rrr":
            q, ok = geometric_ik(RRRArm(), target, q)
            assert ok
        elif cfg.mechanism == "revolute":
            q = (cfg.q0[0] + (math.pi / 2) * reach_m / 0.08 * k / (n - 1),)
        elif cfg.mechanism == "prismatic":
            q = (cfg.q0[0] + reach_m * k / (n - 1),)
        else:
            q = target
        # what the display knows: the pose to the wire's step
        out.append(protocol.decode_positions(cfg.mechanism, _frame(cfg.mechanism, q)))
    return out


# -- the display's scene ------------------------------------------------------------------


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_the_display_reads_each_scene_as_the_experiments_do(path):
    cfg = load_mechanism_scene(path)
    exp = load_multidof(path)
    assert (cfg.name, cfg.mechanism, cfg.q0, cfg.shapes) == (
        exp.name, exp.mechanism, exp.q0, exp.shapes,
    )  # fmt: skip
    loop = exp.loop
    assert cfg.controller == loop.controller
    assert (cfg.zone_m, cfg.zone_kind) == (loop.zone_m, loop.zone_kind)
    assert cfg.stiffness_n_per_m == loop.wall_stiffness_n_per_m
    assert cfg.damping_n_s_per_m == loop.wall_damping_n_s_per_m
    assert cfg.motor_force_max == pytest.approx(loop.motor_force_max)


@pytest.mark.parametrize(
    ("raw", "says"),
    [
        ({}, "[scene]: missing"),
        ({"scene": {"name": "x"}}, "scene.mechanism: missing key"),
        ({"scene": {"name": "x", "mechanism": "scara"}}, "scene.mechanism = 'scara': expected"),
        (
            {"scene": {"name": "x", "mechanism": "3p", "controller": "pid"}},
            "scene.controller = 'pid': expected one of",
        ),
    ],
)
def test_a_bad_display_scene_is_one_line_naming_the_key(raw, says):
    with pytest.raises(MechanismSceneError) as err:
        parse_mechanism_scene(raw, "f.toml")
    assert str(err.value).startswith("f.toml: ") and says in str(err.value)


def test_a_bad_control_value_is_refused_and_the_devices_keys_are_left_alone():
    base = {
        "scene": {"name": "x", "mechanism": "3p"},
        "start": {"q_mm": [0, 0, 0]},
        "shape": [{"kind": "plane", "point_mm": [10, 0, 0], "normal": [-1, 0, 0]}],
    }
    cfg = parse_mechanism_scene({**base, "control": {"alpha_star_mm": 3.0, "zone_mm": 4.0}})
    assert cfg.zone_m == pytest.approx(0.004) and cfg.motor_force_max == 10.0
    for key, value in (("zone_mm", 0), ("zone_kind", "ball"), ("motor_force_max", math.nan),
                       ("wall_stiffness_n_per_m", -1)):  # fmt: skip
        with pytest.raises(MechanismSceneError, match=f"control.{key}"):
            parse_mechanism_scene({**base, "control": {key: value}})


# -- DECAFF-A ----------------------------------------------------------------------------


@pytest.mark.parametrize("mech", MECHS)
def test_decaff_a_sends_each_stops_gap_code_then_force_100_inside(mech):
    cfg = _wall(mech)
    r = MechanismResponder(cfg, "decaff-a")
    codes = protocol.joint_codes(mech)
    seen_inside = False
    for q in _into_wall(cfg):
        rep = r.reply(_frame(mech, q), 0.0)
        assert rep.q == pytest.approx(q, abs=1e-12)
        d = analog_precontact(cfg.geometry, cfg.shapes, q)
        inside = rep.inside
        seen_inside |= inside
        for j, code in enumerate(codes):
            for slot, dist in ((2 * j, d.upper[j]), (2 * j + 1, d.lower[j])):
                want = RIGID if inside and dist == 0.0 else PreContact(code.gap_code(dist))
                assert rep.commands[slot] == want, (q, slot)
        assert rep.codes == tuple(protocol.encode_command(c) for c in rep.commands)
    assert seen_inside


@pytest.mark.parametrize("mech", MECHS)
def test_decaff_a_gap_toward_the_wall_shrinks_to_zero_then_the_stop_is_rigid(mech):
    cfg = _wall(mech)
    r = MechanismResponder(cfg, "decaff-a")
    path = _into_wall(cfg)
    first = r.reply(_frame(mech, path[0]), 0.0).commands
    # the stops that see the wall within 50 steps from the start
    facing = [i for i, c in enumerate(first) if isinstance(c, PreContact) and c.alpha_deg < 50]
    assert facing, first
    gaps = {i: [] for i in facing}
    for q in path:
        rep = r.reply(_frame(mech, q), 0.0)
        for i in facing:
            c = rep.commands[i]
            gaps[i].append(0 if c == RIGID else c.alpha_deg)
        if rep.inside:
            assert any(rep.commands[i] == RIGID for i in facing)
    for i in facing:
        g = gaps[i]
        assert g[-1] == 0 and g[0] > 10
        assert all(b <= a + 1 for a, b in zip(g, g[1:], strict=False)), g  # shrinking


@pytest.mark.parametrize("mech", MECHS)
def test_the_tip_inside_a_shape_is_force_100_on_the_stop_that_resists_only(mech):
    cfg = _wall(mech)
    q = _into_wall(cfg)[-1]  # 10 mm (or the lever's arc) past the wall
    for coding in ("decaff-a", "decaff-b"):
        rep = MechanismResponder(cfg, coding).reply(_frame(mech, q), 0.0)
        assert rep.inside and rep.signed_distance_m < -0.002
        rigid = [i for i, c in enumerate(rep.commands) if c == RIGID]
        assert rigid, (coding, rep.commands)
        for i in rigid:  # never both stops of one joint
            assert rep.commands[i ^ 1] != RIGID
        others = {rep.commands[i] for i in range(len(rep.commands)) if i not in rigid}
        assert others <= ({PreContact(50)} if coding == "decaff-a" else {EMPTY})


# -- DECAFF-B ----------------------------------------------------------------------------


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_decaff_b_sends_the_zone_flags_of_the_scenes_zone(path):
    cfg = load_mechanism_scene(path)
    r = MechanismResponder(cfg, "decaff-b")
    occupied = 0
    walk = path.stem.endswith("_wall")
    for q in _into_wall(cfg) if walk else [cfg.q0]:
        rep = r.reply(_frame(cfg.mechanism, q), 0.0)
        up, down = zone_flags(cfg.geometry, cfg.shapes, q, cfg.zone_m, kind=cfg.zone_kind)
        for j in range(len(up)):
            for slot, flag in ((2 * j, up[j]), (2 * j + 1, down[j])):
                want = RIGID if rep.inside and flag else (OCC if flag else EMPTY)
                assert rep.commands[slot] == want
                occupied += want == OCC
    if walk:
        assert occupied > 0  # the zone met the wall before the tip did


# -- traditional ---------------------------------------------------------------------------


@pytest.mark.parametrize("mech", MECHS)
def test_traditional_is_force_0_free_and_k_depth_on_the_resisting_stop(mech):
    cfg = _wall(mech)
    r = MechanismResponder(cfg, "traditional")
    path = _into_wall(cfg)
    free = r.reply(_frame(mech, path[0]), 0.0)
    assert set(free.commands) == {Force(0)} and set(free.forces) == {0.0}
    q = path[-1]
    r.reset()
    rep = r.reply(_frame(mech, q), 1.0)  # not differenced: the spring alone
    up, down, pen = traditional_depths(cfg.geometry, cfg.shapes, q)
    assert pen > 0.002
    for j in range(len(up)):
        for slot, d in ((2 * j, up[j]), (2 * j + 1, down[j])):
            f = cfg.stiffness_n_per_m * max(0.0, d)
            pct = min(100, round(100 * f / cfg.motor_force_max))
            assert rep.commands[slot] == Force(pct), (slot, d)
            assert rep.forces[slot] == pytest.approx(min(f, cfg.motor_force_max))
    assert any(c.percent > 0 for c in rep.commands)


def test_traditional_damping_adds_going_in_and_never_pulls_coming_out():
    cfg = MechanismConfig(
        "t", "prismatic", (0.0,), (Plane((0.01, 0.0, 0.0), (-1.0, 0.0, 0.0)),),
        controller="traditional", stiffness_n_per_m=200.0, damping_n_s_per_m=20.0,
        motor_force_max=10.0,
    )  # fmt: skip
    r = MechanismResponder(cfg)
    assert r.coding == "traditional"
    a = r.reply(_frame("prismatic", (0.012,)), 0.0)  # 2 mm in: 0.4 N = 4 %
    assert a.commands == (Force(4), Force(0))
    b = r.reply(_frame("prismatic", (0.014,)), 0.1)  # 4 mm in at 20 mm/s: 0.8 + 0.4 N
    assert b.commands == (Force(12), Force(0))
    c = r.reply(_frame("prismatic", (0.0125,)), 0.2)  # backing out at 15 mm/s: 0.5 - 0.3 N
    assert c.commands == (Force(2), Force(0))
    d = r.reply(_frame("prismatic", (0.0101,)), 0.3)  # fast out: the damper would pull
    assert d.commands == (Force(0), Force(0)) and d.forces == (0.0, 0.0)
    r.period_s = 0.05  # haptic_pc announced its period: the rate is over it
    e = r.reply(_frame("prismatic", (0.0111,)), 0.31)
    assert e.forces[0] == pytest.approx(200 * 0.0011 + 20 * 0.001 / 0.05)
    r.reset()  # a pause: not differenced
    f = r.reply(_frame("prismatic", (0.0131,)), 0.32)
    assert f.forces[0] == pytest.approx(200 * 0.0031)
    g = r.reply(_frame("prismatic", (0.0131,)), 5.0)  # long after: not differenced either
    assert g.forces[0] == pytest.approx(200 * 0.0031)


def test_traditional_force_saturates_at_100_percent():
    cfg = MechanismConfig(
        "t", "3p", (0.0, 0.0, 0.0), (Plane((0.01, 0.0, 0.0), (-1.0, 0.0, 0.0)),),
        stiffness_n_per_m=1e8, damping_n_s_per_m=1e6,
    )  # fmt: skip
    r = MechanismResponder(cfg, "traditional")
    rep = r.reply(_frame("3p", (0.05, 0.0, 0.0)), 0.0)
    assert rep.commands == (Force(100), Force(0), Force(0), Force(0), Force(0), Force(0))
    assert rep.forces[0] == cfg.motor_force_max


# -- hostile input ---------------------------------------------------------------------------


def _valid(rep, n_slots):
    assert len(rep.commands) == len(rep.codes) == n_slots
    for c, b in zip(rep.commands, rep.codes, strict=True):
        assert not isinstance(protocol.decode_command(b), Invalid)
        assert protocol.decode_command(b) == c
    assert all(math.isfinite(f) and f >= 0.0 for f in rep.forces)
    assert all(math.isfinite(v) for v in (*rep.q, *rep.tip_m, *rep.precontact_m))
    assert not math.isnan(rep.signed_distance_m)


@pytest.mark.parametrize("mech", MECHS)
@pytest.mark.parametrize("coding", CODINGS)
def test_positions_at_the_codes_ends_answer_valid_codes(mech, coding):
    cfg = _wall(mech)
    r = MechanismResponder(cfg, coding)
    n = r.slots
    for frame in ((0,) * n, (180,) * n, (0, 180) * (n // 2), (180, 0) * (n // 2), (90,) * n):
        _valid(r.reply(frame, 0.0), n)
    assert r.nonfinite == 0


@settings(max_examples=60, deadline=None)
@given(
    mech=st.sampled_from(MECHS),
    coding=st.sampled_from(CODINGS),
    data=st.data(),
)
def test_every_pose_answers_finite_valid_codes(mech, coding, data):
    cfg = _wall(mech)
    r = MechanismResponder(cfg, coding)
    t = 0.0
    for _ in range(3):
        frame = data.draw(st.lists(st.integers(0, 180), min_size=r.slots, max_size=r.slots))
        t += data.draw(st.floats(0.0, 1.0))
        _valid(r.reply(frame, t), r.slots)
    assert r.nonfinite == 0


def _deg(*v):
    return tuple(math.radians(x) for x in v)


@pytest.mark.parametrize(
    "q",
    [
        _deg(30.0, 30.0, 0.0),  # links aligned: sin(beta2 - beta1) = 0
        _deg(30.0, 210.0, 0.0),  # folded back: the tip on the base
        _deg(0.0, -20.0, 0.0),  # r1 sin(beta1) = 0
        _deg(90.0, 0.0, 0.0),  # the upper link vertical
        _deg(40.0, -20.0, 90.0),  # cos(beta3) = 0
        _deg(90.0, 90.0, 45.0),  # straight up: on the vertical axis
        _deg(-90.0, -90.0, -90.0),
    ],
)
@pytest.mark.parametrize("coding", CODINGS)
def test_singular_rrr_poses_answer_valid_codes(q, coding):
    cfg = _wall("rrr")
    box = load_mechanism_scene(REPO / "scenes" / "multidof_rrr_box.toml")
    for c in (cfg, box):
        r = MechanismResponder(c, coding)
        _valid(r.reply(_frame("rrr", q), 0.0), 6)
        assert r.nonfinite == 0


def test_a_frame_of_the_wrong_size_or_bad_bytes_is_refused():
    r = MechanismResponder(_wall("rrr"))
    with pytest.raises(ValueError, match="rrr reports 6 slots, got 2"):
        r.reply((90, 90), 0.0)
    with pytest.raises(ValueError, match="digit must be 0..180"):
        r.reply((90, 181, 90, 90, 90, 90), 0.0)
    with pytest.raises(ValueError, match="coding must be one of"):
        r.coding = "pid"


def test_a_pose_the_wire_cannot_carry_arrives_as_the_codes_end():
    cfg = _wall("prismatic")
    rep = MechanismResponder(cfg).reply(_frame("prismatic", (5.0,)), 0.0)  # 5 m: clamped
    assert rep.q == pytest.approx((protocol.joint_codes("prismatic")[0].position_limit,))
    assert rep.inside and rep.commands == (RIGID, PreContact(50))


def test_the_box_scene_answers_from_inside_the_box():
    box = Box((0.025, 0.0, 0.0), (0.005, 0.005, 0.005))
    cfg = MechanismConfig("b", "3p", (0.0, 0.0, 0.0), (box,))
    rep = MechanismResponder(cfg, "decaff-a").reply(_frame("3p", (0.0215, 0.0, 0.0)), 0.0)
    assert rep.inside and rep.commands[0] == RIGID and rep.commands[1] != RIGID
    tip_a = MechanismResponder(cfg, "decaff-a").reply(_frame("3p", (0.0, 0.0, 0.0)), 0.0)
    assert tip_a.commands[0] == PreContact(40)  # 20 mm to the box's face: 40 half-mm steps


def test_describe_command_is_short():
    assert describe_command(PreContact(12)) == "12"
    assert describe_command(Force(100)) == "F100%"
    assert describe_command(OCC) == "occ" and describe_command(EMPTY) == "empty"


def test_the_rrr_helper_path_really_goes_into_the_wall():
    cfg = _wall("rrr")
    path = _into_wall(cfg)
    x0 = forward(RRRArm(), cfg.q0)[0]
    assert forward(RRRArm(), path[-1])[0] - x0 == pytest.approx(0.03, abs=1e-4)
