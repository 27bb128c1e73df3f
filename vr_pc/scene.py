"""What the window shows, as plain data: finger geometry, surface, readouts, traces.

Rules of this module: pure. No pyglet, no GL, no clock, no port. Given the
latest contact state and link status it returns a list of primitive shapes
(:class:`Segment`, :class:`Circle`, :class:`Polygon`, :class:`Rect`,
:class:`Polyline`, :class:`Text`) in window pixels, y up (pyglet's frame).
:mod:`vr_pc.view` turns them into pyglet objects; tests check them with no GL.

The vocabulary (shapes and the palette) is :mod:`vr_pc.shapes`, the finger's
geometry (three phalanges from one beta) :mod:`vr_pc.finger_geometry`, and
what the responder thread hands the renderer (link status, the trace)
:mod:`vr_pc.display_state`; this module lays them out and builds the frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from protocol import Force, PreContact, Status, StatusCode
from shared.spec import DEVICE

from .contact_model import ContactParams, ContactState, Surface, local_rendering
from .display_state import LinkStatus, TraceBucket
from .finger_geometry import (
    finger_points,
    phalanx_lengths_m,
    stiffness_color,
    tip_direction,
)
from .shapes import (
    ALPHA_BAR,
    BACKGROUND,
    BAD,
    BETA_TRACE,
    DIM,
    FORCE_BAR,
    FORCE_TRACE,
    GRID,
    JOINT,
    OK,
    PALM,
    PANEL,
    PATH,
    SKIN,
    SURFACE_FACE,
    SURFACE_TRACE,
    TEXT,
    TIP_CONTACT,
    TIP_FREE,
    WARN,
    Circle,
    Color,
    Point,
    Polygon,
    Polyline,
    Rect,
    Segment,
    Shape,
    Text,
)

# -- layout ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Layout:
    """Where things go in a ``width`` x ``height`` window (pixels, y up).

    The finger panel is the upper left, the readout panel the upper right and
    the trace strip the bottom.
    """

    width: int = 900
    height: int = 600

    @property
    def trace_rect(self) -> tuple[float, float, float, float]:
        return (10.0, 10.0, self.width - 20.0, 0.25 * self.height)

    @property
    def panel_rect(self) -> tuple[float, float, float, float]:
        x = 0.62 * self.width
        y = 0.25 * self.height + 20.0
        return (x, y, self.width - x - 10.0, self.height - y - 10.0)

    @property
    def finger_origin(self) -> Point:
        """The knuckle, in pixels."""
        return (0.22 * self.width, 0.80 * self.height)

    @property
    def pixels_per_m(self) -> float:
        """Scale so the straight finger spans about 38 % of the width."""
        return min(0.38 * self.width, 0.72 * self.height) / DEVICE.fingertip_radius_m

    def to_px(self, p: Point, fingertip_length_m: float) -> Point:
        """A finger-frame point (m) in pixels; the drawn finger has a fixed size."""
        ox, oy = self.finger_origin
        s = self.pixels_per_m * DEVICE.fingertip_radius_m / fingertip_length_m
        return (ox + p[0] * s, oy + p[1] * s)


# -- the frame's inputs ------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Frame:
    """Everything one frame depends on."""

    surface: Surface
    params: ContactParams
    #: The last contact state, or None before the first beta.
    state: ContactState | None = None
    link: LinkStatus = field(default_factory=LinkStatus)
    trace: Sequence[TraceBucket] = ()
    now_s: float = 0.0
    #: A short message to show (a key just changed a value), or "".
    notice: str = ""
    #: The trace's bucket length, s (to place buckets on the time axis).
    trace_bucket_s: float = 5.0 / 400
    #: The state the text readout shows, if not ``state`` (a caller may refresh
    #: the numbers less often than the drawing: laying out text is the
    #: costliest part of a frame). None: ``state``.
    readout_state: ContactState | None = None


# -- building the frame -----------------------------------------------------------

#: Seconds of history the trace strip shows.
TRACE_SPAN_S = 5.0

KEY_HELP = (
    "keys: Up/Down surface ±1 deg (Shift ±10)",
    "K / Shift+K stiffness ×/÷ 1.78, B / Shift+B damping,",
    "Z damping 0, C coding A/B, S screenshot, Esc quit",
)


@dataclass(frozen=True, slots=True)
class FingerShapes:
    """The finger's key points in pixels (for tests and the view)."""

    knuckle: Point
    pip: Point
    dip: Point
    tip: Point


def finger_px(beta_deg: float, params: ContactParams, layout: Layout) -> FingerShapes:
    lengths = phalanx_lengths_m(params.fingertip_length_m)
    pts = [layout.to_px(p, params.fingertip_length_m) for p in finger_points(beta_deg, lengths)]
    return FingerShapes(*pts)


def surface_polygon_px(
    surface: Surface,
    params: ContactParams,
    layout: Layout,
    width_px: float = 130.0,
    depth_px: float = 46.0,
) -> tuple[Point, Point, Point, Point]:
    """The slab's corners (front-left, front-right, back-right, back-left), pixels."""
    lengths = phalanx_lengths_m(params.fingertip_length_m)
    tip = layout.to_px(finger_points(surface.position_deg, lengths)[3], params.fingertip_length_m)
    tx, ty = tip_direction(surface.position_deg, lengths)
    nx, ny = -ty, tx
    h = width_px / 2
    f1 = (tip[0] + nx * h, tip[1] + ny * h)
    f2 = (tip[0] - nx * h, tip[1] - ny * h)
    return (
        f1,
        f2,
        (f2[0] + tx * depth_px, f2[1] + ty * depth_px),
        (f1[0] + tx * depth_px, f1[1] + ty * depth_px),
    )


def surface_face_center_px(surface: Surface, params: ContactParams, layout: Layout) -> Point:
    """Where the fingertip touches the surface (beta = s), pixels."""
    return finger_px(surface.position_deg, params, layout).tip


def format_latency(s: float | None) -> str:
    if s is None:
        return "-"
    return f"{s * 1e3:.2f} ms" if s >= 1e-3 else f"{s * 1e6:.0f} µs"


def link_line(link: LinkStatus) -> tuple[str, Color]:
    if link.lost:
        return f"link LOST: {link.lost}", BAD
    if link.link_error:
        text = link.link_error
        return (text if len(text) <= 44 else text[:43] + "…"), BAD
    if not link.handshaken:
        port = link.port or "?"
        if len(port) > 26:  # keep it inside the panel
            port = "…" + port[-25:]
        return f"waiting for haptic_pc on {port} (HELLO)", WARN
    if link.peer_stopped:
        return "haptic_pc stopped (STOP received)", WARN
    if link.peer_silent:
        return f"peer silent: no valid byte for {link.seconds_since_byte:.1f} s", BAD
    since = link.seconds_since_byte
    if math.isinf(since):
        ago = "never"
    elif since < 0.1:
        ago = "< 0.1 s ago"
    else:
        ago = f"{since:.1f} s ago"
    color = OK if since < LinkStatus.STALE_S else WARN
    return f"link ok, last byte {ago}, invalid {link.invalid}", color


def safe_inside(haptic_mode: str | None, state: ContactState | None) -> bool:
    """haptic_pc is safe while the finger is inside the surface: it re-arms only once
    the finger is withdrawn (after a link gap, a held press is never re-engaged)."""
    return haptic_mode == "safe" and state is not None and state.in_contact


def _command_text(state: ContactState) -> str:
    cmd = state.command
    if isinstance(cmd, PreContact):
        return f"alpha {cmd.alpha_deg} deg  (sent {state.reply_byte})"
    if isinstance(cmd, Force):
        return f"F {state.force_n:.2f} N = {cmd.percent} %  (sent {state.reply_byte})"
    assert isinstance(cmd, Status)
    name = "zone occupied" if cmd.code is StatusCode.ZONE_OCCUPIED else "zone empty"
    return f"{name}  (sent {state.reply_byte})"


def _bar(
    out: LayerBuilder, x: float, y: float, w: float, h: float, frac: float, color: Color
) -> None:
    frac = min(max(frac, 0.0), 1.0)
    out.add(LAYER_UNDER, Rect(x, y, w, h, PATH))
    out.add(LAYER_OVER, Rect(x + 1, y + 1, (w - 2) * frac, h - 2, color))


def _readout(frame: Frame, layout: Layout, out: LayerBuilder) -> None:
    x, y, w, h = layout.panel_rect
    out.add(LAYER_PANEL, Rect(x, y, w, h, PANEL))
    lx = x + 12
    cursor = [y + h - 8.0]  # top of the next line
    s, p = frame.surface, frame.params
    st = frame.readout_state if frame.readout_state is not None else frame.state

    def text(txt: str, color: Color = TEXT, size: float = 11, gap: float = 7) -> None:
        cursor[0] -= size * 1.35 + gap
        out.add(LAYER_TEXT, Text(lx, cursor[0], txt, size, color))

    def bar(frac: float, color: Color) -> None:
        cursor[0] -= 14
        _bar(out, lx, cursor[0], w - 24, 10, frac, color)

    text("DECAFF vr_pc", TEXT, 13, 4)
    if st is None:
        text("beta -  (no finger angle yet)", DIM, 14)
        text("", TEXT)
    else:
        text(f"beta {st.beta_deg} deg", TEXT, 14)
        text(_command_text(st))
    text("alpha / alpha_max, F / F_max:", DIM, 9, 6)
    bar(0.0 if st is None else max(st.alpha_deg, 0.0) / p.alpha_max_deg, ALPHA_BAR)
    bar(0.0 if st is None else st.force_percent / 100.0, FORCE_BAR)
    if st is not None and st.in_contact:
        sat = "  SATURATED" if st.saturated else ""
        text(
            f"x {st.penetration_m * 1e3:.2f} mm  v {st.velocity_m_per_s * 1e3:.0f} mm/s{sat}",
            WARN if st.saturated else TEXT,
            10,
        )
        text(f"Kx {st.spring_force_n:.2f} N   Bv {st.damping_force_n:.2f} N", DIM, 10, 4)
    else:
        text("", TEXT, 10)
        text("", TEXT, 10, 4)
    coding = "FORCE CODES ONLY" if frame.link.peer_force_only else p.coding.upper()
    if p.coding == "decaff-b" and p.zone_brake_deg > 0 and frame.link.peer_period_ms:
        coding += f" (T {frame.link.peer_period_ms} ms)"
    text(f"surface {s.position_deg:.1f} deg   {coding}", TEXT, 11, 10)
    text(f"K {s.stiffness_n_per_m:.6g} N/m   B {s.damping_n_s_per_m:.6g} N·s/m")
    if p.coding == "local":  # what the stability guard renders (said once in the log)
        r = local_rendering(s.stiffness_n_per_m, s.damping_n_s_per_m, p)
        how = "as asked" if not r.changed else "GUARD"
        text(
            f"rendered {r.rendered_as}: K {r.k_n_per_m:.4g} B {r.b_n_s_per_m:.4g}  {how}",
            WARN if r.changed else DIM,
            10,
            4,
        )
    text(f"F_max {p.f_max_n:g} N   r {p.fingertip_length_m * 1e3:g} mm", DIM, 10, 5)
    mode = frame.link.haptic_mode
    withdraw = "  - withdraw the finger to re-arm" if safe_inside(mode, st) else ""
    text(
        f"haptic-pc mode: {mode if mode else 'unknown'}{withdraw}",
        BAD if mode == "safe" else TEXT,
        11,
        10,
    )
    msg, color = link_line(frame.link)
    text(msg, color, 10)
    text(f"exchange {frame.link.exchange_hz:.0f} Hz   betas {frame.link.betas}", TEXT, 10, 5)
    text(
        f"reply latency median {format_latency(frame.link.latency_median_s)}"
        f"  p99 {format_latency(frame.link.latency_p99_s)}",
        TEXT,
        10,
        5,
    )
    text(frame.notice, WARN, 10)
    cursor[0] = y + 8 + 3 * 14
    for help_line in KEY_HELP:
        text(help_line, DIM, 9, 2)


def trace_envelope(
    buckets: Sequence[TraceBucket],
    lo_name: str,
    hi_name: str,
    box: tuple[float, float, float, float],
    t0_s: float,
    span_s: float,
    bucket_s: float,
    vmax: float,
) -> tuple[Point, ...]:
    """A line through each bucket's min and max (so a one-sample spike shows)."""
    x0, y0, w, h = box
    kx = w * bucket_s / span_s
    ky = h / vmax
    pts: list[Point] = []
    for b in buckets:
        x = x0 + (b.index * bucket_s - t0_s) * w / span_s
        if x < x0 - kx or x > x0 + w:
            continue
        x = max(x, x0)
        lo = min(max(getattr(b, lo_name), 0.0), vmax) * ky + y0
        hi = min(max(getattr(b, hi_name), 0.0), vmax) * ky + y0
        pts.append((x, lo))
        if hi != lo:
            pts.append((x, hi))
    return tuple(pts)


#: The trace's y-axis ticks: beta (deg, left axis) and force (% of the maximum, right axis).
TRACE_BETA_TICKS_DEG = (0, 45, 90, 135, 180)
TRACE_FORCE_TICKS_PCT = (0, 25, 50, 75, 100)


def trace_plot_box(layout: Layout) -> tuple[float, float, float, float]:
    """The trace's plotting area inside :attr:`Layout.trace_rect` (x, y, w, h, px):
    room on the left and right for the two y axes, below for the time axis, above
    for the legend."""
    x, y, w, h = layout.trace_rect
    return (x + 58, y + 22, w - 116, h - 44)


def _traces(frame: Frame, layout: Layout, out: LayerBuilder) -> None:
    x, y, w, h = layout.trace_rect
    out.add(LAYER_PANEL, Rect(x, y, w, h, PANEL))
    ix, iy, iw, ih = trace_plot_box(layout)
    span = TRACE_SPAN_S
    # grid and ticks: beta on the left, F on the right (both scales share the grid
    # lines: 0/45/90/135/180 deg sit where 0/25/50/75/100 % do), time below
    for beta_tick, force_tick in zip(TRACE_BETA_TICKS_DEG, TRACE_FORCE_TICKS_PCT, strict=True):
        ty = iy + beta_tick / 180.0 * ih
        out.add(LAYER_PANEL, Segment((ix, ty), (ix + iw, ty), 1, GRID))
        out.add(LAYER_UNDER, Segment((ix - 6, ty), (ix, ty), 2, BETA_TRACE))
        out.add(LAYER_UNDER, Segment((ix + iw, ty), (ix + iw + 6, ty), 2, FORCE_TRACE))
        out.add(LAYER_TEXT, Text(ix - 8, ty - 3, f"{beta_tick}", 8, BETA_TRACE, "right"))
        out.add(LAYER_TEXT, Text(ix + iw + 8, ty - 3, f"{force_tick}", 8, FORCE_TRACE))
    for k in range(int(span) + 1):
        tx = ix + iw * k / span
        out.add(LAYER_PANEL, Segment((tx, iy), (tx, iy + ih), 1, GRID))
        out.add(LAYER_UNDER, Segment((tx, iy - 4), (tx, iy), 1, DIM))
        label = "now" if k == int(span) else f"-{span - k:g}"
        out.add(LAYER_TEXT, Text(tx, iy - 14, label, 8, DIM, "center"))
    out.add(LAYER_TEXT, Text(x + 6, y + h / 2, "beta", 9, BETA_TRACE))
    out.add(LAYER_TEXT, Text(x + 6, y + h / 2 - 12, "(deg)", 8, BETA_TRACE))
    out.add(LAYER_TEXT, Text(x + w - 6, y + h / 2, "F", 9, FORCE_TRACE, "right"))
    out.add(LAYER_TEXT, Text(x + w - 6, y + h / 2 - 12, "(% max)", 8, FORCE_TRACE, "right"))
    out.add(LAYER_TEXT, Text(x + 6, iy - 14, "time (s)", 8, DIM))
    # the legend: one colour per quantity
    lx, ly = ix, y + h - 12
    for name, colour in (
        ("finger angle beta", BETA_TRACE),
        ("force F", FORCE_TRACE),
        ("surface position", SURFACE_TRACE),
    ):
        out.add(LAYER_UNDER, Segment((lx, ly + 3), (lx + 16, ly + 3), 2, colour))
        out.add(LAYER_TEXT, Text(lx + 20, ly - 1, name, 8, colour))
        lx += 30 + 6.2 * len(name)
    out.add(LAYER_TEXT, Text(x + w - 6, y + h - 13, f"last {span:g} s", 8, DIM, "right"))
    # the surface position on the beta scale
    sy = iy + frame.surface.position_deg / 180.0 * ih
    out.add(LAYER_UNDER, Segment((ix, sy), (ix + iw, sy), 1, SURFACE_TRACE))
    t0 = frame.now_s - span
    box = (ix, iy, iw, ih)
    bs = frame.trace_bucket_s
    beta = trace_envelope(frame.trace, "beta_min", "beta_max", box, t0, span, bs, 180.0)
    force = trace_envelope(frame.trace, "force_min", "force_max", box, t0, span, bs, 100.0)
    if len(beta) >= 2:
        out.add(LAYER_OVER, Polyline(beta, BETA_TRACE))
    if len(force) >= 2:
        out.add(LAYER_OVER, Polyline(force, FORCE_TRACE))


#: Drawing layers, back to front. Shapes in one layer never overlap in a way
#: that matters, so the view may draw a layer in any order (one GL draw call
#: per kind of shape instead of one per shape: llvmpipe pays per call).
LAYER_BACKGROUND = 0
LAYER_PANEL = 1
LAYER_UNDER = 2
LAYER_OVER = 3
LAYER_FINGER = 4
LAYER_JOINTS = 5
LAYER_TIP = 6
LAYER_TEXT = 7
N_LAYERS = 8

Layers = list[list[Shape]]


class LayerBuilder:
    """Shapes collected per layer (:data:`N_LAYERS` of them), for a frame's builder."""

    def __init__(self) -> None:
        self.layers: Layers = [[] for _ in range(N_LAYERS)]

    def add(self, layer: int, shape: Shape) -> None:
        self.layers[layer].append(shape)


def flatten(layers: Layers) -> list[Shape]:
    """All shapes, back to front."""
    return [shape for layer in layers for shape in layer]


def build_frame(frame: Frame, layout: Layout | None = None) -> Layers:
    """The shapes of one frame, as :data:`N_LAYERS` layers drawn back to front.

    Layer 0 is one full-window background :class:`Rect`.
    """
    lay = layout if layout is not None else Layout()
    s, p = frame.surface, frame.params
    out = LayerBuilder()
    out.add(LAYER_BACKGROUND, Rect(0, 0, lay.width, lay.height, BACKGROUND))

    # the fingertip's path over 0..180 deg, faint
    lengths = phalanx_lengths_m(p.fingertip_length_m)
    path = tuple(
        lay.to_px(finger_points(b, lengths)[3], p.fingertip_length_m) for b in range(0, 181, 5)
    )
    out.add(LAYER_PANEL, Polyline(path, PATH))

    # the surface slab, shaded by stiffness, with a bright front face
    poly = surface_polygon_px(s, p, lay)
    out.add(LAYER_UNDER, Polygon(poly, stiffness_color(s.stiffness_n_per_m)))
    out.add(LAYER_OVER, Segment(poly[0], poly[1], 3, SURFACE_FACE))

    # the palm behind the knuckle
    ox, oy = lay.finger_origin
    out.add(LAYER_OVER, Rect(ox - 0.18 * lay.width, oy - 34, 0.18 * lay.width, 68, PALM))

    beta = frame.state.beta_deg if frame.state is not None else 0
    f = finger_px(beta, p, lay)
    for (a, b), width in zip(
        ((f.knuckle, f.pip), (f.pip, f.dip), (f.dip, f.tip)), (26, 22, 18), strict=True
    ):
        out.add(LAYER_FINGER, Segment(a, b, width, SKIN))
    for j, r in ((f.knuckle, 14), (f.pip, 11), (f.dip, 9)):
        out.add(LAYER_JOINTS, Circle(j, r, JOINT))
    in_contact = frame.state is not None and frame.state.in_contact
    out.add(LAYER_TIP, Circle(f.tip, 9, TIP_CONTACT if in_contact else TIP_FREE))

    _readout(frame, lay, out)
    _traces(frame, lay, out)
    return out.layers
