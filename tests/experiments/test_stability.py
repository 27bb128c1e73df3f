"""Stability map of the sampled wall: simulation classes against the discrete-map oracle."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from experiments import stability
from experiments.sweep import SweepOptions


def test_oracle_matches_platform_figures() -> None:
    # PLATFORM.md: 1 kHz, K = 7142, m = 0.02, b = 6: unstable above B = 40-45, growth 13 at 650
    assert stability.oracle_spectral_radius(7142.0, 650.0, 1000.0) == pytest.approx(13.12, abs=0.02)
    assert 40.0 <= stability.boundary_b(7142.0, 1000.0) <= 45.0
    assert stability.colgate_b_max(7142.0, 1000.0) == pytest.approx(6.0 - 3.571, abs=1e-3)


def test_known_stable_cell() -> None:
    cell = stability.stability_point({"K": 7142.0, "B": 20.0, "rate_hz": 1000.0})
    assert cell["class"] == "stable"
    assert cell["growth"] < 1.0 and cell["rho"] < 1.0


def test_known_unstable_cell_is_a_limit_cycle_growing_13_per_sample() -> None:
    cell = stability.stability_point({"K": 7142.0, "B": 650.0, "rate_hz": 1000.0})
    assert cell["class"] == "limit cycle"
    assert cell["growth"] == pytest.approx(cell["rho"], rel=0.01)
    assert cell["growth"] == pytest.approx(13.12, abs=0.05)
    assert cell["amp_late_m"] > 1e-5  # persists, bounded by saturation


def test_source_rigid_wall_at_11_hz_is_unstable_even_at_low_b() -> None:
    cell = stability.stability_point({"K": 7142.0, "B": 6.5, "rate_hz": 11.0})
    assert cell["class"] != "stable" and cell["rho"] > 1.0


def test_passive_cells_are_stable() -> None:
    # the Colgate bound is sufficient: a passive cell must not grow
    cell = stability.stability_point({"K": 100.0, "B": 2.0, "rate_hz": 29.0})
    assert cell["passive"] and cell["class"] == "stable"


def test_quick_map_agrees_with_the_oracle(tmp_path: Path) -> None:
    opts = SweepOptions(workers=1, cache_dir=tmp_path / "cache", progress=False)
    sec = stability.build(tmp_path, quick=True, sweep_options=opts)
    data = sec["data"]
    assert data["failures"] == 0
    assert data["cells"] == len(stability.QUICK_STIFFNESS) * len(stability.QUICK_DAMPING) * len(
        stability.QUICK_RATES
    )
    assert data["agreement"] >= 0.95
    assert data["counts"]["stable"] > 0 and data["counts"]["limit cycle"] > 0
    for name in sec["figures"]:
        assert (tmp_path / name).stat().st_size > 1000
        assert name in sec["markdown"]
    json.dumps(data)
