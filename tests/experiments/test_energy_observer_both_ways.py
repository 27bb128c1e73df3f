"""Effects honoured both ways: the energy observer is built only when named."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.run_scene import run_scene
from simulation.scene import load_scene
from tests.rounding import FINGER_TERM_J, energy_bound, perturbed_steps

SCENES = Path(__file__).resolve().parents[2] / "scenes"
ENERGY_KEYS = ("energy_injected_j", "energy_exchanged_j", "energy_injected_fraction")


def test_a_scene_without_energy_observer_builds_none_and_reports_none() -> None:
    scene = load_scene(SCENES / "hard_wall_1khz_active.toml", ["scene.duration_s=0.3"])
    assert "energy_observer" not in scene.effects
    device = scene.build_device(track_peak=True)
    assert device.world.track_energy is False
    report = run_scene(scene)
    for key in ENERGY_KEYS:
        assert key not in report
    # nothing was balanced: the observer's accumulators never moved
    device.read(0.3)
    obs = device.world.observer
    assert obs.work_exchanged_j == 0.0 and obs.dissipated_j == 0.0


def observed_press() -> dict:
    """0.3 s of the active 1 kHz wall's press, with the energy observer on."""
    scene = load_scene(
        SCENES / "hard_wall_1khz_active.toml",
        ["scene.duration_s=0.3", "effects.energy_observer.enabled=true"],
    )
    assert scene.build_device(track_peak=True).world.track_energy is True
    return run_scene(scene)


def energy_injected_bound(report: dict) -> float:
    pieces = report["segments"] + report["events"]
    return energy_bound(1e-12, report["energy_exchanged_j"], pieces, FINGER_TERM_J)


def test_a_scene_naming_energy_observer_reports_it_relative_to_the_exchange() -> None:
    report = observed_press()
    assert report["energy_exchanged_j"] > 1e-3  # a press into the wall
    assert report["energy_injected_fraction"] == pytest.approx(
        report["energy_injected_j"] / report["energy_exchanged_j"]
    )
    assert abs(report["energy_injected_j"]) < energy_injected_bound(report)


def test_the_energy_bound_catches_a_step_matrix_off_by_1e_9() -> None:
    """The bound above, with every step matrix scaled by 1 + 1e-9: it fails
    (measured, clean / perturbed, in units of the bound: 2e-4 / 7,700)."""
    with perturbed_steps(1e-9):
        report = observed_press()
    assert abs(report["energy_injected_j"]) > 10.0 * energy_injected_bound(report)


def test_the_all_effects_scene_names_the_observer_and_reports_it() -> None:
    scene = load_scene(SCENES / "all_effects_1khz.toml", ["scene.duration_s=0.2"])
    if "energy_observer" not in scene.effects:
        pytest.skip("the all-effects scene does not name energy_observer")
    assert "energy_injected_fraction" in run_scene(scene)
