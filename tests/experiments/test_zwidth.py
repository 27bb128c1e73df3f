"""The Z-width map's cells (issue 24): one soft surface under the source's law and under the
local rendering, measured in lockstep and judged by the model."""

from __future__ import annotations

import math

from experiments.zwidth import grid, limits, rests_within, summarise, zwidth_point

ROW_KEYS = {
    "controller", "exchange_hz", "k_n_per_m", "b_n_s_per_m", "rendered_as", "spread_deg",
    "rest_deg", "rest_equilibrium_deg", "stable", "model_stable", "model_rho",
}  # fmt: skip


def test_the_grid_is_the_issues() -> None:
    cells = grid()
    assert len(cells) == 4 * 3 * 5 * 8 and len(grid(quick=True)) == 4 * 5 * 8
    assert {c["exchange_hz"] for c in grid(quick=True)} == {29.0}


def test_a_soft_surface_limit_cycles_under_the_display_and_rests_under_the_local_loop() -> None:
    src = zwidth_point(
        {"controller": "decaff-a", "exchange_hz": 29.0, "k_n_per_m": 300.0, "b_n_s_per_m": 0.0}
    )
    loc = zwidth_point(
        {"controller": "decaff-a-local", "exchange_hz": 29.0, "k_n_per_m": 300.0,
         "b_n_s_per_m": 0.0}
    )  # fmt: skip
    assert ROW_KEYS <= set(src) and ROW_KEYS <= set(loc)
    assert src["rendered_as"] == "display" and not src["stable"] and src["spread_deg"] > 3.0
    assert not src["model_stable"] and src["model_rho"] > 1.0  # the model says so too
    assert loc["rendered_as"] == "local" and loc["stable"] and loc["model_stable"]
    assert loc["guard_notes"] == 1 and rests_within(loc)
    s = summarise([src, loc])
    assert s["agreement"] == 1.0 and s["largest_soft_k"]["decaff-a-local@29"] == 300.0
    assert s["largest_stable_soft_k"]["decaff-a@29"] is None


def test_the_limits_table_is_the_issues_figures() -> None:
    rows = {r["loop"]: r for r in limits()}
    k29 = rows["display's force code, S = 29 Hz"]["k_max_n_per_m"]
    assert math.isclose(k29, 158.0, rel_tol=0.02)  # the issue: about 158 N/m at 29 Hz
    assert math.isclose(rows["display's force code, S = 11 Hz"]["k_max_n_per_m"], 55, rel_tol=0.03)
    local = rows["local, 1 kHz loop, beta' over 10 cycles (today)"]["k_max_n_per_m"]
    assert local > 7106.0  # above the wire's rigid threshold: every soft class renders
