"""The mechanism view's pure frame building: projections, clipping, zone, HUD, bad input."""

import math
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import zones
from vr_pc import mechanism_pose as mp
from vr_pc import mechanism_scene as ms
from vr_pc import shapes as sh

LAYOUT = ms.ViewLayout()


def _frame(mech="3p", pose=None, zone=None, surfaces=None, codes=()):
    spec = mp.default_spec(mech)
    pose = spec.default_pose if pose is None else pose
    chain = mp.chain_m(mech, pose)
    surfaces = spec.surfaces if surfaces is None else surfaces
    return ms.MechanismFrame(
        mech, surfaces, chain, mp.readings(mech, pose), mp.precontact_m(surfaces, chain[-1]),
        spec.view_lo_m, spec.view_hi_m, zone=zone, codes=codes,
    )  # fmt: skip


def _set(points, nd=9):
    return {(round(u, nd), round(v, nd)) for u, v in points}


# -- projection ----------------------------------------------------------------------


def test_known_points_project_to_known_pixels():
    # the layout: panels 428 px square at (62, 174) and (562, 174); a 100 mm cube fills them
    top, side = ms.projections((0.0, 0.0, 0.0), (0.1, 0.1, 0.1), LAYOUT)
    assert top.rect == (62.0, 174.0, 428.0, 428.0) and side.rect == (562.0, 174.0, 428.0, 428.0)
    assert top.px_per_m == side.px_per_m == pytest.approx(4280.0)
    p = (0.05, 0.025, 0.07)
    assert top.to_px(p) == pytest.approx((62 + 214.0, 174 + 107.0))
    assert side.to_px(p) == pytest.approx((562 + 214.0, 174 + 299.6))
    assert top.to_px((0.0, 0.0, 0.5)) == pytest.approx((62.0, 174.0))  # depth dropped
    assert side.to_px((0.1, 0.7, 0.1)) == pytest.approx((990.0, 602.0))


def test_one_scale_for_both_views_and_a_short_span_is_centred():
    top, side = ms.projections((0.0, 0.0, -0.05), (0.2, 0.1, 0.05), LAYOUT)
    assert top.px_per_m == side.px_per_m == pytest.approx(2140.0)  # x's 200 mm sets it
    assert top.to_px((0.0, 0.0, 0.0)) == pytest.approx((62.0, 174.0 + (428 - 214) / 2))
    assert side.to_px((0.0, 0.0, 0.0)) == pytest.approx((562.0, 174.0 + 214.0))
    # x lines up: the same x at the same offset in both panels
    assert top.to_px((0.13, 0, 0))[0] - 62 == pytest.approx(side.to_px((0.13, 0, 0))[0] - 562)


def test_tick_steps_are_1_2_5():
    assert ms.tick_step_mm(320) == 50
    assert ms.tick_step_mm(140) == 20
    assert ms.tick_step_mm(200) == 50
    assert ms.tick_step_mm(8) == 1
    assert ms.tick_step_mm(0.5) == pytest.approx(0.1)


def test_axes_carry_mm_tick_labels_and_names():
    layers = ms.build_mechanism_frame(_frame("rrr"), LAYOUT)
    texts = {s.text for s in ms.flatten(layers) if isinstance(s, sh.Text)}
    # rrr view: x -20..300 mm, y -160..160, z -120..200: 50 mm ticks
    assert {"0", "50", "100", "150", "200", "250", "300", "-150", "-100"} <= texts
    assert {"x (mm)", "y (mm)", "z (mm)"} <= texts


# -- clipping ----------------------------------------------------------------------


def test_a_wall_is_clipped_to_the_view_box_on_its_solid_side():
    spec = mp.default_spec("rrr")
    top, side = ms.projections(spec.view_lo_m, spec.view_hi_m, LAYOUT)
    wall = zones.Plane((0.24, 0.0, 0.0), (-1.0, 0.0, 0.0))  # solid at x > 240 mm
    assert _set(ms.plane_section_m(wall, top, 0.0)) == _set(
        [(0.24, -0.16), (0.30, -0.16), (0.30, 0.16), (0.24, 0.16)]
    )
    assert _set(ms.plane_section_m(wall, side, 0.0)) == _set(
        [(0.24, -0.12), (0.30, -0.12), (0.30, 0.20), (0.24, 0.20)]
    )
    a, b = ms.face_segment_m(wall, top, 0.0)
    assert _set([a, b]) == _set([(0.24, -0.16), (0.24, 0.16)])
    # in the frame: the solid polygon's pixels and the face's, at the view's edges
    shapes = ms.flatten(ms.build_mechanism_frame(_frame("rrr"), LAYOUT))
    x0, y0, x1, y1 = top.box_px
    fx = top.to_px((0.24, 0.0, 0.0))[0]
    faces = [s for s in shapes if isinstance(s, sh.Segment) and s.color == sh.SURFACE_FACE]
    assert any(_set([f.start, f.end], 6) == _set([(fx, y0), (fx, y1)], 6) for f in faces)
    polys = [s for s in shapes if isinstance(s, sh.Polygon) and s.color == sh.RIGID]
    assert any(
        _set(p.points, 6) == _set([(fx, y0), (x1, y0), (x1, y1), (fx, y1)], 6) for p in polys
    )


def test_an_oblique_plane_is_cut_where_it_crosses_the_view_edges():
    top, _ = ms.projections((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), LAYOUT)
    plane = zones.Plane((0.0, 0.0, 0.0), (1.0, 1.0, 0.0))  # solid where x + y < 0
    assert _set(ms.plane_section_m(plane, top, 0.3)) == _set([(-1, -1), (1, -1), (-1, 1)])
    assert _set(ms.face_segment_m(plane, top, 0.3)) == _set([(1, -1), (-1, 1)])
    # tilted out of the view plane: the section moves with the depth
    tilted = zones.Plane((0.0, 0.0, 0.0), (1.0, 0.0, 1.0))  # solid where x < -z
    sect = ms.plane_section_m(tilted, top, 0.5)
    assert _set(sect) == _set([(-1, -1), (-0.5, -1), (-0.5, 1), (-1, 1)])
    # a plane wholly off the box: nothing, and no face
    far = zones.Plane((5.0, 0.0, 0.0), (-1.0, 0.0, 0.0))
    assert ms.plane_section_m(far, top, 0.0) == [] and ms.face_segment_m(far, top, 0.0) is None


def test_a_plane_facing_the_view_is_all_or_nothing_by_the_section_depth():
    top, _ = ms.projections((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), LAYOUT)
    floor = zones.Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))  # solid below z = 0
    assert _set(ms.plane_section_m(floor, top, -0.1)) == _set([(-1, -1), (1, -1), (1, 1), (-1, 1)])
    assert ms.plane_section_m(floor, top, 0.1) == []
    assert ms.face_segment_m(floor, top, -0.1) is None  # parallel to the view: no face line


def test_a_box_is_filled_where_the_section_cuts_it_and_outlined_where_it_does_not():
    frame = _frame("3p")  # box z -30..10 mm contains the tip's z = 0; y 23..47 mm not 5
    top, side = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    shapes = ms.flatten(ms.build_mechanism_frame(frame, LAYOUT))
    box = frame.surfaces[1]
    (tx0, ty0), (tx1, ty1) = top.to_px(box.lo), top.to_px(box.hi)
    rects = [s for s in shapes if isinstance(s, sh.Rect) and s.color == sh.RIGID]
    assert len(rects) == 1
    r = rects[0]
    assert (r.x, r.y, r.x + r.width, r.y + r.height) == pytest.approx((tx0, ty0, tx1, ty1))
    behind = [s for s in shapes if isinstance(s, sh.Segment) and s.color == ms.BOX_BEHIND]
    assert len(behind) == 4
    sx0, sx1 = side.to_px(box.lo)[0], side.to_px(box.hi)[0]
    assert all(sx0 - 1e-9 <= x <= sx1 + 1e-9 for s in behind for x in (s.start[0], s.end[0]))


# -- zone, tip, arrow ---------------------------------------------------------------


def _zone_colours(frame):
    shapes = ms.flatten(ms.build_mechanism_frame(frame, LAYOUT))
    segs = [s for s in shapes if isinstance(s, sh.Segment)]
    return (
        sum(s.color == ms.ZONE_HIT for s in segs),
        sum(s.color == ms.ZONE_CLEAR for s in segs),
    )


def test_a_hit_zone_is_drawn_in_the_hit_colour():
    # 3p default: the wall is 15 mm ahead (+x), the box 20 mm to the left and up
    for zone, hit in (
        (ms.SphereZone(0.020), True),
        (ms.SphereZone(0.010), False),
        (ms.CubeZone((0.016, 0.001, 0.001)), True),
        (ms.CubeZone((0.014, 0.014, 0.014)), False),
    ):
        frame = _frame("3p", zone=zone)
        assert ms.zone_hit(frame) is hit
        n_hit, n_clear = _zone_colours(frame)
        assert (n_hit > 0, n_clear > 0) == (hit, not hit), zone
    assert _zone_colours(_frame("3p", zone=None)) == (0, 0)


def test_the_cube_zone_is_a_rectangle_about_the_tip_in_each_view():
    frame = _frame("3p", zone=ms.CubeZone((0.01, 0.005, 0.008)))
    top, side = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    segs = [
        s for s in ms.flatten(ms.build_mechanism_frame(frame, LAYOUT))
        if isinstance(s, sh.Segment) and s.color == ms.ZONE_CLEAR
    ]  # fmt: skip
    assert len(segs) == 8
    tip = frame.tip_m
    for view, hv in ((top, 0.005), (side, 0.008)):
        corners = _set(
            [view.uv_to_px(view.uv(tip)[0] + du * 0.01, view.uv(tip)[1] + dv * hv)
             for du in (-1, 1) for dv in (-1, 1)], 6,
        )  # fmt: skip
        ends = _set([p for s in segs for p in (s.start, s.end)], 6)
        assert corners <= ends


def test_tip_dot_and_arrow_follow_the_tip_and_pre_contact():
    frame = _frame("3p")
    top, side = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    shapes = ms.flatten(ms.build_mechanism_frame(frame, LAYOUT))
    tips = [s for s in shapes if isinstance(s, sh.Circle) and s.color == sh.TIP_FREE]
    assert _set([t.center for t in tips], 6) == _set(
        [top.to_px(frame.tip_m), side.to_px(frame.tip_m)], 6
    )
    arrows = [s for s in shapes if isinstance(s, sh.Segment) and s.color == ms.ARROW]
    end = tuple(t + d for t, d in zip(frame.tip_m, frame.precontact_m, strict=True))
    assert frame.precontact_m == pytest.approx((0.015, 0.0, 0.0))
    assert _set([a.end for a in arrows], 6) == _set([top.to_px(end), side.to_px(end)], 6)
    # inside the wall: the tip turns the contact colour, the HUD says the penetration
    inside = _frame("3p", pose=(0.045, 0.005, 0.0))
    shapes = ms.flatten(ms.build_mechanism_frame(inside, LAYOUT))
    assert sum(isinstance(s, sh.Circle) and s.color == sh.TIP_CONTACT for s in shapes) == 2
    assert not any(isinstance(s, sh.Circle) and s.color == sh.TIP_FREE for s in shapes)


def test_rrr_links_and_joints_are_drawn_from_the_forward_kinematics():
    frame = _frame("rrr")
    top, _ = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    shapes = ms.flatten(ms.build_mechanism_frame(frame, LAYOUT))
    links = [s for s in shapes if isinstance(s, sh.Segment) and s.color == ms.LINK]
    assert len(links) == 4  # two links, two views
    shoulder, elbow, tip = frame.chain_m
    assert math.dist(elbow, shoulder) == pytest.approx(0.14)
    assert math.dist(tip, elbow) == pytest.approx(0.14)
    assert _set([links[0].start, links[0].end, links[1].end], 6) == _set(
        [top.to_px(shoulder), top.to_px(elbow), top.to_px(tip)], 6
    )
    assert sum(isinstance(s, sh.Circle) and s.color == sh.JOINT for s in shapes) == 2


def test_a_segment_leaving_the_view_is_cut_at_its_edge():
    # a prismatic pointer far out: the arrow toward the box leaves the view box
    frame = _frame("prismatic", pose=(0.06,))
    top, _ = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    x0, y0, x1, y1 = top.box_px
    for s in ms.flatten(ms.build_mechanism_frame(frame, LAYOUT)):
        if isinstance(s, sh.Segment) and s.color in (ms.ARROW, ms.ZONE_CLEAR, ms.ZONE_HIT):
            for x, y in (s.start, s.end):
                assert x0 - 1e-6 <= x <= x1 + 1e-6 or 562 - 1e-6 <= x <= 990 + 1e-6
                assert y0 - 1e-6 <= y <= y1 + 1e-6


# -- HUD ------------------------------------------------------------------------------


def test_hud_gives_distance_joints_codes_and_zone_in_mm_and_deg():
    frame = _frame("rrr", codes=(12, None, 7), zone=ms.SphereZone(0.02))
    lines = [t for t, _ in ms.hud_lines(frame, True)]
    assert lines[0].startswith("rrr: tip (227.0, 82.6, 21.1) mm")
    assert "nearest surface plane 1 at 13.0 mm" in lines[0]
    assert "beta1 35.0 deg [code 12]" in lines[1] and "beta2 -25.0 deg [code -]" in lines[1]
    assert "beta3 20.0 deg [code 7]" in lines[1]
    assert lines[2] == "pre-contact (dx, dy, dz) = (13.0, 0.0, 0.0) mm, |d| = 13.0 mm"
    assert lines[3] == "DECAFF-B zone: sphere r = 20.0 mm: HIT"
    inside = ms.hud_lines(_frame("3p", pose=(0.045, 0.005, 0.0), zone=ms.CubeZone((0.01,) * 3)),
                          True)  # fmt: skip
    assert "penetration 5.0 mm into plane 1" in inside[0][0] and inside[0][1] == sh.BAD
    assert inside[1][0] == "joints: x 45.0 mm [code -]   y 5.0 mm [code -]   z 0.0 mm [code -]"
    assert inside[3][0] == "DECAFF-B zone: cube (2dx, 2dy, 2dz) = 20.0 x 20.0 x 20.0 mm: HIT"
    near_box = _frame("3p", pose=(-0.02, 0.0, -0.01))
    assert "nearest surface box 1 at 23.0 mm" in ms.hud_lines(near_box, False)[0][0]
    far = _frame("3p", pose=(0.1, 0.0, 0.0))
    assert ms.hud_lines(far, False)[0][0].startswith(
        "3p: tip (100.0, 0.0, 0.0) mm (outside the view)"
    )
    assert "outside" not in ms.hud_lines(near_box, False)[0][0]
    none = _frame("3p", surfaces=())
    assert ms.hud_lines(none, False)[0][0].endswith("no surfaces")
    assert ms.hud_lines(none, False)[3] == ("zone: none", sh.DIM)


# -- any pose: finite, inside the window ------------------------------------------------


def _pose(mech):
    spec = mp.default_spec(mech)
    return st.tuples(*[
        st.floats(r.lo, r.hi).map(lambda x, u=u: x * 1e-3 if u == "m" else math.radians(x))
        for r, u in zip(spec.edge_ranges, spec.units, strict=True)
    ])  # fmt: skip


ZONES = st.one_of(
    st.none(),
    st.floats(0, 0.5).map(ms.SphereZone),
    st.tuples(st.floats(0, 0.5), st.floats(0, 0.5), st.floats(0, 0.5)).map(ms.CubeZone),
)


@settings(max_examples=60, deadline=None)
@given(
    data=st.data(),
    mech=st.sampled_from(mp.MECHANISMS),
    zone=ZONES,
)
def test_any_pose_builds_a_finite_frame_inside_the_window(data, mech, zone):
    pose = data.draw(_pose(mech))
    frame = _frame(mech, pose=pose, zone=zone)
    for s in ms.flatten(ms.build_mechanism_frame(frame, LAYOUT)):
        if isinstance(s, sh.Text):
            pts = [(s.x, s.y)]
        elif isinstance(s, sh.Segment):
            pts = [s.start, s.end]
        elif isinstance(s, sh.Circle):
            pts = [s.center]
        elif isinstance(s, sh.Polygon):
            pts = list(s.points)
        else:
            pts = [(s.x, s.y), (s.x + s.width, s.y + s.height)]
        for x, y in pts:
            assert math.isfinite(x) and math.isfinite(y), s
            assert -1e-6 <= x <= LAYOUT.width + 1e-6 and -1e-6 <= y <= LAYOUT.height + 1e-6, s


# -- bad input ------------------------------------------------------------------------


def test_non_finite_input_is_a_value_error_naming_it():
    good = _frame("rrr")
    nan, inf = math.nan, math.inf
    cases = {
        "chain_m[1]": dict(chain_m=(good.chain_m[0], (nan, 0.0, 0.0), good.chain_m[2])),
        "precontact_m": dict(precontact_m=(0.0, inf, 0.0)),
        "view_lo_m": dict(view_lo_m=(nan, 0.0, 0.0)),
        "view_hi_m must exceed": dict(view_hi_m=good.view_lo_m),
        "chain_m needs": dict(chain_m=()),
        "codes": dict(codes=(1, 2)),
        "a code is a byte": dict(codes=(1, 256, None)),
    }
    fields = {f: getattr(good, f) for f in good.__slots__}
    for needle, change in cases.items():
        with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
            ms.MechanismFrame(**{**fields, **change})
    with pytest.raises(ValueError, match="CubeZone.half_m"):
        ms.CubeZone((0.01, nan, 0.01))
    with pytest.raises(ValueError, match="CubeZone.half_m"):
        ms.CubeZone((0.01, -0.01, 0.01))
    with pytest.raises(ValueError, match="SphereZone.radius_m"):
        ms.SphereZone(inf)
    with pytest.raises(ValueError, match="joint beta2"):
        mp.chain_m("rrr", (0.1, nan, 0.0))
    with pytest.raises(ValueError, match="joint beta1"):
        mp.JointReading("beta1", inf, "rad")
    with pytest.raises(ValueError, match="mechanism must be one of"):
        mp.chain_m("scara", (0.0,))
    with pytest.raises(ValueError, match="3p has 3 joint"):
        mp.chain_m("3p", (0.0, 0.0))


def test_edge_values_are_checked_in_mm_and_deg_and_turned_to_si():
    assert mp.joints_from_display("rrr", ["35", "-25", "20"]) == pytest.approx(
        (math.radians(35), math.radians(-25), math.radians(20))
    )
    assert mp.joints_from_display("3p", ["25", "5", "0"]) == pytest.approx((0.025, 0.005, 0.0))
    with pytest.raises(
        ValueError, match=r"--pose beta2 = nan is not finite; expected -180..180 deg"
    ):
        mp.joints_from_display("rrr", ["1", "nan", "3"])
    with pytest.raises(ValueError, match=r"--pose x = 1e9 is out of range; expected -60..60 mm"):
        mp.joints_from_display("prismatic", ["1e9"])
    with pytest.raises(ValueError, match=r"--pose: revolute takes 1 value\(s\) \(theta\), got 2"):
        mp.joints_from_display("revolute", ["1", "2"])


def test_mechanism_modules_do_not_import_pyglet():
    code = (
        "import sys, vr_pc.mechanism_scene, vr_pc.mechanism_pose, vr_pc.mechanism_view;"
        " bad = [m for m in sys.modules if m.startswith('pyglet')]; print(bad);"
        " sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={})
    assert res.returncode == 0, res.stdout + res.stderr


FAR = st.floats(-1e6, 1e6)
UNIT = st.floats(-1.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(
    chain=st.lists(st.tuples(FAR, FAR, FAR), min_size=1, max_size=4),
    normals=st.lists(
        st.tuples(UNIT, UNIT, UNIT).filter(lambda n: math.hypot(*n) > 1e-3), max_size=3
    ),
    points=st.lists(st.tuples(FAR, FAR, FAR), min_size=3, max_size=3),
    zone=st.one_of(ZONES, st.floats(0, 1e3).map(ms.SphereZone)),
)
def test_arbitrary_scenes_and_far_away_chains_stay_finite_and_in_the_window(
    chain, normals, points, zone
):
    surfaces = tuple(zones.Plane(p, n) for p, n in zip(points, normals, strict=False))
    surfaces += (zones.Box((0.01, 0.0, 0.0), (0.01, 0.02, 0.03)),)
    frame = ms.MechanismFrame(
        "rrr", surfaces, tuple(chain), (), mp.precontact_m(surfaces, chain[-1]),
        (-0.1, -0.1, -0.1), (0.1, 0.1, 0.1), zone=zone,
    )  # fmt: skip
    for s in ms.flatten(ms.build_mechanism_frame(frame, LAYOUT)):
        pts = (
            [s.start, s.end] if isinstance(s, sh.Segment)
            else list(s.points) if isinstance(s, sh.Polygon)
            else [s.center] if isinstance(s, sh.Circle)
            else [(s.x, s.y)]
        )  # fmt: skip
        for x, y in pts:
            assert math.isfinite(x) and math.isfinite(y), s
            assert -1e-6 <= x <= LAYOUT.width + 1e-6 and -1e-6 <= y <= LAYOUT.height + 1e-6, s


def test_the_drawn_revolute_lever_and_rrr_links_are_the_simulations():
    from simulation.mechanisms.bilateral import LEVER_M

    assert mp.LEVER_M == LEVER_M
    base, tip = mp.chain_m("revolute", (math.radians(30),))
    assert base == (0.0, 0.0, 0.0)
    assert tip == pytest.approx((LEVER_M * math.cos(math.radians(30)), LEVER_M * 0.5, 0.0))
    assert mp.chain_m("3p", (0.01, -0.02, 0.03)) == ((0.01, -0.02, 0.03),)
    assert mp.chain_m("prismatic", (-0.01,)) == ((-0.01, 0.0, 0.0),)
