"""The demo's tip figures for a mechanism run (pure)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from demo.mechanism_summary import signed_distances_m, tip_metrics
from kinematics.zones import Box, Plane


def test_a_tip_stopped_short_of_a_wall() -> None:
    t = np.arange(0, 2.0, 0.001)
    sd = np.maximum(0.02 - 0.05 * t, 0.0004)  # approaches, held 0.4 mm short
    resisting = sd <= 0.0004 + 1e-12
    m = tip_metrics(t, sd, resisting)
    assert m["contact_error_mm"] == pytest.approx(0.4)
    assert m["max_penetration_mm"] == 0.0 and m["oscillation_mm"] == pytest.approx(0.0)
    assert m["rest_error_mm"] == pytest.approx(0.4) and m["contacts"] == 1
    assert m["first_contact_s"] == pytest.approx(0.392, abs=2e-3)


def test_a_bouncing_tip_counts_its_contacts_and_its_oscillation() -> None:
    t = np.arange(0, 1.0, 0.001)
    sd = -0.003 + 0.004 * np.sin(2 * math.pi * 8 * t)  # in and out of the wall
    m = tip_metrics(t, sd, sd < 0)
    assert m["max_penetration_mm"] == pytest.approx(7.0, abs=0.01)
    assert m["oscillation_mm"] == pytest.approx(8.0, abs=0.05)
    assert (
        m["contacts"] == 9 and m["contact_error_mm"] < 0
    )  # in at t = 0, then after each of 8 humps
    assert m["rest_error_mm"] == pytest.approx(-3.0, abs=0.1)


def test_never_resisted_and_bad_columns() -> None:
    t = np.linspace(0, 1, 11)
    m = tip_metrics(t, np.full(11, 0.01), np.zeros(11, bool))
    assert m["contact_error_mm"] is None and m["contacts"] == 0 and m["resist_cycles"] == 0
    with pytest.raises(ValueError, match="equal, non-empty"):
        tip_metrics(t, np.zeros(10), np.zeros(11, bool))
    with pytest.raises(ValueError, match="not finite"):
        tip_metrics(t, np.full(11, math.nan), np.zeros(11, bool))
    with pytest.raises(ValueError, match="settle_window_s"):
        tip_metrics(t, np.zeros(11), np.zeros(11, bool), settle_window_s=math.inf)


def test_signed_distances_take_the_nearest_shape() -> None:
    wall = Plane((0.04, 0.0, 0.0), (-1.0, 0.0, 0.0))
    box = Box((-0.045, 0.0, 0.0), (0.01, 0.02, 0.02))
    tips = np.array([[0.0, 0.0, 0.0], [0.041, 0.0, 0.0], [-0.04, 0.0, 0.0]])
    sd = signed_distances_m(tips, [wall, box])
    assert sd == pytest.approx([0.035, -0.001, -0.005])
    with pytest.raises(ValueError, match="at least one shape"):
        signed_distances_m(tips, [])
