"""LinearMode.step's cache quantum leaves no bias on grids that do not divide 1 ms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulation.linear import LinearMode
from simulation.params import WallParams, WorldParams
from simulation.world import World
from tests.rounding import FINGER_TERM_J, energy_bound, perturbed_steps


def _oscillator(omega_rad_s: float) -> LinearMode:
    a = np.array([[0.0, 1.0], [-(omega_rad_s**2), 0.0]])
    return LinearMode(a, np.zeros((2, 1)), np.eye(2), np.zeros((2, 2)))


@pytest.mark.parametrize("step_s", [1 / 3000, 1 / 7000, 0.7e-3, 1e-3])
def test_grid_steps_keep_the_clock_against_the_closed_form(step_s: float) -> None:
    """An undamped 50 Hz oscillator stepped on the grid k * step for 1 s.

    Rounding 1/3 ms to the 1e-12 s quantum without the residual lags the
    physics by 3.3e-16 s per step: 3e-7 of the amplitude in velocity after a
    second. With the residual stepped, the error is rounding (~1e-13).
    """
    omega = 2 * math.pi * 50.0
    mode = _oscillator(omega)
    s, t = (1.0, 0.0), 0.0
    n = round(1.0 / step_s)
    for k in range(1, n + 1):
        t1 = k * step_s
        s = mode.step(s, (0.0,), t1 - t)
        t = t1
    assert abs(s[0] - math.cos(omega * t)) < 2e-12
    assert abs(s[1] / omega + math.sin(omega * t)) < 2e-12
    # the quantised lengths still share one cached step (a handful of keys)
    assert len(mode._steps) <= 3


def test_a_residual_above_the_debt_limit_is_stepped_at_once() -> None:
    omega = 2 * math.pi * 50.0
    mode = _oscillator(omega)
    h = round(1 / 3000, 12)
    for _ in range(20):  # compile the quantised step
        mode.step((1.0, 0.0), (0.0,), h)
    odd = h + 4e-14  # a fresh raw length, residual 20x the debt limit
    got = mode.step((1.0, 0.0), (0.0,), odd)
    assert got[0] == pytest.approx(math.cos(omega * odd), abs=1e-15)
    assert got[1] / omega == pytest.approx(-math.sin(omega * odd), abs=1e-15)
    assert mode._debt_s == 0.0


def test_on_a_grid_the_quantum_divides_the_debt_stays_below_its_limit() -> None:
    mode = _oscillator(100.0)
    s, t = (1.0, 0.0), 0.0
    for k in range(1, 20001):  # 20 s of a 1 kHz grid: residuals are clock rounding
        t1 = k / 1000
        s = mode.step(s, (0.0,), t1 - t)
        t = t1
        assert abs(mode._debt_s) <= LinearMode.DEBT_LIMIT_S


def off_grid_wall_world() -> World:
    """A 300 Hz wall (K 71.42, B 6.5 at 45 deg) pressed 20 -> 60 deg over 0.3 s
    by the 1 kHz operator, stepped 1 s."""
    params = WorldParams(drum="none", coupled=True, wall=WallParams(45.0, 71.42, 6.5, 300.0))

    def intent(t: float) -> tuple[float, float]:
        return 0.08 * math.radians(20.0 + 40.0 * min(t / 0.3, 1.0)), 0.0

    world = World(params, intent, track_energy=True)
    world.advance_to(1.0)
    return world


def test_energy_balance_holds_on_an_off_grid_wall() -> None:
    """A 300 Hz wall interleaved with the 1 kHz operator: step lengths that
    are not multiples of the quantum; the balance (residual included) closes."""
    world = off_grid_wall_world()
    assert world.observer.work_exchanged_j > 1e-3
    obs = world.observer
    bound = energy_bound(1e-9, obs.work_exchanged_j, obs.n_segments + obs.n_events, FINGER_TERM_J)
    assert abs(obs.energy_injected_j) < bound


def test_the_energy_bound_catches_a_step_matrix_off_by_1e_9() -> None:
    """The off-grid wall's bound above, with every step matrix scaled by
    1 + 1e-9: it fails (measured, clean / perturbed, in units of the bound:
    1e-5 / 270)."""
    with perturbed_steps(1e-9):
        world = off_grid_wall_world()
    obs = world.observer
    bound = energy_bound(1e-9, obs.work_exchanged_j, obs.n_segments + obs.n_events, FINGER_TERM_J)
    assert abs(obs.energy_injected_j) > 10.0 * bound
