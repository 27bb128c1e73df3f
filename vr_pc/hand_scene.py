"""The hand view as plain data: N fingers side by side, each with its surface, and its HUD.

Rules of this module: pure, like :mod:`vr_pc.scene` (no pyglet, no GL, no
clock, no port); it returns the same layers of primitive shapes, which
:mod:`vr_pc.view` draws.

The window is cut into N columns, finger 1 on the left. Column i shows
finger i from the side in its own frame (knuckle top left, curling down,
:mod:`vr_pc.grasp`'s layout: the finger's own length; the thumb is drawn
like the others, in its mirrored frame, so every finger closes downward onto
its surface), with

* the object's outline in that finger's plane (a disc shaded by stiffness,
  its rim bright) when the surfaces come from one object, else the finger's
  surface slab (as the one-finger view draws it) at its angle;
* the finger at its received beta, its tip red in contact, yellow free;
* under it the finger's HUD lines: number and name, beta and its surface
  angle, the code sent (alpha, force or zone), a force bar with the percent,
  and haptic_pc's mode for that finger.

A strip at the bottom carries the link's state, the exchange rate (report
frames per second), the reply latency and the key help.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from protocol import Force, PreContact, Status, StatusCode

from .contact_model import ContactParams, ContactState, Surface
from .display_state import LinkStatus, TraceBucket
from .finger_geometry import finger_points, phalanx_lengths_m, stiffness_color, tip_direction
from .grasp import HAND, FingerLayout
from .scene import (
    LAYER_BACKGROUND,
    LAYER_FINGER,
    LAYER_JOINTS,
    LAYER_OVER,
    LAYER_PANEL,
    LAYER_TEXT,
    LAYER_TIP,
    LAYER_UNDER,
    TRACE_SPAN_S,
    LayerBuilder,
    Layers,
    format_latency,
    link_line,
    trace_envelope,
)
from .shapes import (
    BACKGROUND,
    BAD,
    BETA_TRACE,
    DIM,
    FORCE_BAR,
    FORCE_TRACE,
    GRID,
    JOINT,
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
    Point,
    Polygon,
    Polyline,
    Rect,
    Segment,
    Text,
)

__all__ = ["HandFinger", "HandFrame", "HandLayout", "build_hand_frame", "hud_lines"]

#: The part of a finger's plane each column shows, m (knuckle at 0, 0; y up).
VIEW_X_M = (-0.012, 0.112)
VIEW_Y_M = (-0.140, 0.015)
#: Height of each finger's HUD block and of the bottom status strip, px.
HUD_PX = 104.0
STATUS_PX = 62.0


@dataclass(frozen=True, slots=True)
class HandLayout:
    """Where things go in a ``width`` x ``height`` window for ``fingers`` columns (px, y up)."""

    width: int = 900
    height: int = 600
    fingers: int = 5

    @property
    def column_w(self) -> float:
        return (self.width - 10.0) / self.fingers

    def column_rect(self, i: int) -> tuple[float, float, float, float]:
        """Finger i's (0-based) whole column: picture and HUD."""
        y = STATUS_PX + 10.0
        return (5.0 + i * self.column_w + 3.0, y, self.column_w - 6.0, self.height - y - 8.0)

    def picture_rect(self, i: int) -> tuple[float, float, float, float]:
        x, y, w, h = self.column_rect(i)
        return (x, y + HUD_PX, w, h - HUD_PX)

    def trace_rect(self, i: int) -> tuple[float, float, float, float] | None:
        """Finger i's trace box, between its picture and its HUD (None: no room)."""
        x, y, w, h = self.picture_rect(i)
        drawn = (VIEW_Y_M[1] - VIEW_Y_M[0]) * self.pixels_per_m + 12.0
        th = h - drawn - 16.0
        return (x + 6.0, y + 6.0, w - 12.0, th) if th >= 40 else None

    def hud_rect(self, i: int) -> tuple[float, float, float, float]:
        x, y, w, _ = self.column_rect(i)
        return (x, y, w, HUD_PX)

    @property
    def status_rect(self) -> tuple[float, float, float, float]:
        return (5.0, 5.0, self.width - 10.0, STATUS_PX)

    @property
    def pixels_per_m(self) -> float:
        _, _, w, h = self.picture_rect(0)
        return min(w / (VIEW_X_M[1] - VIEW_X_M[0]), h / (VIEW_Y_M[1] - VIEW_Y_M[0]))

    def to_px(self, i: int, p: Point) -> Point:
        """A point of finger i's own frame (m) in pixels."""
        x, y, w, h = self.picture_rect(i)
        s = self.pixels_per_m
        span_x = (VIEW_X_M[1] - VIEW_X_M[0]) * s
        span_y = (VIEW_Y_M[1] - VIEW_Y_M[0]) * s
        ox = x + (w - span_x) / 2 - VIEW_X_M[0] * s
        oy = y + h - min((h - span_y) / 2, 12.0) - VIEW_Y_M[1] * s  # near the top
        return (ox + p[0] * s, oy + p[1] * s)


@dataclass(frozen=True, slots=True)
class HandFinger:
    """One column's inputs.

    Attributes:
        surface: the finger's surface (its angle, K, B).
        state: its last contact state (the drawing), or None before a beta.
        readout: the state the HUD text shows (refreshed less often), or None: ``state``.
        mode: haptic_pc's last mode for this finger, or None.
        circle: the object's outline in the finger's frame ((x, y) m, radius m), or
            None: draw the surface slab.
        layout: the finger's geometry (name, length).
    """

    surface: Surface
    state: ContactState | None = None
    readout: ContactState | None = None
    mode: str | None = None
    circle: tuple[Point, float] | None = None
    layout: FingerLayout = HAND[0]
    #: The finger's recent (beta, F%) as trace buckets, oldest first.
    trace: Sequence[TraceBucket] = ()


@dataclass(frozen=True, slots=True)
class HandFrame:
    """Everything one hand frame depends on."""

    fingers: Sequence[HandFinger]
    params: ContactParams
    link: LinkStatus = field(default_factory=LinkStatus)
    #: What set the surfaces (``--object cylinder:30``, ``--surfaces``), for the title.
    source: str = ""
    #: A short message to show (a key just changed a value), or "".
    notice: str = ""
    #: The trace's clock (its newest moment) and bucket length, s.
    now_s: float = 0.0
    trace_bucket_s: float = 5.0 / 400


def _sent_text(st: ContactState) -> str:
    cmd = st.command
    if isinstance(cmd, PreContact):
        return f"sent {st.reply_byte}: alpha {cmd.alpha_deg} deg"
    if isinstance(cmd, Force):
        return f"sent {st.reply_byte}: F {cmd.percent} %"
    assert isinstance(cmd, Status)
    zone = "occupied" if cmd.code is StatusCode.ZONE_OCCUPIED else "empty"
    return f"sent {st.reply_byte}: zone {zone}"


def hud_lines(number: int, finger: HandFinger) -> tuple[str, str, str, str, str]:
    """Finger ``number``'s HUD text: name, beta and surface, code sent, force, mode."""
    st = finger.readout if finger.readout is not None else finger.state
    head = f"{number} {finger.layout.name}"
    where = f"s {finger.surface.position_deg:.1f} deg"
    if st is None:
        return head, f"beta -   {where}", "sent -", "force -", f"mode {finger.mode or '-'}"
    return (
        head,
        f"beta {st.beta_deg} deg   {where}",
        _sent_text(st),
        f"force {st.force_percent:.0f} %" + ("  SAT" if st.saturated else ""),
        f"mode {finger.mode or '-'}",
    )


def _disc(centre: Point, radius: float, n: int = 72) -> tuple[Point, ...]:
    cx, cy = centre
    return tuple(
        (cx + radius * math.cos(2 * math.pi * k / n), cy + radius * math.sin(2 * math.pi * k / n))
        for k in range(n + 1)
    )


def _trace(i: int, f: HandFinger, frame: HandFrame, lay: HandLayout, out: LayerBuilder) -> None:
    box = lay.trace_rect(i)
    if box is None:
        return
    x, y, w, h = box
    for k in range(5):  # 0, 45, .. 180 deg = 0, 25, .. 100 %
        gy = y + h * k / 4
        out.add(LAYER_PANEL, Segment((x, gy), (x + w, gy), 1, GRID))
    sy = y + f.surface.position_deg / 180.0 * h
    out.add(LAYER_UNDER, Segment((x, sy), (x + w, sy), 1, SURFACE_TRACE))
    span, bs = TRACE_SPAN_S, frame.trace_bucket_s
    t0 = frame.now_s - span
    beta = trace_envelope(f.trace, "beta_min", "beta_max", box, t0, span, bs, 180.0)
    force = trace_envelope(f.trace, "force_min", "force_max", box, t0, span, bs, 100.0)
    if len(beta) >= 2:
        out.add(LAYER_OVER, Polyline(beta, BETA_TRACE))
    if len(force) >= 2:
        out.add(LAYER_OVER, Polyline(force, FORCE_TRACE))
    out.add(LAYER_TEXT, Text(x + 2, y + h - 10, f"beta, F: last {span:g} s", 8, DIM))


def _column(i: int, f: HandFinger, lay: HandLayout, out: LayerBuilder) -> None:
    x, y, w, h = lay.column_rect(i)
    out.add(LAYER_PANEL, Rect(x, y, w, h, PANEL))
    lengths = phalanx_lengths_m(f.layout.length_m)
    s_px = lay.pixels_per_m

    def px(pt: Point) -> Point:
        return lay.to_px(i, pt)

    # the fingertip's path, faint
    path = tuple(px(finger_points(b, lengths)[3]) for b in range(0, 181, 5))
    out.add(LAYER_PANEL, Polyline(path, PATH))
    colour = stiffness_color(f.surface.stiffness_n_per_m)
    if f.circle is not None:
        centre, radius = f.circle
        out.add(LAYER_UNDER, Circle(px(centre), radius * s_px, colour))
        out.add(LAYER_OVER, Polyline(tuple(px(q) for q in _disc(centre, radius)), SURFACE_FACE))
    else:
        tip = px(finger_points(f.surface.position_deg, lengths)[3])
        tx, ty = tip_direction(f.surface.position_deg, lengths)
        nx, ny = -ty, tx
        half, depth = 0.3 * w, 0.18 * w
        f1 = (tip[0] + nx * half, tip[1] + ny * half)
        f2 = (tip[0] - nx * half, tip[1] - ny * half)
        slab = (
            f1,
            f2,
            (f2[0] + tx * depth, f2[1] + ty * depth),
            (f1[0] + tx * depth, f1[1] + ty * depth),
        )
        out.add(LAYER_UNDER, Polygon(slab, colour))
        out.add(LAYER_OVER, Segment(f1, f2, 3, SURFACE_FACE))
    # the palm behind the knuckle
    kx, ky = px((0.0, 0.0))
    out.add(LAYER_OVER, Rect(x, ky - 0.012 * s_px, kx - x, 0.024 * s_px, PALM))
    beta = f.state.beta_deg if f.state is not None else 0
    pts = [px(q) for q in finger_points(beta, lengths)]
    pad = 2 * f.layout.pad_m * s_px  # the drawn finger is as thick as its pad
    for (a, b), k in zip(((pts[0], pts[1]), (pts[1], pts[2]), (pts[2], pts[3])), (1.0, 0.9, 0.8),
                         strict=True):  # fmt: skip
        out.add(LAYER_FINGER, Segment(a, b, max(pad * k, 3.0), SKIN))
    for j, k in ((pts[0], 0.55), (pts[1], 0.45), (pts[2], 0.4)):
        out.add(LAYER_JOINTS, Circle(j, max(pad * k, 2.0), JOINT))
    in_contact = f.state is not None and f.state.in_contact
    out.add(
        LAYER_TIP, Circle(pts[3], max(0.35 * pad, 3.0), TIP_CONTACT if in_contact else TIP_FREE)
    )
    # the HUD under the picture
    hx, hy, hw, hh = lay.hud_rect(i)
    lines = hud_lines(i + 1, f)
    size = 10 if lay.column_w >= 160 else 8
    top = hy + hh - size * 1.6
    st = f.readout if f.readout is not None else f.state
    for k, line in enumerate(lines):
        colour_k = TEXT
        if k == 4 and f.mode == "safe":
            colour_k = BAD
        elif k == 3 and st is not None and st.saturated:
            colour_k = WARN
        elif k == 0:
            colour_k = SURFACE_FACE
        out.add(
            LAYER_TEXT,
            Text(hx + 6, top - k * size * 1.9, line, size + (1 if k == 0 else 0), colour_k),
        )
    frac = 0.0 if st is None else min(max(st.force_percent / 100.0, 0.0), 1.0)
    bar_y = top - 3 * size * 1.9 - 4
    out.add(LAYER_UNDER, Rect(hx + hw * 0.55, bar_y, hw * 0.4, 8, PATH))
    out.add(LAYER_OVER, Rect(hx + hw * 0.55 + 1, bar_y + 1, (hw * 0.4 - 2) * frac, 6, FORCE_BAR))


def build_hand_frame(frame: HandFrame, layout: HandLayout | None = None) -> Layers:
    """The shapes of one hand frame (layers as :func:`vr_pc.scene.build_frame`'s)."""
    n = len(frame.fingers)
    lay = layout if layout is not None else HandLayout(fingers=n)
    if lay.fingers != n:
        raise ValueError(f"the layout has {lay.fingers} columns for {n} fingers")
    out = LayerBuilder()
    out.add(LAYER_BACKGROUND, Rect(0, 0, lay.width, lay.height, BACKGROUND))
    for i, f in enumerate(frame.fingers):
        _column(i, f, lay, out)
        _trace(i, f, frame, lay, out)
    x, y, w, h = lay.status_rect
    out.add(LAYER_PANEL, Rect(x, y, w, h, PANEL))
    link = frame.link
    msg, colour = link_line(link)
    src = f"  ({frame.source})" if frame.source else ""
    out.add(
        LAYER_TEXT,
        Text(
            x + 8,
            y + h - 16,
            f"DECAFF vr_pc: hand of {n}{src}   {frame.params.coding.upper()}",
            10,
            TEXT,
        ),
    )
    out.add(LAYER_TEXT, Text(x + 8, y + h - 32, msg, 9, colour))
    out.add(
        LAYER_TEXT,
        Text(
            x + 8,
            y + h - 47,
            f"exchange {link.exchange_hz:.0f} frames/s   betas {link.betas}   reply latency "
            f"median {format_latency(link.latency_median_s)}  "
            f"p99 {format_latency(link.latency_p99_s)}",
            9,
            TEXT,
        ),
    )
    help_text = (
        frame.notice
        or "keys: Up/Down every surface ±1 deg, K/B stiffness/damping, S screenshot, Esc quit"
    )
    out.add(LAYER_TEXT, Text(x + 8, y + 4, help_text, 8, WARN if frame.notice else DIM))
    return out.layers
