"""3-D pre-contact zones: planes and boxes, the analog (dx, dy, dz), the
per-axis distances and DECAFF-B's bounding cube and sphere."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.zones import (
    Box,
    Plane,
    axis_precontact_m,
    cube_zone_flags,
    cube_zone_hit,
    nearest,
    sphere_zone_hit,
)

coord = st.floats(-0.3, 0.3, allow_nan=False)
point = st.tuples(coord, coord, coord)
unit = st.tuples(*(st.floats(-1.0, 1.0, allow_nan=False),) * 3).filter(
    lambda n: math.sqrt(sum(c * c for c in n)) > 0.1
)
half = st.tuples(*(st.floats(0.001, 0.1, allow_nan=False),) * 3)
planes = st.builds(Plane, point, unit)
boxes = st.builds(Box, point, half)
shapes = st.one_of(planes, boxes)


def _add(p, d, t=1.0):
    return tuple(p[i] + t * d[i] for i in range(3))


def _norm(v):
    return math.sqrt(sum(c * c for c in v))


def test_plane_sign_convention_and_displacement() -> None:
    wall = Plane((0.1, 0.0, 0.0), (-1.0, 0.0, 0.0))  # solid beyond x = 0.1
    assert wall.signed_distance_m((0.08, 0.3, -1.0)) == pytest.approx(0.02)
    assert wall.signed_distance_m((0.12, 0.0, 0.0)) == pytest.approx(-0.02)
    assert wall.displacement_m((0.08, 0.0, 0.0)) == pytest.approx((0.02, 0.0, 0.0))
    assert wall.ray_distance_m((0.08, 0.0, 0.0), 0, 1) == pytest.approx(0.02)
    assert wall.ray_distance_m((0.08, 0.0, 0.0), 0, -1) == math.inf
    assert wall.ray_distance_m((0.08, 0.0, 0.0), 1, 1) == math.inf  # parallel
    assert wall.ray_distance_m((0.2, 0.0, 0.0), 1, 1) == 0.0  # inside


def test_box_distances_faces_edges_and_inside() -> None:
    box = Box((0.0, 0.0, 0.0), (0.01, 0.02, 0.03))
    assert box.signed_distance_m((0.015, 0.0, 0.0)) == pytest.approx(0.005)
    assert box.signed_distance_m((0.013, 0.024, 0.0)) == pytest.approx(0.005)  # edge: 3-4-5
    assert box.signed_distance_m((0.0, 0.0, 0.0)) == pytest.approx(-0.01)  # nearest face x
    assert box.displacement_m((0.0, 0.0, 0.0)) == pytest.approx((0.01, 0.0, 0.0))
    assert box.ray_distance_m((-0.05, 0.0, 0.0), 0, 1) == pytest.approx(0.04)
    assert box.ray_distance_m((-0.05, 0.025, 0.0), 0, 1) == math.inf  # misses above
    assert box.ray_distance_m((-0.05, 0.0, 0.0), 0, -1) == math.inf  # moving away


def test_bad_input_names_the_argument() -> None:
    with pytest.raises(ValueError, match="Plane.normal"):
        Plane((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="Box.half_m"):
        Box((0.0, 0.0, 0.0), (0.01, -0.01, 0.01))
    with pytest.raises(ValueError, match="Box.center_m"):
        Box((math.nan, 0.0, 0.0), (0.01, 0.01, 0.01))
    wall = Plane((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="p must be finite"):
        wall.signed_distance_m((math.inf, 0.0, 0.0))
    with pytest.raises(ValueError, match="axis"):
        wall.ray_distance_m((0.0, 0.0, 0.0), 3, 1)
    with pytest.raises(ValueError, match="radius_m"):
        sphere_zone_hit([wall], (0.0, 0.0, 0.0), math.nan)


@settings(max_examples=300, deadline=None)
@given(shapes, point)
def test_displacement_reaches_the_surface_and_matches_the_distance(shape, p) -> None:
    s = shape.signed_distance_m(p)
    d = shape.displacement_m(p)
    assert math.isfinite(s) and all(math.isfinite(c) for c in d)
    assert _norm(d) == pytest.approx(abs(s), abs=1e-12)
    assert shape.signed_distance_m(_add(p, d)) == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(boxes, point)
def test_box_sign_is_containment(box, p) -> None:
    inside = all(abs(p[i] - box.center_m[i]) < box.half_m[i] for i in range(3))
    outside = any(abs(p[i] - box.center_m[i]) > box.half_m[i] for i in range(3))
    s = box.signed_distance_m(p)
    assert (s < 0) == inside or not (inside or outside)
    assert (s > 0) == outside or not (inside or outside)


@settings(max_examples=300, deadline=None)
@given(shapes, point, st.integers(0, 2), st.sampled_from([1, -1]))
def test_ray_distance_lands_on_the_surface_and_is_never_short(shape, p, axis, sign) -> None:
    t = shape.ray_distance_m(p, axis, sign)
    s = shape.signed_distance_m(p)
    assert t >= 0.0 and not math.isnan(t)
    if s <= 0.0:
        assert t == 0.0
        return
    assert t >= s - 1e-12  # no straight path is shorter than the nearest point
    if math.isfinite(t):
        e = [0.0, 0.0, 0.0]
        e[axis] = float(sign)
        assert shape.signed_distance_m(_add(p, e, t)) == pytest.approx(0.0, abs=1e-9)
        assert shape.signed_distance_m(_add(p, e, 0.999 * t)) > 0.0


@settings(max_examples=300, deadline=None)
@given(st.lists(shapes, min_size=1, max_size=3), point, st.floats(0.0, 0.2))
def test_cube_contains_sphere(shape_list, p, r) -> None:
    if sphere_zone_hit(shape_list, p, r):
        assert cube_zone_hit(shape_list, p, (r, r, r))


@settings(max_examples=300, deadline=None)
@given(st.lists(shapes, min_size=1, max_size=3), point, half)
def test_cube_is_the_union_of_its_halves_and_agrees_with_the_distance(shape_list, p, h) -> None:
    hit = cube_zone_hit(shape_list, p, h)
    flags = cube_zone_flags(shape_list, p, h)
    for up, down in flags:
        assert (up or down) == hit  # the two halves along any axis make the cube
    nearest_d = min(s.signed_distance_m(p) for s in shape_list)
    if nearest_d <= min(h):  # the inscribed sphere reaches a shape
        assert hit
    if nearest_d > _norm(h):  # the circumscribed sphere misses every shape
        assert not hit
    (up, down) = axis_precontact_m(shape_list, p)
    for i in range(3):  # a shape this close along an axis is inside that half
        if up[i] <= h[i]:
            assert flags[i][0]
        if down[i] <= h[i]:
            assert flags[i][1]


def test_cube_flags_pick_the_side_of_a_wall() -> None:
    wall = Plane((0.1, 0.0, 0.0), (-1.0, 0.0, 0.0))
    p = (0.095, 0.0, 0.0)
    flags = cube_zone_flags([wall], p, (0.01, 0.01, 0.01))
    assert flags[0] == (True, False)  # only ahead in +x
    assert flags[1] == (True, True) and flags[2] == (True, True)  # the wall spans y and z
    assert not cube_zone_hit([wall], (0.08, 0.0, 0.0), (0.01, 0.01, 0.01))
    assert nearest([wall, Box((0.0, 0.0, 0.0), (0.01, 0.01, 0.01))], p) is wall
