"""Per-joint pre-contact from 3-D shapes (the display's side): each
mechanism's distances bring the tip onto the surface, the inside rule, the
DECAFF-B flags' sides and the traditional depths as J^T F."""

from __future__ import annotations

import math

import pytest

from kinematics.joint_precontact import analog_precontact, traditional_depths, zone_flags
from kinematics.mechanisms import PrismaticGeometry, RevoluteGeometry, RRRGeometry, ThreePGeometry
from kinematics.zones import Box, Plane

WALL_X = [Plane((0.03, 0.0, 0.0), (-1.0, 0.0, 0.0))]
INF = math.inf


def test_prismatic_ray_both_ways() -> None:
    d = analog_precontact(PrismaticGeometry(), WALL_X, (0.01,))
    assert d.upper == pytest.approx((0.02,)) and d.lower == (INF,)
    slot = [Box((0.05, 0.0, 0.0), (0.01, 0.1, 0.1)), Box((-0.05, 0.0, 0.0), (0.01, 0.1, 0.1))]
    d = analog_precontact(PrismaticGeometry(), slot, (0.0,))
    assert d.upper == pytest.approx((0.04,)) and d.lower == pytest.approx((0.04,))


def test_revolute_arc_meets_the_wall_where_the_geometry_says() -> None:
    geom = RevoluteGeometry(0.08)
    wall = [Plane((0.0, 0.01, 0.0), (0.0, -1.0, 0.0))]  # y = 10 mm
    d = analog_precontact(geom, wall, (0.0,))
    assert d.upper[0] == pytest.approx(math.asin(0.01 / 0.08), abs=1e-11)
    assert d.lower == (INF,)  # turning clockwise moves the tip away


def test_3p_components_put_the_tip_on_the_nearest_point() -> None:
    slanted = [Plane((0.015, 0.0, 0.0), (-1.0, -1.0, 0.0))]
    q = (0.002, 0.001, 0.0)
    d = analog_precontact(ThreePGeometry(), slanted, q)
    tip = (q[0] + d.upper[0], q[1] + d.upper[1], q[2])
    assert slanted[0].signed_distance_m(tip) == pytest.approx(0.0, abs=1e-15)
    assert d.lower[:2] == (INF, INF) and d.upper[2] == d.lower[2] == INF  # z moves along it


@pytest.mark.parametrize("q_deg", [(40.0, -20.0, 0.0), (60.0, 10.0, 30.0), (8.0, 2.0, 0.0)])
def test_rrr_angles_put_the_tip_on_the_surface(q_deg) -> None:
    geom = RRRGeometry()
    q = tuple(math.radians(v) for v in q_deg)
    tip = geom.tip(q)
    wall = [Plane((tip[0] + 0.0002, 0.0, 0.0), (-1.0, 0.0, 0.0))]
    d = analog_precontact(geom, wall, q)
    alpha = [u if math.isfinite(u) else (-lo if math.isfinite(lo) else 0.0)
             for u, lo in zip(d.upper, d.lower, strict=True)]  # fmt: skip
    moved = geom.tip(tuple(a + b for a, b in zip(q, alpha, strict=True)))
    # joints under 5 % of the motion are left free; the rest meet the wall
    assert wall[0].signed_distance_m(moved) == pytest.approx(0.0, abs=0.05 * 0.0002)
    assert all(v >= 0.0 for v in d.upper + d.lower)


def test_rrr_target_out_of_reach_stops_nothing() -> None:
    geom = RRRGeometry()
    q = (0.0, 0.0, 0.0)  # stretched along x: 0.28 m
    d = analog_precontact(geom, [Plane((0.5, 0.0, 0.0), (-1.0, 0.0, 0.0))], q)
    assert d.upper == (INF,) * 3 and d.lower == (INF,) * 3


def test_inside_blocks_only_the_deeper_side() -> None:
    d = analog_precontact(PrismaticGeometry(), WALL_X, (0.031,))
    assert d.upper == (0.0,) and d.lower == (INF,)
    up, down = zone_flags(PrismaticGeometry(), WALL_X, (0.031,), 0.01)
    assert up == (True,) and down == (False,)


def test_zone_flags_sides() -> None:
    assert zone_flags(PrismaticGeometry(), WALL_X, (0.021,), 0.01) == ((True,), (False,))
    assert zone_flags(PrismaticGeometry(), WALL_X, (0.019,), 0.01) == ((False,), (False,))
    up, down = zone_flags(ThreePGeometry(), WALL_X, (0.025, 0.0, 0.0), 0.01)
    assert up == (True, False, False) and down == (False, False, False)
    geom = RRRGeometry()
    q = (math.radians(40.0), math.radians(-20.0), 0.0)
    tip = geom.tip(q)
    wall = [Plane((tip[0] + 0.008, 0.0, 0.0), (-1.0, 0.0, 0.0))]
    up, down = zone_flags(geom, wall, q, 0.01, kind="sphere")
    # +x at this pose: beta1 down (its column has x -r1 sin b1 < 0), beta2 up
    assert down[0] and up[1] and not (up[0] or down[1])
    assert not (up[2] or down[2])  # the base turns the tip along the wall
    assert zone_flags(geom, wall, q, 0.007, kind="sphere") == ((False,) * 3, (False,) * 3)
    with pytest.raises(ValueError, match="zone_m"):
        zone_flags(geom, wall, q, math.nan)


def test_traditional_depths_are_the_joint_torques_of_the_tip_force() -> None:
    geom = RRRGeometry()
    q = (math.radians(40.0), math.radians(-20.0), 0.0)
    tip = geom.tip(q)
    n = (-0.6, 0.0, -0.8)
    wall = [Plane((tip[0] - 0.001 * 0.6, 0.0, tip[2] - 0.001 * 0.8), n)]  # 1 mm inside
    up, down, pen = traditional_depths(geom, wall, q)
    assert pen == pytest.approx(0.001)
    j = geom.jacobian(q)
    for i in range(3):
        c = sum(j[r][i] * n[r] for r in range(3))  # J^T n: torque per newton
        signed = (down[i] if down[i] > 0 else 0.0) - (up[i] if up[i] > 0 else 0.0)
        assert signed == pytest.approx(c * pen, abs=1e-15)
    outside = [Plane((tip[0] + 0.001 * 0.6, 0.0, tip[2] + 0.001 * 0.8), n)]  # 1 mm short
    assert traditional_depths(geom, outside, q) == ((-1.0,) * 3, (-1.0,) * 3, 0.0)
