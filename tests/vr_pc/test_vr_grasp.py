"""The grasp scene: an object sets each finger's surface angle from the hand's geometry."""

import math

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from shared.app import ExitCode
from vr_pc import cli
from vr_pc.finger_geometry import finger_points, phalanx_lengths_m, tip_direction
from vr_pc.grasp import (
    HAND,
    GraspError,
    GraspObject,
    finger_frame_circle,
    parse_object,
    surface_angle_deg,
    surface_angles_deg,
)

radii_mm = st.floats(1.0, 300.0)
centres_mm = st.tuples(st.floats(-500, 500), st.floats(-500, 500))
shapes = st.sampled_from(("cylinder", "sphere"))
fingers = st.integers(0, 4)
#: Where objects the hand can mostly grasp lie: in front of the palm, below the fingers.
near_mm = st.tuples(st.floats(0, 120), st.floats(-150, 0))


def _obj(shape, r_mm, c_mm):
    return GraspObject(shape, r_mm * 1e-3, (c_mm[0] * 1e-3, c_mm[1] * 1e-3))


def _angle_or_error(obj, i):
    try:
        return surface_angle_deg(obj, HAND[i], i + 1)
    except GraspError as exc:
        return exc


@given(shapes, radii_mm, centres_mm, fingers)
def test_every_valid_object_gives_a_finite_angle_or_a_one_line_error(shape, r, c, i):
    got = _angle_or_error(_obj(shape, r, c), i)
    if isinstance(got, GraspError):
        text = str(got)
        assert f"finger {i + 1} ({HAND[i].name})" in text and "\n" not in text
    else:
        assert math.isfinite(got) and 0.0 < got <= 180.0


def _first_touch(obj, i) -> float:
    """The angle, with the errors in order: touched straight = 0, never touched = inf."""
    got = _angle_or_error(obj, i)
    if isinstance(got, GraspError):
        return 0.0 if got.kind == "overlap" else math.inf
    return got


@given(shapes, st.floats(1.0, 150.0), st.floats(0.001, 150.0), near_mm, fingers)
def test_the_angle_never_grows_with_the_radius(shape, r, dr, c, i):
    small = _first_touch(_obj(shape, r, c), i)
    big = _first_touch(_obj(shape, r + dr, c), i)
    assert big <= small


@given(shapes, st.floats(2.0, 40.0), st.floats(5.0, 170.0), fingers)
def test_at_its_angle_the_finger_touches_and_before_it_never(shape, r_mm, beta0, i):
    """An object placed against the fingertip's path at ``beta0``: touched by then."""
    finger = HAND[i]
    lengths = phalanx_lengths_m(finger.length_m)
    tip = finger_points(beta0, lengths)[3]
    tx, ty = tip_direction(beta0, lengths)
    section = r_mm * 1e-3
    lx, ly = tip[0] + tx * (finger.pad_m + section), tip[1] + ty * (finger.pad_m + section)
    bx, by, bz = finger.base_m
    centre = (bx + lx, by + (-ly if finger.mirrored else ly))
    radius = section if shape == "cylinder" else math.hypot(section, bz)
    obj = GraspObject(shape, radius, centre)
    got = _angle_or_error(obj, i)
    assume(not (isinstance(got, GraspError) and got.kind == "overlap"))
    assert not isinstance(got, GraspError), got
    assert got <= beta0 + 1e-6
    c, rad = finger_frame_circle(obj, finger)
    assert math.isclose(rad, section, rel_tol=1e-9)

    def gap(beta):  # the pad's distance to the outline, densely sampled along each phalanx
        pts = finger_points(beta, lengths)
        d = min(
            math.dist(c, (a[0] + (b[0] - a[0]) * t / 400, a[1] + (b[1] - a[1]) * t / 400))
            for a, b in zip(pts, pts[1:], strict=False)
            for t in range(401)
        )
        return d - finger.pad_m - rad

    assert gap(got) <= 1e-4  # touching (to the sampling's 0.1 mm)
    for k in range(20):  # and nowhere before
        assert gap(got * k / 20) > 0


def test_fingers_of_different_length_and_place_arrive_at_different_angles():
    angles = surface_angles_deg(parse_object("cylinder:25"), 5)
    assert len(set(round(a, 3) for a in angles)) == 5
    assert all(0 < a < 90 for a in angles)


def test_a_sphere_reaches_the_outer_fingers_later_than_a_cylinder_of_its_radius():
    cyl = surface_angles_deg(parse_object("cylinder:35"), 4)
    sph = surface_angles_deg(parse_object("sphere:35"), 4)
    assert all(s > c for s, c in zip(sph, cyl, strict=True))  # a smaller section off-centre


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("cylinder:5", "finger 5 (thumb) cannot reach the object cylinder:5@30,-50"),
        ("cylinder:60", "overlaps finger 1 (index) when it is straight (beta 0)"),
        ("sphere:10", "finger 1 (index) is beside the object sphere:10@30,-50"),
        ("cylinder:20@400,0", "finger 1 (index) cannot reach"),
    ],
)
def test_an_object_the_hand_cannot_grasp_names_the_finger(text, message):
    with pytest.raises(GraspError) as exc:
        surface_angles_deg(parse_object(text), 5)
    assert message in str(exc.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("cube:3", "shape 'cube' is not one of cylinder, sphere"),
        ("cylinder", "is not SHAPE:R_MM[@X,Y]"),
        ("cylinder:abc", "radius 'abc' is not a number"),
        ("cylinder:inf", "radius 'inf' is not a finite number"),
        ("cylinder:0.5", "radius 0.5 mm is out of range 1..300 mm"),
        ("sphere:30@1", "centre '1' is not X,Y (mm)"),
        ("sphere:30@1,nan", "centre Y 'nan' is not a finite number"),
        ("sphere:30@600,0", "centre X 600 mm is out of range ±500 mm"),
    ],
)
def test_bad_object_text_is_one_line_naming_the_flag(text, message):
    with pytest.raises(ValueError) as exc:
        parse_object(text)
    assert str(exc.value).startswith("--object") and message in str(exc.value)


def test_parse_object_reads_shape_radius_and_centre():
    assert parse_object("Sphere: 35 @ 40,-60") == GraspObject("sphere", 0.035, (0.04, -0.06))
    assert parse_object("cylinder:30").centre_m == (0.03, -0.05)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--object", "cube:3"], "--object: shape 'cube'"),
        (["--object", "sphere:10"], "is beside the object"),
        (["--object", "cylinder:25", "--surfaces", "1,2"], "exclude each other"),
        (["--object", "cylinder:25", "--surface", "50"], "drop it when --object"),
        (["--fingers", "3", "--surfaces", "1,2"], "--fingers 3 but --surfaces gives 2"),
        (["--fingers", "0"], "--fingers must be a whole number 1..5"),
        (["--fingers", "x"], "argument --fingers: invalid int value"),
        (["--surfaces", "40,x"], "finger 2's angle 'x' is not a number"),
    ],
)
def test_bad_hand_flags_exit_2_with_one_line(capsys, argv, message):
    assert cli.main(["--port", "x", "--no-window", *argv]) == ExitCode.CONFIG
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_one_object_sets_the_first_n_fingers_or_follows_every_count():
    args = cli.build_parser().parse_args(["--port", "x", "--object", "cylinder:30"])
    plan = cli.resolve_hand_plan(args, cli.resolve_settings(args))
    assert plan.fingers is None and len(plan.surfaces) == 5
    want = surface_angles_deg(parse_object("cylinder:30"), 3)
    assert [s.position_deg for s in plan.surfaces_for(3)] == list(want)
    args = cli.build_parser().parse_args(
        ["--port", "x", "--object", "cylinder:30", "--fingers", "2"]
    )
    plan = cli.resolve_hand_plan(args, cli.resolve_settings(args))
    assert plan.fingers == 2 and [s.position_deg for s in plan.surfaces] == list(want[:2])


# -- the menu ------------------------------------------------------------------------------


class _Script:
    def __init__(self, *answers):
        self.answers, self.said = list(answers), []

    def ask(self, prompt):
        if not self.answers:
            raise EOFError
        return self.answers.pop(0)

    def say(self, text):
        self.said.append(text)


def _menu_hand(argv, *answers):
    from vr_pc.menu import ask_hand

    args = cli.build_parser().parse_args(["--port", "x", *argv])
    settings = cli.resolve_settings(args)
    sc = _Script(*answers)
    plan = ask_hand("60,60,60", lambda t: cli.resolve_hand_plan(args, settings, t), ask=sc.ask,
                    say=sc.say)  # fmt: skip
    return plan, sc.said


def test_the_menu_takes_per_finger_surfaces_or_one_object_and_asks_again_on_errors():
    plan, said = _menu_hand(["--fingers", "3"], "40,x", "cylinder:60", "40,50", "40,55:71.42,60")
    assert [s.position_deg for s in plan.surfaces] == [40, 55, 60]
    assert plan.surfaces[1].stiffness_n_per_m == 71.42
    errors = [t for t in said if t.startswith("  ")]
    assert "finger 2's angle 'x' is not a number" in errors[0]
    assert "overlaps finger 1 (index) when it is straight" in errors[1]
    assert "--fingers 3 but --surfaces gives 2" in errors[2]
    plan, _ = _menu_hand([], "sphere:35")
    assert plan.fingers is None and plan.source == "--object sphere:35@30,-50"
    plan, _ = _menu_hand(["--fingers", "3"], "")  # Enter keeps the default
    assert [s.position_deg for s in plan.surfaces] == [60, 60, 60]


def test_the_menu_aborts_at_end_of_input():
    from vr_pc.menu import MenuAborted

    with pytest.raises(MenuAborted, match="asking for the hand"):
        _menu_hand(["--fingers", "2"], "x")
