"""The benchmark's hard scenes in scenes/: they load, and the graze is what its comment says."""

from __future__ import annotations

import math

import pytest

from simulation.params import deg_to_m
from simulation.reference_driver import ReferenceWorld
from simulation.scene import load_scene

HARD = [
    "hard_wall_11hz_fractional_delay",
    "hard_stiff_damping_1e5",
    "hard_toggled_graze",
    "hard_toggling_1ms",
    "hard_wall_1khz_delay_1ms",
]


@pytest.mark.parametrize("name", HARD)
def test_hard_scene_loads(scenes_dir, name) -> None:
    scene = load_scene(scenes_dir / f"{name}.toml")
    assert scene.name == name and scene.duration_s > 0


def test_toggled_graze_drum_sits_one_nanometre_below_the_free_peak(scenes_dir) -> None:
    path = scenes_dir / "hard_toggled_graze.toml"
    scene = load_scene(path)
    r = scene.world_params.finger.radius_m
    drum_m = deg_to_m(scene.world_params.fixed_drum_deg, r)
    free = load_scene(path, ["world.fixed_drum_deg=179.0"])
    ref = ReferenceWorld(free.world_params, free.script.intent_m(r), rtol=1e-13)
    for k in range(1, 101):
        ref.advance_to(k * 1e-3)
    assert ref.observer.n_events == 0
    depth = ref.observer.peak_thimble_m - drum_m
    assert depth == pytest.approx(1e-9, rel=0.05)
    world = scene.build_world()
    for k in range(1, 101):
        world.advance_to(k * 1e-3)
    assert world.observer.n_events == 2  # in and out, once
    assert math.isfinite(world.finger_deg)
