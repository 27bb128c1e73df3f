"""The hand view: N fingers side by side, each with its surface, checked as shapes and pixels.

The pixel tests render with real pyglet under headless EGL (and one under
Xvfb), in a child process, and read the PNG back.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

import protocol
from shared.link import open_link
from vr_pc import hand_scene as hs
from vr_pc import shapes as sh
from vr_pc.contact_model import ContactModel, ContactParams, Surface
from vr_pc.finger_geometry import finger_points, phalanx_lengths_m, stiffness_color
from vr_pc.grasp import HAND, finger_frame_circle, parse_object, surface_angles_deg

OBJ = parse_object("cylinder:25")
ANGLES = surface_angles_deg(OBJ, 5)
#: fingers 2 and 4 pressed 3 deg into the object, the others 15 deg short of it
BETAS = tuple(round(a) + (3 if i % 2 else -15) for i, a in enumerate(ANGLES))
LAYOUT = hs.HandLayout(900, 600, 5)


def _fingers(betas=BETAS, n=5):
    out = []
    for i in range(n):
        s = Surface(ANGLES[i], 7142, 0)
        st = ContactModel(s, ContactParams()).update(betas[i], 0.0)
        out.append(hs.HandFinger(s, st, None, "hold", finger_frame_circle(OBJ, HAND[i]), HAND[i]))
    return out


def _tip_px(i, beta):
    return LAYOUT.to_px(i, finger_points(beta, phalanx_lengths_m(HAND[i].length_m))[3])


def _inside_object_px(i):
    """A point of finger i's object disc the finger never covers: below its centre."""
    (cx, cy), r = finger_frame_circle(OBJ, HAND[i])
    return LAYOUT.to_px(i, (cx, cy - 0.6 * r))


# -- shapes (no GL) ----------------------------------------------------------------------


def test_hud_lines_say_beta_code_force_and_mode_per_finger():
    f = _fingers()
    assert hs.hud_lines(2, f[1]) == (
        "2 middle",
        f"beta {BETAS[1]} deg   s {ANGLES[1]:.1f} deg",
        "sent 151: F 100 %",
        "force 100 %  SAT",
        "mode hold",
    )
    st = f[0].state
    assert st.command.alpha_deg == 15  # 59.3 - 44
    assert hs.hud_lines(1, f[0])[2:] == (
        f"sent {st.reply_byte}: alpha 15 deg",
        "force 0 %",
        "mode hold",
    )
    empty = hs.HandFinger(Surface(40, 1, 0))
    assert hs.hud_lines(1, empty)[1:] == ("beta -   s 40.0 deg", "sent -", "force -", "mode -")


def test_each_column_draws_its_finger_its_object_and_its_hud():
    layers = hs.build_hand_frame(hs.HandFrame(_fingers(), ContactParams()), LAYOUT)
    flat = [s for layer in layers for s in layer]
    texts = [s.text for s in flat if isinstance(s, sh.Text)]
    for i in range(5):
        assert f"{i + 1} {HAND[i].name}" in texts
        assert f"beta {BETAS[i]} deg   s {ANGLES[i]:.1f} deg" in texts
        tip = _tip_px(i, BETAS[i])
        want = sh.TIP_CONTACT if i % 2 else sh.TIP_FREE
        assert any(
            isinstance(s, sh.Circle) and s.color == want and s.center == pytest.approx(tip)
            for s in layers[hs.LAYER_TIP]
        ), i
        (c, r) = finger_frame_circle(OBJ, HAND[i])
        disc = [s for s in layers[hs.LAYER_UNDER] if isinstance(s, sh.Circle)]
        assert any(
            s.center == pytest.approx(LAYOUT.to_px(i, c))
            and s.radius == pytest.approx(r * LAYOUT.pixels_per_m)
            for s in disc
        ), i
    # columns side by side, not overlapping
    rects = [LAYOUT.column_rect(i) for i in range(5)]
    for a, b in zip(rects, rects[1:], strict=False):
        assert a[0] + a[2] < b[0]


def test_without_an_object_each_finger_gets_its_slab():
    fingers = [hs.HandFinger(Surface(40 + 10 * i, 7142, 0), layout=HAND[i]) for i in range(3)]
    layers = hs.build_hand_frame(hs.HandFrame(fingers, ContactParams()), hs.HandLayout(900, 600, 3))
    slabs = [s for s in layers[hs.LAYER_UNDER] if isinstance(s, sh.Polygon)]
    assert len(slabs) == 3


def test_a_layout_for_another_count_is_refused():
    with pytest.raises(ValueError, match="5 columns for 3 fingers"):
        hs.build_hand_frame(hs.HandFrame(_fingers(n=3), ContactParams()), LAYOUT)


# -- pixels ------------------------------------------------------------------------------

RENDER = r"""
import json, sys
sys.path.insert(0, sys.argv[3])
from test_vr_hand_view import _fingers
from vr_pc import hand_scene as hs
from vr_pc.contact_model import ContactParams
from vr_pc.view import Window
win = Window(900, 600, headless=json.loads(sys.argv[2]))
win.draw(hs.build_hand_frame(hs.HandFrame(_fingers(), ContactParams()), hs.HandLayout(900, 600, 5)))
win.save_png(sys.argv[1])
win.close()
"""


def _check_pixels(vrkit, path, betas=BETAS):
    png = vrkit.read_png(path)
    assert (png.width, png.height) == (900, 600)
    for i in range(5):
        want = sh.TIP_CONTACT if betas[i] > ANGLES[i] else sh.TIP_FREE
        tip = _tip_px(i, betas[i])
        assert vrkit.close_to(png.rgb(*tip), want), (i, png.rgb(*tip))
        inside = _inside_object_px(i)
        assert vrkit.close_to(png.rgb(*inside), stiffness_color(7142)), (i, png.rgb(*inside))
    # the gaps between the columns stay background
    for i in range(1, 5):
        x = 5.0 + i * LAYOUT.column_w
        assert vrkit.close_to(png.rgb(x, 300), sh.BACKGROUND), i
    return png


def _render(vrkit, tmp_path, headless, env=None):
    path = tmp_path / "hand.png"
    res = subprocess.run(
        [sys.executable, "-c", RENDER, str(path), json.dumps(headless),
         str(vrkit.REPO / "tests" / "vr_pc")],
        capture_output=True, text=True, timeout=60,
        env={**os.environ, "PYTHONPATH": str(vrkit.REPO), **(env or {})},
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    return path


@pytest.mark.gl
def test_five_finger_grasp_headless_pixels(tmp_path, vrkit):
    path = _render(vrkit, tmp_path, True)
    _check_pixels(vrkit, path)
    vrkit.keep_screenshot(path, "vr_pc_hand_grasp5.png")


@pytest.mark.gl
def test_five_finger_grasp_under_xvfb(tmp_path, vrkit, xvfb_display):
    _check_pixels(vrkit, _render(vrkit, tmp_path, False, {"DISPLAY": xvfb_display}))


# -- the program ---------------------------------------------------------------------------


@pytest.mark.integration
@pytest.mark.gl
def test_vr_pc_draws_the_hand_a_framed_haptic_pc_reports(socat_pair, spawn, vrkit, tmp_path):
    a, b = socat_pair
    shot = tmp_path / "shot.png"
    vr = spawn(
        [*vrkit.VR, "--port", a, "--object", "cylinder:25", "--damping", "0", "--headless",
         "--screenshot", str(shot), "--screenshot-every", "0.3"],
        name="vr",
    )  # fmt: skip
    vr.wait_for_line("READY", timeout_s=30)
    link = open_link(b)
    conn = protocol.HapticConnection(fingers=5, coding="decaff-a")
    try:
        deadline = time.monotonic() + 10
        while not conn.fingers_settled:
            assert time.monotonic() < deadline, "no finger-count answer"
            if conn.state is not protocol.ConnectionState.OPEN:
                link.send_bytes(conn.hello(time.monotonic()))
            conn.receive_data(link.receive(0.1), time.monotonic())
        assert conn.fingers == 5
        link.send_bytes(conn.send_frame(BETAS, time.monotonic()))
        replies = []
        while not replies:
            assert time.monotonic() < deadline, "no reply frame"
            events = conn.receive_data(link.receive(0.1), time.monotonic())
            replies += [e for e in events if isinstance(e, protocol.FrameReply)]
        want = tuple(
            ContactModel(Surface(ANGLES[i], 7142, 0), ContactParams()).update(BETAS[i], 0).command
            for i in range(5)
        )
        assert replies[0].commands == want
        vrkit.wait_for_file(shot, child=vr)
        first = shot.stat().st_mtime_ns
        while shot.stat().st_mtime_ns == first:  # a frame drawn after the whole reply
            assert time.monotonic() < deadline + 10, "the screenshot was never rewritten"
            time.sleep(0.05)
    finally:
        link.close()
    _check_pixels(vrkit, shot)
    vr.stop()
