"""Chapter 2's force-time curves show the shapes the source describes."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.chapter2 import FIGURES, Chapter2Params, compute_figure, summarize


@pytest.fixture(scope="module")
def curves():
    return {f: compute_figure(f) for f in FIGURES}


def test_real_wall_force_rises_settles_to_k_x_and_drops_briefly_below_zero(curves) -> None:
    c = curves["2.4"]
    s = summarize(c)
    # steady state is k_f x_f(t2) = 200 N/m * 3 mm (eq. 2.7)
    assert s["real_steady_force_n"] == pytest.approx(0.6, rel=0.02)
    assert s["real_peak_force_n"] > 2 * s["real_steady_force_n"]  # climbs quickly
    assert s["sim_min_force_n"] < 0  # briefly below zero as the finger leaves
    assert s["real_force_after_release_n"] == pytest.approx(0.0, abs=1e-3)  # finite differences


def test_penetration_raises_steady_force_and_outlasts_contact(curves) -> None:
    s = summarize(curves["2.8"])
    assert s["sim_steady_force_n"] > 1.5 * s["real_steady_force_n"]
    assert s["sim_peak_force_n"] > s["real_peak_force_n"]
    assert s["sim_force_after_release_n"] > 0.0  # force persists after real contact is lost


def test_delay_alone_keeps_the_steady_force_but_shifts_it_40_ms(curves) -> None:
    real = summarize(curves["2.4"])
    s = summarize(curves["2.7"])
    assert s["sim_steady_force_n"] == pytest.approx(real["sim_steady_force_n"], rel=1e-3)
    assert s["sim_half_rise_ms"] - real["sim_half_rise_ms"] == pytest.approx(40.0, abs=0.5)
    assert s["sim_force_after_release_n"] > 0.0  # force applied after contact is lost


def test_delay_and_penetration_together(curves) -> None:
    s = summarize(curves["2.6"])
    assert s["sim_half_rise_ms"] > 55
    assert s["sim_force_after_release_n"] > summarize(curves["2.8"])["sim_force_after_release_n"]


def test_instability_model_grows(curves) -> None:
    c = curves["2.9"]
    early = np.abs(c.sim_force_n[(c.t_s > 0.03) & (c.t_s < 0.1)]).max()
    late = np.abs(c.sim_force_n[c.t_s > 0.2]).max()
    assert late > 1.5 * early
    # and a smaller reaction gain is stable: the growth comes from the modelled reaction
    calm = compute_figure("2.9", Chapter2Params(reaction_m_per_n=4e-4))
    assert np.abs(calm.sim_force_n[calm.t_s > 0.2]).max() < early


def test_soft_spring_lowers_steady_force(curves) -> None:
    s = summarize(curves["2.10"])
    assert curves["2.10"].notes["k_eq_n_per_m"] == pytest.approx(100.0)
    assert s["sim_steady_force_n"] < summarize(curves["2.8"])["sim_steady_force_n"]


def test_low_damping_rises_slower_and_lasts_longer(curves) -> None:
    low, matched = summarize(curves["2.11"]), summarize(curves["2.8"])
    assert curves["2.11"].notes["b_eq_n_s_per_m"] == pytest.approx(1.0)  # b_f = 6, not 6000
    assert low["sim_peak_force_n"] < matched["sim_peak_force_n"]
    assert low["sim_force_after_release_n"] > matched["sim_force_after_release_n"]


def test_unknown_figure_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="2.4"):
        compute_figure("3.1")
