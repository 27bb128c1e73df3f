"""Non-finite input through the World API raises (one line) instead of turning the state to NaN."""

from __future__ import annotations

import dataclasses
import math

import pytest

from simulation.params import WorldParams, deg_to_m
from simulation.world import World

R = 0.08
BAD = [math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("bad", BAD)
def test_non_finite_intent_raises_and_keeps_the_state(bad: float) -> None:
    def intent(t: float) -> tuple[float, float]:
        return (deg_to_m(30.0, R), 0.0) if t < 0.005 else (bad, 0.0)

    world = World(WorldParams(drum="fixed"), intent)
    world.advance_to(0.004)
    before = world.get_state()
    with pytest.raises(ValueError, match="intent .* not finite"):
        world.advance_to(0.01)
    assert all(math.isfinite(v) for v in world.s)
    assert world.t_s <= 0.0051 and world.t_s >= before.t_s


@pytest.mark.parametrize("bad", BAD)
def test_non_finite_intent_velocity_raises(bad: float) -> None:
    world = World(WorldParams(drum="fixed"), lambda t: (deg_to_m(30.0, R), bad))
    with pytest.raises(ValueError, match="not finite"):
        world.advance_to(0.002)


@pytest.mark.parametrize("bad", BAD)
def test_advance_to_a_non_finite_time_raises(bad: float) -> None:
    world = World(WorldParams(drum="fixed"))
    with pytest.raises(ValueError, match="finite time"):
        world.advance_to(bad)
    assert world.t_s == 0.0


@pytest.mark.parametrize("bad", BAD)
def test_non_finite_motion_state_and_command_raise(bad: float) -> None:
    world = World(WorldParams())
    s = list(world.s)
    s[3] = bad
    with pytest.raises(ValueError, match="finite"):
        world.set_motion(s)
    state = world.get_state()
    with pytest.raises(ValueError, match="finite"):
        world.set_state(dataclasses.replace(state, s=tuple(s)))
    with pytest.raises(ValueError, match="finite"):
        world.command_drum("position", bad)
    assert all(math.isfinite(v) for v in world.s)


def test_huge_but_finite_time_is_accepted_for_an_empty_world() -> None:
    world = World(WorldParams(drum="none", max_step_s=1.0, operator_rate_hz=1.0))
    world.advance_to(10.0)
    assert world.t_s == 10.0
