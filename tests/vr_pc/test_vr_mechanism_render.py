"""The mechanism view rendered by ``python -m vr_pc.mechanism_view`` (a real process, real
GL: headless EGL and Xvfb), checked pixel by pixel against the pure frame builder.

One PNG of each mechanism is copied to out/screenshots/ so it can be cited.
"""

import math
import os
import subprocess
import sys

import pytest

from vr_pc import mechanism_pose as mp
from vr_pc import mechanism_scene as ms
from vr_pc import shapes as sh
from vr_pc.mechanism_view import frame_for

pytestmark = pytest.mark.gl

LAYOUT = ms.ViewLayout()
VIEW = [sys.executable, "-m", "vr_pc.mechanism_view"]


def _run(vrkit, args, env=None):
    return subprocess.run(
        [*VIEW, *args], capture_output=True, text=True, timeout=60,
        env={**os.environ, "PYTHONPATH": str(vrkit.REPO), **(env or {})},
    )  # fmt: skip


def _near(vrkit, png, x, y, colour, tol=12, reach=1):
    """``colour`` at (x, y) or a pixel next to it (a 2-px line lands on one of two rows)."""
    return any(
        vrkit.close_to(png.rgb(x + dx, y + dy), colour, tol=tol)
        for dx in range(-reach, reach + 1)
        for dy in range(-reach, reach + 1)
    )


def _wall_sides(frame, view):
    """Pixels 12 px either side of the wall's face, at its middle: (solid, free)."""
    wall = frame.surfaces[0]
    depth = frame.tip_m[view.depth_axis]
    (a, b) = ms.face_segment_m(wall, view, depth)
    mid = view.uv_to_px((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    nu, nv = wall.normal[view.axes[0]], wall.normal[view.axes[1]]
    n = math.hypot(nu, nv)
    nu, nv = nu / n, nv / n
    return (mid[0] - 12 * nu, mid[1] - 12 * nv), (mid[0] + 12 * nu, mid[1] + 12 * nv)


@pytest.mark.parametrize("mech", mp.MECHANISMS)
def test_each_mechanism_renders_headless_where_the_builder_says(mech, tmp_path, vrkit):
    path = tmp_path / f"{mech}.png"
    res = _run(vrkit, ["--mechanism", mech, "--screenshot", str(path)])
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == str(path)
    png = vrkit.read_png(path)
    assert (png.width, png.height) == (LAYOUT.width, LAYOUT.height)
    frame = frame_for(mech)  # the entry's defaults: cube zone, 10 mm half-sides
    assert not ms.zone_hit(frame)
    tip = frame.tip_m
    top, side = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    for view in (top, side):
        x, y = view.to_px(tip)
        assert vrkit.close_to(png.rgb(x, y), sh.TIP_FREE), (mech, view.name, png.rgb(x, y))
        assert png.alpha(x, y) == 255
        # the zone's outline: the middle of its upper edge, in the clear colour
        hv = frame.zone.half_m[view.axes[1]]
        ex, ey = view.uv_to_px(view.uv(tip)[0], view.uv(tip)[1] + hv)
        assert _near(vrkit, png, ex, ey, ms.ZONE_CLEAR), (mech, view.name)
        assert not _near(vrkit, png, ex, ey + 8, ms.ZONE_CLEAR)  # a line, not a fill
    # the wall: its colour on its solid side of the face, never on the free side
    view = top
    solid, free = _wall_sides(frame, view)
    assert vrkit.close_to(png.rgb(*solid), sh.RIGID), (mech, png.rgb(*solid))
    assert not vrkit.close_to(png.rgb(*free), sh.RIGID, tol=40), (mech, png.rgb(*free))
    # the HUD's text is drawn
    hx, hy, hw, hh = LAYOUT.hud_rect
    inked = sum(
        vrkit.close_to(png.rgb(x, y), sh.TEXT, tol=40)
        for x in range(int(hx), int(hx + hw), 2) for y in range(int(hy), int(hy + hh), 2)
    )  # fmt: skip
    assert inked > 100
    vrkit.keep_screenshot(path, f"vr_pc_mechanism_{mech}.png")


def test_a_hit_sphere_and_a_tip_inside_the_wall_render_in_their_colours(tmp_path, vrkit):
    path = tmp_path / "inside.png"
    args = ["--mechanism", "3p", "--pose", "45,5,0", "--zone", "sphere", "--zone-size", "20"]
    res = _run(vrkit, [*args, "--codes", "10,-,200", "--screenshot", str(path)])
    assert res.returncode == 0, res.stderr
    png = vrkit.read_png(path)
    frame = frame_for("3p", (0.045, 0.005, 0.0), "sphere", 0.02, (10, None, 200))
    assert ms.zone_hit(frame)
    top, side = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    for view in (top, side):
        x, y = view.to_px(frame.tip_m)
        assert vrkit.close_to(png.rgb(x, y), sh.TIP_CONTACT), png.rgb(x, y)
        # the circle's leftmost point is in free space, its rightmost inside the wall
        u, v = view.uv(frame.tip_m)
        for du in (-0.02, 0.02):
            assert _near(vrkit, png, *view.uv_to_px(u + du, v), ms.ZONE_HIT), (view.name, du)
        assert not _near(vrkit, png, *view.uv_to_px(u + 0.01, v + 0.01), ms.ZONE_HIT)
    vrkit.keep_screenshot(path, "vr_pc_mechanism_3p_inside_sphere_hit.png")


def test_the_box_is_filled_where_the_section_cuts_it(tmp_path, vrkit):
    path = tmp_path / "box.png"
    assert _run(vrkit, ["--mechanism", "3p", "--screenshot", str(path)]).returncode == 0
    png = vrkit.read_png(path)
    frame = frame_for("3p")
    box = frame.surfaces[1]
    top, side = ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT)
    # top view: the section z = 0 cuts the box (z -30..10 mm): filled
    assert vrkit.close_to(png.rgb(*top.to_px(box.center_m)), sh.RIGID)
    # side view: the section y = 5 mm misses it (y 23..47 mm): outline only
    assert not vrkit.close_to(png.rgb(*side.to_px(box.center_m)), sh.RIGID, tol=40)
    x0, _ = side.to_px(box.lo)
    _, yc = side.to_px(box.center_m)
    assert _near(vrkit, png, x0, yc, ms.BOX_BEHIND)


@pytest.mark.integration
def test_the_view_renders_under_xvfb(tmp_path, vrkit, xvfb_display):
    path = tmp_path / "rrr.png"
    res = _run(vrkit, ["--gl", "display", "--screenshot", str(path)],
               env={"DISPLAY": xvfb_display})  # fmt: skip
    assert res.returncode == 0, res.stderr
    png = vrkit.read_png(path)
    frame = frame_for("rrr")
    for view in ms.projections(frame.view_lo_m, frame.view_hi_m, LAYOUT):
        assert vrkit.close_to(png.rgb(*view.to_px(frame.tip_m)), sh.TIP_FREE)
        elbow = view.to_px(frame.chain_m[1])
        assert vrkit.close_to(png.rgb(*elbow), sh.JOINT)
    vrkit.keep_screenshot(path, "vr_pc_mechanism_rrr_xvfb.png")


# -- the command line: bad input is one line and exit 2; no display exit 5 --------------


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--pose", "1,nan,3"], "--pose beta2 = nan is not finite; expected -180..180 deg"),
        (["--pose", "1,2"], "--pose: rrr takes 3 value(s) (beta1, beta2, beta3), got 2"),
        (["--mechanism", "prismatic", "--pose", "1e9"], "--pose x = 1e9 is out of range"),
        (["--pose", "1,,3"], "--pose beta2 is empty"),
        (["--codes", "1,300,-"], "--codes = 300 is out of range"),
        (["--codes", "1"], "--codes: one per joint (3), got 1"),
        (["--zone-size", "inf"], "argument --zone-size: 'inf' is not finite"),
        (["--zone-size", "-1e308"], "argument --zone-size: '-1e308' is out of range"),
        (["--zone", "blob"], "argument --zone: invalid choice"),
        (["--mechanism", "scara"], "argument --mechanism: invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2_and_writes_nothing(args, says, tmp_path, vrkit):
    path = tmp_path / "never.png"
    res = _run(vrkit, [*args, "--screenshot", str(path)])
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], res.stderr
    assert lines[0].startswith("python -m vr_pc.mechanism_view: error:")
    assert not path.exists() and list(tmp_path.iterdir()) == []


def test_an_unwritable_screenshot_is_exit_2(tmp_path, vrkit):
    blocker = tmp_path / "file"
    blocker.write_text("")
    res = _run(vrkit, ["--screenshot", str(blocker / "x.png")])
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--screenshot" in lines[0] and "cannot be written" in lines[0]


@pytest.mark.integration
def test_no_display_is_exit_5_with_what_to_do(tmp_path, vrkit):
    res = _run(vrkit, ["--gl", "display", "--screenshot", str(tmp_path / "x.png")],
               env={"DISPLAY": ""})  # fmt: skip
    assert res.returncode == 5
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--gl headless" in lines[0] and "xvfb-run" in lines[0]
    assert not (tmp_path / "x.png").exists()


def test_help_names_the_joints_and_exit_codes(vrkit):
    res = _run(vrkit, ["--help"])
    assert res.returncode == 0
    for needle in ("--mechanism", "--pose", "--zone", "--screenshot", "rrr: beta1 -90..90 deg",
                   "exit codes: 0", "5 no", "GL display"):  # fmt: skip
        assert needle in res.stdout, needle
