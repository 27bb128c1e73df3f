"""The scene as pure data: finger geometry for known beta, surface, readouts, traces."""

import math
import subprocess
import sys

import pytest

from protocol import StatusCode
from vr_pc import display_state as ds
from vr_pc import finger_geometry as fg
from vr_pc import scene as sc
from vr_pc import shapes as sh
from vr_pc.contact_model import ContactModel, ContactParams, Surface

L = fg.phalanx_lengths_m(0.08)  # 0.040, 0.024, 0.016 m


def test_phalanx_lengths_share_the_fingertip_length():
    assert L == pytest.approx((0.040, 0.024, 0.016))
    assert sum(L) == pytest.approx(0.08)


def test_joints_share_beta_equally():
    assert fg.joint_angles_deg(90) == pytest.approx((30, 60, 90))
    assert fg.joint_angles_deg(180) == pytest.approx((60, 120, 180))


def test_straight_finger_at_beta_0():
    knuckle, pip, dip, tip = fg.finger_points(0, L)
    assert knuckle == (0.0, 0.0)
    assert pip == pytest.approx((0.040, 0.0))
    assert dip == pytest.approx((0.064, 0.0))
    assert tip == pytest.approx((0.080, 0.0))


def test_finger_at_beta_90_by_hand():
    # phalanges at 30, 60, 90 deg below the extended direction (y up, flexion toward -y)
    _, pip, dip, tip = fg.finger_points(90, L)
    assert pip == pytest.approx((0.040 * math.cos(math.radians(30)), -0.020))
    assert dip == pytest.approx((0.034641 + 0.012, -0.020 - 0.0207846), abs=1e-6)
    assert tip == pytest.approx((0.046641, -0.0567846), abs=1e-6)


def test_fully_retracted_tip_points_back_into_the_palm():
    _, _, dip, tip = fg.finger_points(180, L)
    assert tip[0] - dip[0] == pytest.approx(-0.016)  # distal phalanx points back (-x)
    assert tip[1] == pytest.approx(dip[1])


def test_tip_direction_is_the_derivative_of_the_tip_path():
    for beta in (0, 30, 60, 90, 150):
        d = fg.tip_direction(beta, L)
        a = fg.finger_points(beta - 0.01, L)[3]
        b = fg.finger_points(beta + 0.01, L)[3]
        n = math.hypot(b[0] - a[0], b[1] - a[1])
        assert d == pytest.approx(((b[0] - a[0]) / n, (b[1] - a[1]) / n), abs=1e-6)
    assert fg.tip_direction(0, L) == pytest.approx((0.0, -1.0))


def test_layout_places_the_knuckle_and_scales_the_finger():
    lay = sc.Layout(900, 600)
    f = sc.finger_px(0, ContactParams(), lay)
    assert f.knuckle == pytest.approx(lay.finger_origin)
    assert f.tip[0] - f.knuckle[0] == pytest.approx(0.38 * 900)
    # a shorter fingertip length draws the same size (the drawing is not to scale)
    g = sc.finger_px(0, ContactParams(fingertip_length_m=0.05), lay)
    assert g.tip == pytest.approx(f.tip)


def test_surface_front_face_passes_through_the_tip_at_beta_equal_s():
    p, lay = ContactParams(), sc.Layout()
    s = Surface(60, 7142, 650)
    f1, f2, b2, b1 = sc.surface_polygon_px(s, p, lay)
    tip = sc.finger_px(60, p, lay).tip
    mid = ((f1[0] + f2[0]) / 2, (f1[1] + f2[1]) / 2)
    assert mid == pytest.approx(tip)
    # the slab extends in the direction the tip moves (into the object)
    t = fg.tip_direction(60, L)
    assert (b1[0] - f1[0], b1[1] - f1[1]) == pytest.approx((46 * t[0], 46 * t[1]))
    # a penetrating finger's tip is behind the face, a free one in front
    for beta, sign in ((50, -1), (70, 1)):
        tb = sc.finger_px(beta, p, lay).tip
        depth = (tb[0] - mid[0]) * t[0] + (tb[1] - mid[1]) * t[1]
        assert math.copysign(1, depth) == sign


def test_stiffness_shading():
    assert fg.stiffness_color(10) == sh.SOFT
    assert fg.stiffness_color(1e5) == sh.RIGID
    assert fg.stiffness_color(0) == sh.SOFT
    low, high = fg.stiffness_color(71.42), fg.stiffness_color(7142)
    assert low != high
    # the source's two levels are a quarter and three quarters of the way
    assert fg.stiffness_color(1000) == tuple(
        round(a + (b - a) * 0.5) for a, b in zip(sh.SOFT, sh.RIGID, strict=True)
    )


WALL = Surface(60, 7142, 650)
NO_LINK = ds.LinkStatus()


def _frame(beta=None, surface=WALL, link=NO_LINK, **kw):
    model = ContactModel(surface, ContactParams(**kw))
    state = None if beta is None else model.update(beta, 0.0)
    return sc.Frame(surface, model.params, state, link, (), 0.0)


def _texts(layers):
    return [s.text for s in sc.flatten(layers) if isinstance(s, sh.Text)]


def test_build_frame_layers_and_background():
    layers = sc.build_frame(_frame(40))
    assert len(layers) == sc.N_LAYERS
    assert layers[0] == [sh.Rect(0, 0, 900, 600, sh.BACKGROUND)]
    assert all(isinstance(s, sh.Text) for s in layers[sc.LAYER_TEXT])
    assert not any(isinstance(s, sh.Text) for layer in layers[:-1] for s in layer)


def test_build_frame_fingertip_and_readout_for_known_beta():
    layers = sc.build_frame(_frame(40))
    (tip,) = layers[sc.LAYER_TIP]
    assert tip.center == pytest.approx(sc.finger_px(40, ContactParams(), sc.Layout()).tip)
    assert tip.color == sh.TIP_FREE
    texts = _texts(layers)
    assert "beta 40 deg" in texts
    assert "alpha 20 deg  (sent 20)" in texts
    assert any("K 7142 N/m" in t and "B 650" in t for t in texts)
    assert "haptic-pc mode: unknown" in texts


def test_build_frame_in_contact():
    layers = sc.build_frame(_frame(62))
    (tip,) = layers[sc.LAYER_TIP]
    assert tip.color == sh.TIP_CONTACT
    texts = _texts(layers)
    assert any(t.startswith("F 10.00 N = 100 %") for t in texts)
    assert any("SATURATED" in t for t in texts)
    # the force bar is full, the alpha bar empty
    over = [s for s in layers[sc.LAYER_OVER] if isinstance(s, sh.Rect) and s.color == sh.FORCE_BAR]
    under = [s for s in layers[sc.LAYER_UNDER] if isinstance(s, sh.Rect) and s.color == sh.PATH]
    assert over[0].width == pytest.approx(under[1].width - 2)


def test_build_frame_decaff_b_and_no_beta_yet():
    assert any(
        t.startswith("zone occupied") for t in _texts(sc.build_frame(_frame(55, coding="decaff-b")))
    )
    texts = _texts(sc.build_frame(_frame(None)))
    assert "beta -  (no finger angle yet)" in texts
    assert "waiting for haptic_pc on ? (HELLO)" in texts


@pytest.mark.parametrize(
    ("link", "expected", "color"),
    [
        (ds.LinkStatus(port="/dev/x"), "waiting for haptic_pc on /dev/x (HELLO)", sh.WARN),
        (ds.LinkStatus(handshaken=True, seconds_since_byte=0.012, invalid=3),
         "link ok, last byte < 0.1 s ago, invalid 3", sh.OK),
        (ds.LinkStatus(handshaken=True, seconds_since_byte=2.0),
         "link ok, last byte 2.0 s ago, invalid 0", sh.WARN),
        (ds.LinkStatus(handshaken=True, peer_stopped=True), "haptic_pc stopped (STOP received)",
         sh.WARN),
        (ds.LinkStatus(lost="gone"), "link LOST: gone", sh.BAD),
        (ds.LinkStatus(port="/tmp/pytest-of-root/pytest-7/test_x0/ttyA"),
         "waiting for haptic_pc on …oot/pytest-7/test_x0/ttyA (HELLO)", sh.WARN),
    ],
)  # fmt: skip
def test_link_health_line(link, expected, color):
    texts = [s for s in sc.flatten(sc.build_frame(_frame(40, link=link))) if isinstance(s, sh.Text)]
    (line,) = [t for t in texts if t.text == expected]
    assert line.color == color


def test_readout_names_the_coding_in_use() -> None:
    # vr_pc's own coding while haptic_pc uses pre-contact codes ...
    assert "surface 60.0 deg   DECAFF-B" in _texts(sc.build_frame(_frame(40, coding="decaff-b")))
    # ... and no pre-contact coding at all once a force-only controller (traditional) announced
    link = ds.LinkStatus(handshaken=True, seconds_since_byte=0.0, peer_force_only=True)
    texts = _texts(sc.build_frame(_frame(40, link=link)))
    assert "surface 60.0 deg   FORCE CODES ONLY" in texts
    assert not any("DECAFF-A" in t for t in texts)


def test_readout_shows_mode_rate_and_latency():
    link = ds.LinkStatus(
        handshaken=True, seconds_since_byte=0.0, exchange_hz=29.04, betas=100,
        latency_median_s=45e-6, latency_p99_s=1.5e-3, haptic_mode="hold",
    )  # fmt: skip
    texts = _texts(sc.build_frame(_frame(40, link=link)))
    assert "haptic-pc mode: hold" in texts
    assert "exchange 29 Hz   betas 100" in texts
    assert "reply latency median 45 µs  p99 1.50 ms" in texts
    assert StatusCode.MODE_HOLD  # the mode names come from the protocol's codes


def test_trace_keeps_min_and_max_per_bucket():
    tr = ds.Trace(span_s=1.0, buckets=10)  # 0.1 s buckets
    tr.add(0.01, 40, 0)
    tr.add(0.02, 61, 100)  # a one-sample spike
    tr.add(0.03, 41, 0)
    tr.add(0.15, 50, 5)
    (b0, b1) = tr.window(0.5)
    assert (b0.index, b0.beta_min, b0.beta_max, b0.force_min, b0.force_max) == (0, 40, 61, 0, 100)
    assert (b1.index, b1.beta_min, b1.beta_max) == (1, 50, 50)
    assert tr.samples == 4
    # older than the span is dropped from the window; the deque is bounded
    assert [b.index for b in tr.window(1.12)] == [1]
    for i in range(100):
        tr.add(1.0 + i * 0.1, 30, 0)
    assert len(tr.window(11.0)) <= 12


def test_trace_drops_samples_from_the_past():
    tr = ds.Trace(span_s=1.0, buckets=10)
    tr.add(0.55, 40, 0)
    tr.add(0.25, 90, 90)
    assert [(b.index, b.beta_max) for b in tr.window(1.0)] == [(5, 40)]


def test_trace_spike_is_drawn():
    tr = ds.Trace(span_s=5.0, buckets=400)
    for i in range(500):
        tr.add(i * 0.01, 40, 100 if i == 250 else 0)
    frame = sc.Frame(
        Surface(60, 7142, 650), ContactParams(), None, ds.LinkStatus(), tr.window(5.0), 5.0,
        trace_bucket_s=tr.bucket_s,
    )  # fmt: skip
    lines = [s for s in sc.flatten(sc.build_frame(frame)) if isinstance(s, sh.Polyline)]
    force = [pl for pl in lines if pl.color == sh.FORCE_TRACE][0]
    x, y, w, h = sc.trace_plot_box(sc.Layout())
    top = max(py for _, py in force.points)
    assert top == pytest.approx(y + h)  # 100 % reaches the top of the plot


def test_scene_and_menu_modules_do_not_import_pyglet():
    code = (
        "import sys, vr_pc.scene, vr_pc.menu, vr_pc.live_controls, vr_pc.responder, vr_pc.view,"
        " vr_pc.cli; bad = [m for m in sys.modules if m.startswith('pyglet')];"
        " print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={})
    assert res.returncode == 0, res.stdout + res.stderr


def test_screenshot_schedule_once_waits_for_the_first_beta():
    from vr_pc.view import ScreenshotSchedule

    s = ScreenshotSchedule("x.png", max_wait_s=5.0)
    assert not s.due(0.0, have_beta=False)
    assert not s.due(1.0, have_beta=False)
    assert s.due(1.5, have_beta=True)
    s.mark_saved(1.5)
    assert not s.due(9.0, have_beta=True)  # once
    late = ScreenshotSchedule("x.png", max_wait_s=5.0)
    late.due(0.0, False)
    assert late.due(5.0, have_beta=False)  # nothing arrived: save the start screen anyway


def test_screenshot_schedule_every_n_seconds_and_on_request():
    from vr_pc.view import ScreenshotSchedule

    s = ScreenshotSchedule("x.png", every_s=2.0)
    assert s.due(0.0, False)
    s.mark_saved(0.0)
    assert not s.due(1.9, True)
    assert s.due(2.0, True)
    s.mark_saved(2.0)
    assert s.saved == 2
    key_only = ScreenshotSchedule("x.png", auto=False)
    assert not key_only.due(0.0, True)
    key_only.request()  # the S key
    assert key_only.due(0.1, True)
    key_only.mark_saved(0.1)
    assert not key_only.due(0.2, True)


@pytest.mark.parametrize(
    ("beta", "mode", "told"),
    [(71, "safe", True), (40, "safe", False), (71, "hold", False), (71, None, False)],
)
def test_the_hud_tells_a_finger_held_in_a_safe_device_to_withdraw(beta, mode, told):
    link = ds.LinkStatus(handshaken=True, seconds_since_byte=0.0, haptic_mode=mode)
    texts = _texts(sc.build_frame(_frame(beta, link=link)))
    line = next(t for t in texts if t.startswith("haptic-pc mode:"))
    assert line.endswith("withdraw the finger to re-arm") is told, line


def test_readout_says_what_the_local_rendering_renders() -> None:
    # issue 24: under the local coding the HUD names the guard's rendering under K and B
    texts = _texts(sc.build_frame(_frame(40, surface=Surface(60, 300, 0), coding="local")))
    assert "surface 60.0 deg   LOCAL" in texts
    assert any(t.startswith("rendered local: K 302 B 0") and "as asked" in t for t in texts)
    guarded = _texts(sc.build_frame(_frame(40, surface=Surface(60, 1000, 50), coding="local")))
    assert any(t.startswith("rendered local: K 1000 B 20.") and "GUARD" in t for t in guarded)
    stop = _texts(sc.build_frame(_frame(40, surface=Surface(60, 20000, 5), coding="local")))
    assert any(t.startswith("rendered stop") for t in stop)
    assert not any(t.startswith("rendered") for t in _texts(sc.build_frame(_frame(40))))
