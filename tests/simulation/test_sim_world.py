"""Hard cases for the exact world: finite, passive, refinement-invariant, O(eps)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from simulation.linear import LinearMode, compile_affine, discretise
from simulation.params import DrumParams, FingerParams, WallParams, WorldParams, deg_to_m
from simulation.world import World, build_mode
from tests.rounding import energy_bound, perturbed_steps

R = 0.08  # restated on purpose (shared.spec.DEVICE.fingertip_radius_m): tests own their numbers


def ramp(start_deg: float, speed_deg_s: float, stop_deg: float):
    """Intent: from start at constant speed, then hold at stop."""
    x0, xs = deg_to_m(start_deg, R), deg_to_m(stop_deg, R)
    v = deg_to_m(speed_deg_s, R)

    def intent(t: float) -> tuple[float, float]:
        x = x0 + v * t
        if (v >= 0 and x >= xs) or (v < 0 and x <= xs):
            return xs, 0.0
        return x, v

    return intent


def fixed_wall_world(
    k: float = 1e5,
    b: float = 20.0,
    thimble_kg: float = 0.005,
    bone_kg: float = 0.02,
    surface_deg: float = 60.0,
    speed_deg_s: float = 500.0,
    max_step_s: float = 1e-3,
    start_deg: float = 20.0,
) -> World:
    finger = FingerParams(bone_mass_kg=bone_kg, thimble_mass_kg=thimble_kg, radius_m=R)
    drum = DrumParams(contact_stiffness_n_per_m=k, contact_damping_n_s_per_m=b)
    params = WorldParams(
        finger=finger,
        drum_params=drum,
        drum="fixed",
        fixed_drum_deg=surface_deg,
        initial_deg=start_deg,
        max_step_s=max_step_s,
    )
    stop = min(surface_deg + 30.0, 200.0) if speed_deg_s > 0 else surface_deg - 30.0
    return World(params, ramp(start_deg, speed_deg_s, stop), track_energy=True, track_peak=True)


def energy_tol(world: World) -> float:
    scale = abs(world.observer.work_external_j) + world.observer.dissipated_j + 1e-6
    return 1e-9 * scale


# --------------------------------------------------------------------- linear


@settings(max_examples=40, deadline=None)
@given(
    k=st.floats(0.0, 1e6),
    b=st.floats(0.0, 1e4),
    m=st.floats(1e-4, 0.05),
    h=st.sampled_from([1e-5, 1e-4, 1e-3, 1.0 / 11.0]),
    contact=st.booleans(),
    kind=st.sampled_from(["fixed", "free", "servo"]),
)
@example(k=1e6, b=1e4, m=1e-4, h=1e-3, contact=True, kind="servo")
@example(k=0.0, b=0.0, m=1e-4, h=1.0 / 11.0, contact=True, kind="free")
def test_one_step_of_2h_equals_two_of_h(k, b, m, h, contact, kind) -> None:
    one, two, scale = two_ways(k, b, m, h, contact, kind)
    assert np.all(np.isfinite(one))
    assert np.max(np.abs(one - two)) <= energy_bound(1e-10, scale, 2, scale)


def two_ways(k, b, m, h, contact, kind):
    """A mode's state after 2h in one step and in two, and their scale."""
    finger = FingerParams(thimble_mass_kg=m, bone_mass_kg=max(m, 1e-4))
    drum = DrumParams(contact_stiffness_n_per_m=k, contact_damping_n_s_per_m=b)
    mode = build_mode(finger, drum, False, contact, kind)
    s0 = (0.01, 0.3, 0.011, -0.2, 0.012, 0.1)
    u = (1.0, -2.0, 3.0)
    one = np.array(mode.state_at(s0, u, 2 * h))
    two = np.array(mode.state_at(mode.state_at(s0, u, h), u, h))
    return one, two, np.max(np.abs(one)) + np.max(np.abs(s0)) + 1.0


@pytest.mark.parametrize("kind", ["fixed", "free", "servo"])
def test_the_residual_bound_catches_a_step_matrix_off_by_1e_9(kind: str) -> None:
    """The bound above, with every step matrix scaled by 1 + 1e-9: it fails
    (measured in units of the bound, clean / perturbed: 6e-6 / 2.4 at worst)."""
    with perturbed_steps(1e-9):
        one, two, scale = two_ways(1e4, 10.0, 0.01, 1e-3, True, kind)
    assert np.max(np.abs(one - two)) > energy_bound(1e-10, scale, 2, scale)


def test_compiled_step_matches_matrix_product() -> None:
    mode = build_mode(FingerParams(), DrumParams(), False, True, "servo")
    phi, gamma = discretise(mode.a, mode.b, 1e-3)
    step = compile_affine(phi, gamma)
    s = (0.01, 0.2, 0.012, 0.1, 0.013, 0.0)
    u = (3.0, -1.0, 50.0)
    ref = phi @ np.array(s) + gamma @ np.array(u)
    assert np.allclose(step(s, u), ref, rtol=1e-14, atol=1e-18)


def test_decoupled_blocks_stay_exactly_decoupled() -> None:
    mode = build_mode(FingerParams(), DrumParams(), False, False, "fixed")
    phi, gamma = discretise(mode.a, mode.b, 1e-3)
    assert phi[4, 4] == 1.0 and phi[5, 5] == 1.0
    assert not phi[4, :4].any() and not phi[:4, 4:].any() and not gamma[4:].any()


def test_linear_mode_energy_and_dissipation_balance() -> None:
    # a free damped oscillator: dE = -D exactly
    a = np.array([[0.0, 1.0], [-100.0, -0.5]])
    b = np.zeros((2, 1))
    mode = LinearMode(a, b, np.diag([100.0, 1.0]), np.diag([0.0, 0.5]))
    s0 = (0.1, 0.0)
    s1 = mode.step(s0, (0.0,), 0.3)
    d = mode.dissipated(s0, (0.0,), 0.3)
    change = mode.energy(s1) - mode.energy(s0)
    assert abs(change + d) <= energy_bound(1e-10, d, 1, mode.energy(s0))


# ---------------------------------------------------------------- hard cases


@settings(max_examples=40, deadline=None)
@given(
    k=st.one_of(st.just(0.0), st.floats(1.0, 1e6)),
    b=st.one_of(st.just(0.0), st.floats(1e-3, 1e4)),
    thimble_kg=st.floats(1e-4, 0.02),
    bone_kg=st.floats(1e-4, 0.05),
    surface_deg=st.sampled_from([0.0, 45.0, 60.0, 120.0, 180.0]),
    speed_deg_s=st.sampled_from([10.0, 974.0, 2000.0, -2000.0]),
)
@example(k=1e6, b=0.0, thimble_kg=1e-4, bone_kg=1e-4, surface_deg=60.0, speed_deg_s=2000.0)
@example(k=1e6, b=1e4, thimble_kg=1e-4, bone_kg=0.02, surface_deg=180.0, speed_deg_s=2000.0)
@example(k=0.0, b=0.0, thimble_kg=1e-4, bone_kg=1e-4, surface_deg=0.0, speed_deg_s=974.0)
def test_hard_cases_finite_and_passive(k, b, thimble_kg, bone_kg, surface_deg, speed_deg_s):
    start = 0.0 if surface_deg == 0.0 else max(0.0, surface_deg - 40.0)
    if speed_deg_s < 0:
        start = min(180.0, surface_deg + 20.0)
    world = fixed_wall_world(k, b, thimble_kg, bone_kg, surface_deg, speed_deg_s, start_deg=start)
    world.advance_to(0.3)
    assert all(math.isfinite(v) for v in world.s)
    # no piece of the exact stepper adds energy beyond rounding
    tol = energy_tol(world)
    assert world.observer.energy_worst_piece_j <= tol
    assert abs(world.observer.energy_injected_j) <= tol * 10


def test_stiff_wall_bounces_are_located() -> None:
    # K = 1e6, light damping: the thimble bounces; every onset has a loss
    world = fixed_wall_world(k=1e6, b=0.5, thimble_kg=1e-3, speed_deg_s=974.0)
    world.advance_to(0.2)
    assert world.observer.n_events >= 2
    assert world.observer.energy_worst_piece_j <= energy_tol(world)


@pytest.mark.parametrize("case", ["contact", "sampled"])
def test_results_unchanged_when_step_halved(case: str) -> None:
    finals = []
    for max_step in (1e-3, 5e-4, 2.5e-4):
        if case == "contact":
            world = fixed_wall_world(k=1e5, b=20.0, speed_deg_s=974.0, max_step_s=max_step)
        else:
            wall = WallParams(
                surface_deg=60.0,
                stiffness_n_per_m=7142.0,
                damping_n_s_per_m=650.0,
                sample_rate_hz=29.0,
                delay_s=0.37 / 29.0,
            )
            params = WorldParams(
                drum="none", coupled=True, wall=wall, initial_deg=20.0, max_step_s=max_step
            )
            world = World(params, ramp(20.0, 974.0, 80.0), track_peak=True)
        world.advance_to(0.5)
        finals.append((np.array(world.s), world.observer.peak_thimble_m))
    for s, peak in finals[1:]:
        assert np.allclose(s, finals[0][0], rtol=0, atol=1e-10)
        assert peak == pytest.approx(finals[0][1], abs=1e-11)


def test_grazing_contact_of_one_nanometre_is_found() -> None:
    # find the free peak, then put the drum 1 nm below it: the contact must be seen
    probe = fixed_wall_world(k=1e5, b=20.0, surface_deg=170.0, speed_deg_s=300.0)
    probe_params = probe.params
    free = World(
        WorldParams(
            finger=probe_params.finger,
            drum="fixed",
            fixed_drum_deg=179.0,
            initial_deg=20.0,
            operator_rate_hz=probe_params.operator_rate_hz,
        ),
        _out_and_back(),
        track_peak=True,
    )
    free.advance_to(1.0)
    peak = free.observer.peak_thimble_m
    assert free.observer.n_events == 0
    for offset, expect_contact in ((-1e-9, True), (+1e-9, False)):
        params = WorldParams(
            finger=probe_params.finger,
            drum="fixed",
            fixed_drum_deg=math.degrees((peak + offset) / R),
            initial_deg=20.0,
        )
        world = World(params, _out_and_back(), track_peak=True)
        world.advance_to(1.0)
        assert (world.observer.n_events > 0) == expect_contact, offset


def _out_and_back():
    """A smooth flex to about 100 deg and back (a single maximum between samples)."""
    x0 = deg_to_m(20.0, R)
    amp = deg_to_m(80.0, R)

    def intent(t: float) -> tuple[float, float]:
        w = 2 * math.pi * 1.3
        return x0 + amp * 0.5 * (1 - math.cos(w * t)), amp * 0.5 * w * math.sin(w * t)

    return intent


def test_contact_starting_exactly_on_a_sample_boundary() -> None:
    # thimble exactly at the drum at t = 0 (a grid instant), moving in, then out
    for v in (0.05, -0.05, 0.0):
        world = fixed_wall_world(k=1e5, b=20.0, speed_deg_s=0.0, surface_deg=60.0, start_deg=60.0)
        x = deg_to_m(60.0, R)
        world.set_motion((x, v, x, v, x, 0.0))
        world.advance_to(0.05)
        assert all(math.isfinite(c) for c in world.s)
        assert world.observer.energy_worst_piece_j <= energy_tol(world)


@pytest.mark.parametrize("eps_m", [1e-9, 1e-7])
def test_moving_the_surface_by_eps_changes_results_by_order_eps(eps_m: float) -> None:
    def run(offset_m: float) -> np.ndarray:
        world = fixed_wall_world(k=1e5, b=20.0, speed_deg_s=500.0)
        params = world.params
        moved = WorldParams(
            finger=params.finger,
            drum_params=params.drum_params,
            drum="fixed",
            fixed_drum_deg=60.0 + math.degrees(offset_m / R),
            initial_deg=20.0,
        )
        w = World(moved, ramp(20.0, 500.0, 90.0), track_peak=True)
        w.advance_to(0.4)
        return np.array(w.s[:4] + (w.observer.peak_thimble_m,))

    base = run(0.0)
    moved = run(eps_m)
    # positions move by about eps, velocities by eps times a rate (<= 1e3/s here)
    assert np.max(np.abs(moved - base)) <= 1e3 * eps_m


def test_servo_drum_yields_under_a_hard_press() -> None:
    # DECAFF holding the drum at the surface: a press past F_max pushes it back
    params = WorldParams(drum="servo", initial_drum_deg=60.0, initial_deg=30.0)
    world = World(params, ramp(30.0, 200.0, 200.0), track_energy=True)
    world.command_drum("position", deg_to_m(60.0, R))
    world.advance_to(1.0)
    assert world.drum_deg > 61.0  # yielded (hand force ~25 N > F_max = 10 N)
    assert world.contact_force_n() == pytest.approx(10.0, rel=0.05)
    # a light press: the drum holds within about a degree
    world2 = World(params, ramp(30.0, 200.0, 65.0), track_energy=True)
    world2.command_drum("position", deg_to_m(60.0, R))
    world2.advance_to(1.0)
    assert 60.0 < world2.drum_deg < 61.0
    assert world2.observer.energy_worst_piece_j <= energy_tol(world2)
    assert world.observer.energy_worst_piece_j <= energy_tol(world)


def test_force_mode_pushes_with_f_max() -> None:
    params = WorldParams(drum="servo", initial_drum_deg=60.0, initial_deg=50.0)
    world = World(params, ramp(50.0, 100.0, 150.0))  # hand ~ 100 N/m * 0.13 m = 13 N
    world.command_drum("position", deg_to_m(60.0, R))
    world.advance_to(0.5)
    world.command_drum("force", deg_to_m(60.0, R), motor_on=True)
    world.advance_to(1.5)
    assert world.contact
    assert world.contact_force_n() == pytest.approx(10.0, rel=0.02)
