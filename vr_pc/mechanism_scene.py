"""The mechanism view as plain data: two orthographic projections of a multi-DOF
mechanism among rigid 3-D surfaces, its pre-contact vector, DECAFF-B's zone and a HUD.

Rules of this module: pure. No pyglet, no GL, no clock, no port. SI inside
(metres, radians), millimetres and degrees only in the labels. Given a
:class:`MechanismFrame` it returns layers of :mod:`vr_pc.shapes` primitives in
window pixels, y up, which :class:`vr_pc.view.Window` draws unchanged.

What is drawn, in each of two panels side by side (the **top** view, x right
and y up, and the **side** view, x right and z up; one scale, so a millimetre
is as long in both and x lines up):

* the **surfaces** as a *section at the tip's depth* (the top view cuts at the
  tip's z, the side view at its y): a rigid plane is the part of the view box
  on its solid side, a polygon clipped to the view box, with its face (the
  plane's trace) as a bright line; a box is its outline rectangle, filled when
  the section passes through it, outlined only (dim) when it lies wholly in
  front of or behind the section;
* the **mechanism**: links as thick segments, joint dots, the base as a
  square, the tip as a dot (red when it is inside a surface);
* the **pre-contact vector** ``(dx, dy, dz)`` from the tip to the nearest
  surface point, as an arrow (its projection on each view);
* **DECAFF-B's zone** about the tip: the bounding cube ``(2dx, 2dy, 2dz)`` as
  a rectangle, or the sphere as a circle, green while clear and magenta while
  a surface is inside it (:func:`kinematics.zones.cube_zone_hit`,
  :func:`~kinematics.zones.sphere_zone_hit`);
* axes with millimetre ticks on the bottom and left edge of each panel.

Everything is clipped to its panel. Below both panels, the **HUD**: the tip
in mm, the distance to the nearest surface in mm (or the penetration in mm
when the tip is inside one), each joint's angle (deg) or position (mm) with
the code sent for it, the pre-contact vector in mm and the zone's state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from kinematics import zones

from .mechanism_pose import JointReading
from .shapes import (
    BACKGROUND,
    BAD,
    DIM,
    GRID,
    JOINT,
    OK,
    PANEL,
    RIGID,
    SURFACE_FACE,
    TEXT,
    TIP_CONTACT,
    TIP_FREE,
    Circle,
    Color,
    Point,
    Polygon,
    Rect,
    Segment,
    Shape,
    Text,
)

__all__ = [
    "ARROW",
    "BOX_BEHIND",
    "LINK",
    "N_LAYERS",
    "ZONE_CLEAR",
    "ZONE_HIT",
    "CubeZone",
    "MechanismFrame",
    "Projection",
    "SphereZone",
    "ViewLayout",
    "build_mechanism_frame",
    "face_segment_m",
    "flatten",
    "hud_lines",
    "nearest_surface",
    "plane_section_m",
    "projections",
    "tick_step_mm",
    "zone_hit",
]

Vec3 = tuple[float, float, float]
Surface3 = zones.Plane | zones.Box
Layers = list[list[Shape]]

# -- colours (the finger view's palette where the meaning is the same) -------------

LINK: Color = (150, 172, 205)
ARROW: Color = (80, 200, 240)
ZONE_CLEAR: Color = OK
ZONE_HIT: Color = (255, 70, 220)
#: a box wholly in front of or behind the section: its outline only, dimmed
BOX_BEHIND: Color = (120, 70, 40)
AXIS_NAMES = ("x", "y", "z")

#: background and panels, grid, surface fills, faces and outlines, zone, links, joints,
#: arrow, the tip's ring, the tip, text (pyglet keeps no order within one layer)
N_LAYERS = 11


# -- the frame's inputs -----------------------------------------------------------


def _vec(name: str, v: object) -> Vec3:
    try:
        x, y, z = (float(c) for c in v)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be three numbers, got {v!r}") from None
    if not all(math.isfinite(c) for c in (x, y, z)):
        raise ValueError(f"{name} must be finite, got {(x, y, z)!r}")
    return (x, y, z)


@dataclass(frozen=True, slots=True)
class CubeZone:
    """DECAFF-B's bounding cube about the tip: half-sides ``(dx, dy, dz)`` (m, >= 0)."""

    half_m: Vec3

    def __post_init__(self) -> None:
        h = _vec("CubeZone.half_m", self.half_m)
        if min(h) < 0.0:
            raise ValueError(f"CubeZone.half_m must be >= 0 on every axis, got {h!r}")
        object.__setattr__(self, "half_m", h)


@dataclass(frozen=True, slots=True)
class SphereZone:
    """DECAFF-B's bounding sphere about the tip: radius (m, >= 0)."""

    radius_m: float

    def __post_init__(self) -> None:
        r = self.radius_m
        if isinstance(r, bool) or not isinstance(r, int | float) or not math.isfinite(r) or r < 0:
            raise ValueError(f"SphereZone.radius_m must be finite and >= 0, got {r!r}")


Zone = CubeZone | SphereZone


@dataclass(frozen=True, slots=True)
class MechanismFrame:
    """Everything one mechanism-view frame depends on (SI).

    ``chain_m``: the joint points base..tip (one point for a prismatic or 3P
    tip); ``precontact_m``: the tip's pre-contact vector ``(dx, dy, dz)``;
    ``codes``: the code sent per joint (``None``: nothing sent for it), empty
    when nothing is sent; ``view_lo_m`` .. ``view_hi_m``: the box shown.
    """

    mechanism: str
    surfaces: tuple[Surface3, ...]
    chain_m: tuple[Vec3, ...]
    joints: tuple[JointReading, ...]
    precontact_m: Vec3
    view_lo_m: Vec3
    view_hi_m: Vec3
    zone: Zone | None = None
    codes: tuple[int | None, ...] = ()
    #: per joint, what its (upper, lower) stops were sent (the live view), in place of
    #: ``codes``; empty: none
    stop_codes: tuple[tuple[str, str], ...] = ()
    #: extra HUD lines below the standard ones (the live view's link state)
    status_lines: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.chain_m:
            raise ValueError("MechanismFrame.chain_m needs at least the tip")
        chain = tuple(_vec(f"MechanismFrame.chain_m[{i}]", p) for i, p in enumerate(self.chain_m))
        object.__setattr__(self, "chain_m", chain)
        object.__setattr__(
            self, "precontact_m", _vec("MechanismFrame.precontact_m", self.precontact_m)
        )
        lo = _vec("MechanismFrame.view_lo_m", self.view_lo_m)
        hi = _vec("MechanismFrame.view_hi_m", self.view_hi_m)
        if not all(h > lo_ for lo_, h in zip(lo, hi, strict=True)):
            raise ValueError(f"MechanismFrame.view_hi_m must exceed view_lo_m on every axis, "
                             f"got {lo!r}..{hi!r}")  # fmt: skip
        object.__setattr__(self, "view_lo_m", lo)
        object.__setattr__(self, "view_hi_m", hi)
        object.__setattr__(self, "surfaces", tuple(self.surfaces))
        object.__setattr__(self, "joints", tuple(self.joints))
        object.__setattr__(self, "codes", tuple(self.codes))
        object.__setattr__(self, "stop_codes", tuple(tuple(c) for c in self.stop_codes))
        object.__setattr__(self, "status_lines", tuple(str(t) for t in self.status_lines))
        if self.stop_codes and len(self.stop_codes) != len(self.joints):
            raise ValueError(f"MechanismFrame.stop_codes: one pair per joint ({len(self.joints)}), "
                             f"got {len(self.stop_codes)}")  # fmt: skip
        for s in self.surfaces:
            if not isinstance(s, zones.Plane | zones.Box):
                raise ValueError(f"MechanismFrame.surfaces: not a Plane or Box: {s!r}")
        for j in self.joints:
            if not isinstance(j, JointReading):
                raise ValueError(f"MechanismFrame.joints: not a JointReading: {j!r}")
        if self.zone is not None and not isinstance(self.zone, CubeZone | SphereZone):
            raise ValueError(f"MechanismFrame.zone must be a CubeZone, SphereZone or None, "
                             f"got {self.zone!r}")  # fmt: skip
        if self.codes and len(self.codes) != len(self.joints):
            raise ValueError(f"MechanismFrame.codes: one per joint ({len(self.joints)}), "
                             f"got {len(self.codes)}")  # fmt: skip
        for c in self.codes:
            if c is not None and (
                isinstance(c, bool) or not isinstance(c, int) or not 0 <= c <= 255
            ):
                raise ValueError(
                    f"MechanismFrame.codes: a code is a byte 0..255 or None, got {c!r}"
                )

    @property
    def tip_m(self) -> Vec3:
        return self.chain_m[-1]


def zone_hit(frame: MechanismFrame) -> bool:
    """A surface is inside DECAFF-B's zone about the tip (False with no zone)."""
    z = frame.zone
    if z is None:
        return False
    if isinstance(z, CubeZone):
        return zones.cube_zone_hit(frame.surfaces, frame.tip_m, z.half_m)
    return zones.sphere_zone_hit(frame.surfaces, frame.tip_m, z.radius_m)


def nearest_surface(frame: MechanismFrame) -> tuple[int, float] | None:
    """``(index, signed distance m)`` of the surface nearest the tip (< 0: inside); None
    with no surfaces."""
    best: tuple[int, float] | None = None
    for i, s in enumerate(frame.surfaces):
        d = s.signed_distance_m(frame.tip_m)
        if best is None or d < best[1]:
            best = (i, d)
    return best


# -- layout and projection -----------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ViewLayout:
    """Where the two panels and the HUD go in a ``width`` x ``height`` window (px, y up);
    the HUD has room for ``hud_lines`` lines of text."""

    width: int = 1000
    height: int = 660
    hud_lines: int = 4

    @property
    def hud_rect(self) -> tuple[float, float, float, float]:
        return (10.0, 10.0, self.width - 20.0, 14.0 + 26.0 * self.hud_lines)

    def panel_rects(self) -> tuple[tuple[float, float, float, float], ...]:
        """(top view, side view) panels: room on the left and below for tick labels."""
        y0 = 10.0 + self.hud_rect[3] + 46.0
        h = self.height - y0 - 30.0
        w = (self.width - 2 * 62.0 - 20.0) / 2
        side = min(w, h)
        return ((62.0, y0, side, side), (62.0 + w + 62.0 + 10.0, y0, side, side))


@dataclass(frozen=True, slots=True)
class Projection:
    """An orthographic view: metres on axes ``axes`` (u, v) to pixels in ``rect``.

    ``depth_axis``: the axis looked along (the section is at the tip's value on it).
    ``origin_px``: the pixel of ``(lo_u, lo_v)``; ``px_per_m``: the scale.
    """

    name: str
    axes: tuple[int, int]
    depth_axis: int
    rect: tuple[float, float, float, float]
    lo_m: tuple[float, float]
    hi_m: tuple[float, float]
    origin_px: Point
    px_per_m: float

    def uv(self, p: Vec3) -> tuple[float, float]:
        return (p[self.axes[0]], p[self.axes[1]])

    def uv_to_px(self, u: float, v: float) -> Point:
        s = self.px_per_m
        return (
            self.origin_px[0] + (u - self.lo_m[0]) * s,
            self.origin_px[1] + (v - self.lo_m[1]) * s,
        )

    def to_px(self, p: Vec3) -> Point:
        """A 3-D point (m) in this view's pixels (its depth coordinate dropped)."""
        return self.uv_to_px(*self.uv(p))

    @property
    def box_px(self) -> tuple[float, float, float, float]:
        """The view box's rectangle in pixels ``(x0, y0, x1, y1)``."""
        x0, y0 = self.uv_to_px(*self.lo_m)
        x1, y1 = self.uv_to_px(*self.hi_m)
        return (x0, y0, x1, y1)


def projections(
    lo_m: Vec3, hi_m: Vec3, layout: ViewLayout | None = None
) -> tuple[Projection, Projection]:
    """The top (x-y) and side (x-z) views of the box ``lo_m..hi_m``, one scale for both
    (the largest that fits every span in its panel), each centred in its panel."""
    layout = layout or ViewLayout()
    top_r, side_r = layout.panel_rects()
    spans = [hi_m[i] - lo_m[i] for i in range(3)]
    s = min(top_r[2] / spans[0], top_r[3] / spans[1], side_r[2] / spans[0], side_r[3] / spans[2])
    out = []
    for name, axes, depth, r in (("top", (0, 1), 2, top_r), ("side", (0, 2), 1, side_r)):
        su, sv = spans[axes[0]] * s, spans[axes[1]] * s
        origin = (r[0] + (r[2] - su) / 2, r[1] + (r[3] - sv) / 2)
        out.append(
            Projection(name, axes, depth, r, (lo_m[axes[0]], lo_m[axes[1]]),
                       (hi_m[axes[0]], hi_m[axes[1]]), origin, s)
        )  # fmt: skip
    return out[0], out[1]


# -- clipping (in a view's metres) ----------------------------------------------------


def _clip_polygon(
    poly: Sequence[tuple[float, float]], a: float, b: float, k: float
) -> list[tuple[float, float]]:
    """Sutherland-Hodgman: the part of ``poly`` where ``a u + b v <= k``."""
    out: list[tuple[float, float]] = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        fp, fq = a * p[0] + b * p[1] - k, a * q[0] + b * q[1] - k
        if fp <= 0.0:
            out.append(p)
        if (fp < 0.0 < fq) or (fq < 0.0 < fp):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _plane_line(plane: zones.Plane, view: Projection, depth_m: float) -> tuple[float, float, float]:
    """The plane's section at ``depth_m`` as ``a u + b v = k`` (solid where ``< k``)."""
    n, c = plane.normal, plane.point_m
    u, v = view.axes
    d = view.depth_axis
    k = n[0] * c[0] + n[1] * c[1] + n[2] * c[2] - n[d] * depth_m
    return n[u], n[v], k


def plane_section_m(
    plane: zones.Plane, view: Projection, depth_m: float
) -> list[tuple[float, float]]:
    """The plane's solid side within the view box, cut at ``depth_m``, as a convex polygon
    in the view's (u, v) metres (empty: no solid in view)."""
    (u0, v0), (u1, v1) = view.lo_m, view.hi_m
    a, b, k = _plane_line(plane, view, depth_m)
    poly = _clip_polygon([(u0, v0), (u1, v0), (u1, v1), (u0, v1)], a, b, k)
    return poly if len(poly) >= 3 else []


def _clip_segment(
    p: tuple[float, float], q: tuple[float, float], lo: tuple[float, float], hi: tuple[float, float]
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Liang-Barsky: the part of ``p..q`` inside the rectangle ``lo..hi`` (None: none)."""
    t0, t1 = 0.0, 1.0
    du, dv = q[0] - p[0], q[1] - p[1]
    for pk, qk in (
        (-du, p[0] - lo[0]),
        (du, hi[0] - p[0]),
        (-dv, p[1] - lo[1]),
        (dv, hi[1] - p[1]),
    ):
        if pk == 0.0:
            if qk < 0.0:
                return None
            continue
        t = qk / pk
        if pk < 0.0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return None
    return ((p[0] + t0 * du, p[1] + t0 * dv), (p[0] + t1 * du, p[1] + t1 * dv))


def face_segment_m(
    plane: zones.Plane, view: Projection, depth_m: float
) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The plane's face (its trace at ``depth_m``) clipped to the view box, in (u, v)
    metres; None when the face is not in view (or the plane is parallel to the view)."""
    a, b, k = _plane_line(plane, view, depth_m)
    norm2 = a * a + b * b
    if norm2 < 1e-18:
        return None
    p0 = (a * k / norm2, b * k / norm2)
    span = 4.0 * max(
        abs(x) for x in (*view.lo_m, *view.hi_m, p0[0], p0[1], 1e-3)
    )  # reaches past the box from p0, whatever the box
    direction = (-b / math.sqrt(norm2), a / math.sqrt(norm2))
    p = (p0[0] - span * direction[0], p0[1] - span * direction[1])
    q = (p0[0] + span * direction[0], p0[1] + span * direction[1])
    return _clip_segment(p, q, view.lo_m, view.hi_m)


def _px_segment(view: Projection, a: Vec3, b: Vec3) -> tuple[Point, Point] | None:
    """``a..b`` (m) projected and clipped to the view box, in pixels."""
    clipped = _clip_segment(view.uv(a), view.uv(b), view.lo_m, view.hi_m)
    if clipped is None:
        return None
    return view.uv_to_px(*clipped[0]), view.uv_to_px(*clipped[1])


def _inside(view: Projection, p: Vec3) -> bool:
    u, v = view.uv(p)
    return view.lo_m[0] <= u <= view.hi_m[0] and view.lo_m[1] <= v <= view.hi_m[1]


# -- building the frame ------------------------------------------------------------------


def _mm(x_m: float) -> str:
    text = f"{x_m * 1e3:.1f}"
    return "0.0" if text == "-0.0" else text


def _vec_mm(v: Vec3) -> str:
    return "(" + ", ".join(_mm(c) for c in v) + ") mm"


def tick_step_mm(span_mm: float, max_ticks: int = 8) -> float:
    """The smallest 1-2-5 step (mm) giving at most ``max_ticks`` intervals over ``span_mm``."""
    step = 10.0 ** math.floor(math.log10(max(span_mm, 1e-6) / max_ticks))
    while span_mm / step > max_ticks:
        for m in (2.0, 5.0, 10.0):
            if span_mm / (step * m) <= max_ticks:
                step *= m
                break
        else:
            step *= 10.0
    return step


def _axes(view: Projection, depth_m: float) -> tuple[list[Shape], list[Shape]]:
    """(grid lines and tick marks, labels) of one view."""
    x0, y0, x1, y1 = view.box_px
    lines: list[Shape] = []
    labels: list[Shape] = []
    for k, axis in enumerate(view.axes):
        lo, hi = view.lo_m[k] * 1e3, view.hi_m[k] * 1e3
        step = tick_step_mm(hi - lo)
        first = math.ceil(lo / step - 1e-9)
        n = int(math.floor(hi / step + 1e-9)) - first + 1
        for i in range(max(n, 0)):
            mm = (first + i) * step
            if k == 0:
                px = view.uv_to_px(mm * 1e-3, view.lo_m[1])[0]
                lines.append(Segment((px, y0), (px, y1), 1.0, GRID))
                lines.append(Segment((px, y0 - 5.0), (px, y0), 1.0, DIM))
                labels.append(Text(px, y0 - 17.0, f"{mm:g}", 8, DIM, anchor_x="center"))
            else:
                py = view.uv_to_px(view.lo_m[0], mm * 1e-3)[1]
                lines.append(Segment((x0, py), (x1, py), 1.0, GRID))
                lines.append(Segment((x0 - 5.0, py), (x0, py), 1.0, DIM))
                labels.append(Text(x0 - 8.0, py - 3.0, f"{mm:g}", 8, DIM, anchor_x="right"))
        name = AXIS_NAMES[axis]
        if k == 0:
            labels.append(Text(x1, y0 - 32.0, f"{name} (mm)", 9, TEXT, anchor_x="right"))
        else:
            labels.append(Text(x0 - 8.0, y1 + 8.0, f"{name} (mm)", 9, TEXT, anchor_x="right"))
    for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
                 ((x0, y1), (x0, y0))):  # fmt: skip
        lines.append(Segment(a, b, 1.0, DIM))
    title = ("top view (x-y)" if view.name == "top" else "side view (x-z)") + (
        f", section at {AXIS_NAMES[view.depth_axis]} = {_mm(depth_m)} mm"
    )
    labels.append(Text(view.rect[0], view.rect[1] + view.rect[3] + 10.0, title, 10, TEXT))
    return lines, labels


def _surfaces(
    frame: MechanismFrame, view: Projection, depth_m: float
) -> tuple[list[Shape], list[Shape]]:
    """(fills, faces and outlines) of the surfaces in one view."""
    fills: list[Shape] = []
    faces: list[Shape] = []
    for s in frame.surfaces:
        if isinstance(s, zones.Plane):
            poly = plane_section_m(s, view, depth_m)
            if poly:
                fills.append(Polygon(tuple(view.uv_to_px(u, v) for u, v in poly), RIGID))
            face = face_segment_m(s, view, depth_m)
            if face is not None and poly:
                faces.append(Segment(view.uv_to_px(*face[0]), view.uv_to_px(*face[1]), 3.0,
                                     SURFACE_FACE))  # fmt: skip
            continue
        lo, hi = s.lo, s.hi
        d = view.depth_axis
        cut = lo[d] <= depth_m <= hi[d]
        (u, v) = view.axes
        u0, v0 = max(lo[u], view.lo_m[0]), max(lo[v], view.lo_m[1])
        u1, v1 = min(hi[u], view.hi_m[0]), min(hi[v], view.hi_m[1])
        if u0 >= u1 or v0 >= v1:
            continue  # out of view
        (px0, py0), (px1, py1) = view.uv_to_px(u0, v0), view.uv_to_px(u1, v1)
        if cut:
            fills.append(Rect(px0, py0, px1 - px0, py1 - py0, RIGID))
        colour, width = (SURFACE_FACE, 2.0) if cut else (BOX_BEHIND, 2.0)
        # the outline: only the box's own edges (an edge cut off by the view box is not one)
        corners = ((lo[u], lo[v]), (hi[u], lo[v]), (hi[u], hi[v]), (lo[u], hi[v]))
        for i in range(4):
            seg = _clip_segment(corners[i], corners[(i + 1) % 4], view.lo_m, view.hi_m)
            if seg is not None:
                faces.append(Segment(view.uv_to_px(*seg[0]), view.uv_to_px(*seg[1]), width, colour))
    return fills, faces


def _zone(frame: MechanismFrame, view: Projection, colour: Color) -> list[Shape]:
    z = frame.zone
    if z is None:
        return []
    tip = frame.tip_m
    pts: list[Vec3] = []
    if isinstance(z, CubeZone):
        hu, hv = z.half_m[view.axes[0]], z.half_m[view.axes[1]]
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = list(tip)
            p[view.axes[0]] += su * hu
            p[view.axes[1]] += sv * hv
            pts.append((p[0], p[1], p[2]))
    else:
        n = 64
        for i in range(n):
            a = 2.0 * math.pi * i / n
            p = list(tip)
            p[view.axes[0]] += z.radius_m * math.cos(a)
            p[view.axes[1]] += z.radius_m * math.sin(a)
            pts.append((p[0], p[1], p[2]))
    out: list[Shape] = []
    for i in range(len(pts)):
        seg = _px_segment(view, pts[i], pts[(i + 1) % len(pts)])
        if seg is not None:
            out.append(Segment(seg[0], seg[1], 2.0, colour))
    return out


def _mechanism(frame: MechanismFrame, view: Projection) -> tuple[list[Shape], list[Shape]]:
    """(links, base and joint dots) of one view."""
    links: list[Shape] = []
    joints: list[Shape] = []
    chain = frame.chain_m
    for a, b in zip(chain, chain[1:], strict=False):
        seg = _px_segment(view, a, b)
        if seg is not None:
            links.append(Segment(seg[0], seg[1], 7.0, LINK))
    if len(chain) > 1 and _inside(view, chain[0]):
        x, y = view.to_px(chain[0])
        joints.append(Rect(x - 7.0, y - 7.0, 14.0, 14.0, DIM))
    for p in chain[1:-1]:
        if _inside(view, p):
            joints.append(Circle(view.to_px(p), 6.0, JOINT))
    return links, joints


def _arrow(frame: MechanismFrame, view: Projection) -> list[Shape]:
    tip = frame.tip_m
    d = frame.precontact_m
    end = (tip[0] + d[0], tip[1] + d[1], tip[2] + d[2])
    seg = _px_segment(view, tip, end)
    if seg is None:
        return []
    (x0, y0), (x1, y1) = view.to_px(tip), view.to_px(end)
    length = math.hypot(x1 - x0, y1 - y0)
    if length < 1.0:  # (almost) along the depth axis: nothing to draw in this view
        return []
    out: list[Shape] = [Segment(seg[0], seg[1], 2.0, ARROW)]
    if _inside(view, end):
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        head = min(10.0, 0.6 * length)
        bx, by = x1 - ux * head, y1 - uy * head
        out.append(Polygon(((x1, y1), (bx - uy * head * 0.45, by + ux * head * 0.45),
                            (bx + uy * head * 0.45, by - ux * head * 0.45)), ARROW))  # fmt: skip
    return out


def _surface_name(frame: MechanismFrame, index: int) -> str:
    s = frame.surfaces[index]
    kind = "plane" if isinstance(s, zones.Plane) else "box"
    same = [i for i, t in enumerate(frame.surfaces) if type(t) is type(s)]
    return f"{kind} {same.index(index) + 1}"


def hud_lines(frame: MechanismFrame, hit: bool) -> list[tuple[str, Color]]:
    """The HUD's text lines and colours (top to bottom)."""
    lines: list[tuple[str, Color]] = []
    near = nearest_surface(frame)
    tip = f"{frame.mechanism}: tip {_vec_mm(frame.tip_m)}"
    lo, hi = frame.view_lo_m, frame.view_hi_m
    if not all(lo[i] <= frame.tip_m[i] <= hi[i] for i in range(3)):
        tip += " (outside the view)"
    if near is None:
        lines.append((f"{tip}; no surfaces", TEXT))
    elif near[1] < 0.0:
        lines.append((f"{tip}; penetration {_mm(-near[1])} mm into {_surface_name(frame, near[0])}",
                      BAD))  # fmt: skip
    else:
        lines.append((f"{tip}; nearest surface {_surface_name(frame, near[0])} at "
                      f"{_mm(near[1])} mm", TEXT))  # fmt: skip
    parts = []
    for i, j in enumerate(frame.joints):
        if frame.stop_codes:
            upper, lower = frame.stop_codes[i]
            parts.append(f"{j.label()} [{upper}|{lower}]")
            continue
        code = frame.codes[i] if frame.codes else None
        parts.append(f"{j.label()} [code {'-' if code is None else code}]")
    head = "joints [A|B]: " if frame.stop_codes else "joints: "
    lines.append((head + "   ".join(parts), TEXT))
    d = frame.precontact_m
    length = math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
    lines.append((f"pre-contact (dx, dy, dz) = {_vec_mm(d)}, |d| = {_mm(length)} mm", ARROW))
    z = frame.zone
    state = "HIT" if hit else "clear"
    colour = ZONE_HIT if hit else ZONE_CLEAR
    if isinstance(z, CubeZone):
        sides = " x ".join(_mm(2.0 * h) for h in z.half_m)
        lines.append((f"DECAFF-B zone: cube (2dx, 2dy, 2dz) = {sides} mm: {state}", colour))
    elif isinstance(z, SphereZone):
        lines.append((f"DECAFF-B zone: sphere r = {_mm(z.radius_m)} mm: {state}", colour))
    else:
        lines.append(("zone: none", DIM))
    lines += [(text, TEXT) for text in frame.status_lines]
    return lines


def build_mechanism_frame(frame: MechanismFrame, layout: ViewLayout | None = None) -> Layers:
    """The shapes of one frame as :data:`N_LAYERS` layers, back to front; layer 0 starts
    with one full-window background :class:`Rect` (the window's clear colour)."""
    layout = layout or ViewLayout()
    layers: Layers = [[] for _ in range(N_LAYERS)]
    layers[0].append(Rect(0.0, 0.0, float(layout.width), float(layout.height), BACKGROUND))
    hit = zone_hit(frame)
    zone_colour = ZONE_HIT if hit else ZONE_CLEAR
    near = nearest_surface(frame)
    inside = near is not None and near[1] < 0.0
    tip = frame.tip_m
    for view in projections(frame.view_lo_m, frame.view_hi_m, layout):
        x0, y0, x1, y1 = view.box_px
        layers[0].append(Rect(x0, y0, x1 - x0, y1 - y0, PANEL))
        depth = tip[view.depth_axis]
        grid, labels = _axes(view, depth)
        layers[1] += grid
        fills, faces = _surfaces(frame, view, depth)
        layers[2] += fills
        layers[3] += faces
        layers[4] += _zone(frame, view, zone_colour)
        links, joints = _mechanism(frame, view)
        layers[5] += links
        layers[6] += joints
        layers[7] += _arrow(frame, view)
        if _inside(view, tip):  # a dark ring under the tip: visible on a red wall too
            layers[8].append(Circle(view.to_px(tip), 7.5, BACKGROUND))
            layers[9].append(Circle(view.to_px(tip), 5.0, TIP_CONTACT if inside else TIP_FREE))
        layers[10] += labels
    hx, hy, hw, hh = layout.hud_rect
    layers[0].append(Rect(hx, hy, hw, hh, PANEL))
    for i, (text, colour) in enumerate(hud_lines(frame, hit)):
        layers[10].append(Text(hx + 10.0, hy + hh - 24.0 - 26.0 * i, text, 11, colour))
    return layers


def flatten(layers: Layers) -> list[Shape]:
    """All shapes, back to front."""
    return [s for layer in layers for s in layer]
