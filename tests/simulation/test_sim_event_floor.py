"""The exact stepper's event search cannot miss a crossing above its floor.

Checked against :class:`simulation.reference_driver.ReferenceWorld`, an
event-located DOP853 on its own loop and its own right-hand side: the finger
toggled every millisecond against a stiff drum (the case whose fast real
decay the old one-radian pieces ignored: 28 events where there are 170), a
penetration just above the stated floor, and a release from rest on the
surface whose result must not depend on ``max_step_s``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from simulation import switch_bound
from simulation.events import PENETRATION_FLOOR_M
from simulation.params import DrumParams, WorldParams, deg_to_m
from simulation.reference_driver import ReferenceWorld
from simulation.world import World

R = 0.08
TO_DEG = 180.0 / math.pi / R
EPS = float(np.finfo(float).eps)


def toggling(lo_deg: float, hi_deg: float, period_s: float = 1e-3):
    """The hand's intent jumps between two angles every ``period_s``."""
    lo, hi = deg_to_m(lo_deg, R), deg_to_m(hi_deg, R)

    def intent(t: float) -> tuple[float, float]:
        return (hi if int(math.floor(t / period_s + 1e-9)) % 2 == 0 else lo), 0.0

    return intent


def run(world, duration_s: float) -> np.ndarray:
    xs = []
    for k in range(1, int(round(duration_s / 1e-3)) + 1):
        world.advance_to(k * 1e-3)
        xs.append(world.s[2])
    return np.array(xs)


def rounding_floor_deg(steps: int, magnitude_m: float = 0.1) -> float:
    """eps x steps x magnitude, in degrees at the fingertip."""
    return EPS * steps * magnitude_m * TO_DEG


def test_toggling_force_finds_every_contact_of_the_reference() -> None:
    # the case: K = 1e5 N/m, B = 20 N s/m, the intent toggled every 1 ms
    params = WorldParams(drum="fixed", fixed_drum_deg=45.0, initial_deg=45.0)
    intent = toggling(40.0, 50.0)
    exact = World(params, intent, track_peak=True)
    ref = ReferenceWorld(params, intent, rtol=1e-13)
    xe, xr = run(exact, 0.12), run(ref, 0.12)
    n_ref = ref.observer.n_events
    assert n_ref >= 8  # the scene really bounces (10 contact events in 0.12 s)
    assert abs(exact.observer.n_events - n_ref) <= max(1, 0.01 * n_ref)
    err = float(np.max(np.abs(xe - xr))) * TO_DEG
    assert err <= 1e-9 + rounding_floor_deg(exact.observer.n_segments)
    peak_err = abs(exact.observer.peak_thimble_m - ref.observer.peak_thimble_m) * TO_DEG
    assert peak_err <= 1e-9


@settings(max_examples=8, deadline=None)
@given(
    k=st.floats(1e3, 1e6),
    b=st.floats(0.5, 50.0),
    depth_deg=st.floats(1.0, 8.0),
    period_ms=st.sampled_from([0.5, 1.0, 2.0]),
    start_deg=st.sampled_from([44.0, 45.0]),
)
@example(k=1e5, b=20.0, depth_deg=5.0, period_ms=1.0, start_deg=45.0)  # 7 events, not 9, before
def test_event_counts_match_the_independent_driver(k, b, depth_deg, period_ms, start_deg) -> None:
    drum = DrumParams(contact_stiffness_n_per_m=k, contact_damping_n_s_per_m=b)
    params = WorldParams(drum="fixed", fixed_drum_deg=45.0, initial_deg=start_deg, drum_params=drum)
    intent = toggling(45.0 - depth_deg, 45.0 + depth_deg, period_ms * 1e-3)
    exact = World(params, intent)
    ref = ReferenceWorld(params, intent, rtol=1e-11, track_peak=False)
    xe, xr = run(exact, 0.03), run(ref, 0.03)
    n_ref = ref.observer.n_events
    assert abs(exact.observer.n_events - n_ref) <= max(1, 0.01 * n_ref)
    assert float(np.max(np.abs(xe - xr))) * TO_DEG <= 1e-7  # the reference at rtol 1e-11


def _free_peak_m() -> float:
    """The toggled finger's highest point with the drum out of reach (independent driver)."""
    params = WorldParams(drum="fixed", fixed_drum_deg=179.0, initial_deg=44.0)
    ref = ReferenceWorld(params, toggling(40.0, 50.0), rtol=1e-13)
    run(ref, 0.02)
    assert ref.observer.n_events == 0
    return ref.observer.peak_thimble_m


def test_a_penetration_just_above_the_floor_is_found() -> None:
    peak = _free_peak_m()
    for depth_m, found in ((3.0 * PENETRATION_FLOOR_M, True), (-1e-10, False)):
        drum_deg = math.degrees((peak - depth_m) / R)
        params = WorldParams(drum="fixed", fixed_drum_deg=drum_deg, initial_deg=44.0)
        world = World(params, toggling(40.0, 50.0))
        run(world, 0.02)
        assert (world.observer.first_contact_s is not None) is found, depth_m
        assert (world.observer.n_events > 0) is found


def test_leaving_the_surface_from_rest_does_not_depend_on_the_step() -> None:
    # resting exactly on the drum (gap 0, at rest), then pulled away: the
    # release has g' = 0; it used to wait for the next breakpoint (1e-3 deg
    # between max_step_s 1e-3 and 1e-4)
    def away(t: float) -> tuple[float, float]:
        return deg_to_m(50.0, R), 0.0

    runs = []
    for max_step in (1e-3, 5e-4, 1e-4):
        params = WorldParams(
            drum="fixed", fixed_drum_deg=60.0, initial_deg=60.0, max_step_s=max_step
        )
        world = World(params, away)
        runs.append((run(world, 0.05), world.observer.n_segments))
        assert world.observer.n_events == 1 and not world.contact
    for xs, steps in runs[1:]:
        diff = float(np.max(np.abs(xs - runs[0][0]))) * TO_DEG
        assert diff <= max(1e-12, rounding_floor_deg(steps))
    ref = ReferenceWorld(
        WorldParams(drum="fixed", fixed_drum_deg=60.0, initial_deg=60.0), away, rtol=1e-13
    )
    xr = run(ref, 0.05)
    assert float(np.max(np.abs(runs[0][0] - xr))) * TO_DEG <= 1e-9


def test_stiff_damping_does_not_drift_against_radau() -> None:
    # contact B = 1e5 N s/m (eigenvalue -2e7 1/s), held in sustained contact:
    # the affine step's fixed entries drifted the quasi-static state (2.4e-9
    # deg in 0.1 s); the displacement form keeps it
    drum = DrumParams(contact_damping_n_s_per_m=1e5)
    params = WorldParams(drum="fixed", fixed_drum_deg=45.0, initial_deg=45.0, drum_params=drum)

    def hold(t: float) -> tuple[float, float]:
        return deg_to_m(50.0, R), 0.0

    exact = World(params, hold)
    ref = ReferenceWorld(
        params, hold, method="Radau", rtol=1e-10, atol=1e-16, solver_max_step_s=1e-3
    )
    xe, xr = run(exact, 0.1), run(ref, 0.1)
    assert exact.contact and exact.observer.n_events == 0
    err = float(np.max(np.abs(xe - xr))) * TO_DEG
    assert err <= 1e-11 + rounding_floor_deg(exact.observer.n_segments)


@pytest.mark.parametrize("k", [1e3, 1e8])
def test_sustained_contact_costs_one_bound_per_step_whatever_the_stiffness(k, monkeypatch) -> None:
    # the old search cut a piece per radian of the contact oscillation
    # (141 per 1 ms step at K = 1e8: 818 ms for 1 s where K = 1e3 took 28 ms)
    calls = []
    upper = switch_bound.ModalPath.upper

    def counted(self, a, b, g_a):
        calls.append(b - a)
        return upper(self, a, b, g_a)

    monkeypatch.setattr(switch_bound.ModalPath, "upper", counted)
    drum = DrumParams(contact_stiffness_n_per_m=k)
    params = WorldParams(drum="fixed", fixed_drum_deg=45.0, initial_deg=45.0, drum_params=drum)
    world = World(params, lambda t: (deg_to_m(50.0, R), 0.0))
    world.advance_to(0.01)  # the start on the surface at rest is searched from offsets
    calls.clear()
    segments = world.observer.n_segments
    for i in range(11, 101):
        world.advance_to(i * 1e-3)
    assert world.contact and world.observer.n_events == 0
    assert len(calls) <= 1.05 * (world.observer.n_segments - segments)
