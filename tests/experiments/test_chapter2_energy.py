"""Chapter 2's energy ledger of one contact (experiments.chapter2_energy)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.chapter2_energy import (
    LEDGER_TERMS,
    REST_S,
    SETTLE_A_M_S2,
    SETTLE_V_M_S,
    ContactLedger,
    Press,
    fit_exponent,
    lagrangian_terms,
    magnification,
    run_press,
    settle_index,
)
from experiments.report_chapter2_energy import LEDGER_TOLERANCE, analyse
from simulation.params import DrumBody, WorldParams, deg_to_m
from simulation.world import World
from tests.rounding import energy_bound

R = WorldParams().finger.radius_m
ROW_KEYS = (
    "controller",
    "exchange_hz",
    "speed_deg_s",
    "x_s_m",
    "force_error_n",
    "energy_error_j",
    "ledger_residual_j",
)


def _bound(ledger: dict) -> float:
    """The ledger's tolerance: 1e-9 of the exchange, plus the rounding floor of its
    quadrature (16 nodes a piece) at the energy exchanged."""
    steps = 16 * ledger["pieces"] + 1
    return energy_bound(LEDGER_TOLERANCE, ledger["exchanged_j"], steps, ledger["exchanged_j"])


@pytest.fixture(scope="module")
def presses():
    """One press at S = 29 Hz, 200 deg/s: the real wall and every controller on it."""
    out = {"real": run_press(Press("real", 1000.0, 200.0))}
    for ctl in ("traditional", "decaff-a"):
        out[ctl] = run_press(Press(ctl, 29.0, 200.0, damping_n_s_per_m=246.0))
    return out


def test_the_real_wall_press_balances_and_settles_where_the_springs_say(presses) -> None:
    r = presses["real"]
    led = r.ledger
    assert abs(led["ledger_residual_j"]) <= _bound(led)
    assert r.settled and r.t2_s > r.t1_s
    # t1 is the thimble meeting the fixed drum: at the surface, moving in
    assert r.v_t1_m_s > 0.1
    # eq. 2.9: the kinetic energy at t1 goes mostly into the finger's own damping
    assert led["d_finger_j"] > 5 * led["d_surface_j"]
    assert led["work_actuator_j"] == 0.0 and led["ke_t2_j"] < 1e-3 * led["ke_t1_j"]
    # the settled force: the hand, the pad and the drum contact in series against
    # the intent 15 deg past the surface (eq. 2.7's k_f x_f(t2), the pad's share)
    p = WorldParams()
    compliance = (
        1 / p.finger.hand_stiffness_n_per_m
        + 1 / p.finger.pad_stiffness_n_per_m
        + 1 / p.drum_params.contact_stiffness_n_per_m
    )
    expected_n = deg_to_m(15.0, R) / compliance
    # settled means |v| <= SETTLE_V_M_S and |a| <= SETTLE_A_M_S2: the dampers and the
    # masses may still carry that much of the force at t2
    f = p.finger
    slack_n = (f.hand_damping_n_s_per_m + f.pad_damping_n_s_per_m) * SETTLE_V_M_S + (
        f.bone_mass_kg + f.thimble_mass_kg
    ) * SETTLE_A_M_S2
    assert slack_n < 0.03 * expected_n
    assert r.force_n == pytest.approx(expected_n, abs=slack_n)
    assert f.pad_stiffness_n_per_m * r.x_f_m == pytest.approx(expected_n, abs=slack_n)
    assert 0 < r.x_s_m < 1e-4  # the 1e5 N/m drum contact: 14 um


def test_every_controller_press_balances(presses) -> None:
    for ctl in ("traditional", "decaff-a"):
        led = presses[ctl].ledger
        assert abs(led["ledger_residual_j"]) <= _bound(led), ctl
        assert set(LEDGER_TERMS) <= set(led)
    # traditional's wall is active here: the actuator did net work on the finger
    assert presses["traditional"].ledger["work_actuator_j"] > 0
    # DECAFF-A's drum latched a little short of the surface: its t1 is the finger
    # meeting the drum after the approach began, not a crossing it never makes
    a = presses["decaff-a"]
    assert a.t1_s > REST_S and a.x_s_m < 0
    assert a.settled and a.x_s_m > -deg_to_m(2.0, R)


def test_a_wrong_term_does_not_balance() -> None:
    """The residual is a check that can fail: 1 % off in the pad damping shows."""
    params = WorldParams(drum=DrumBody.FIXED, fixed_drum_deg=60.0, initial_deg=55.0)
    from haptic_pc.simulated import make_operator

    op = make_operator("slow", start_deg=55.0, target_deg=75.0, speed_deg_s=400.0)
    world = World(params, op.intent_m(R))
    ledger = ContactLedger(world, deg_to_m(60.0, R))
    ledger._bf *= 1.01
    for k in range(1, 120):
        ledger.advance(k / 1000.0)
    led = ledger.snapshot()
    assert abs(led["ledger_residual_j"]) > 1e-4 * led["exchanged_j"]


def test_decaff_a_costs_the_operator_a_tenth_of_traditional(presses) -> None:
    data = analyse(list(presses.values()))
    (vs,) = data["decaff_a_vs_traditional"]
    assert vs["holds"] and vs["ratio"] <= 0.1
    assert abs(vs["decaff_a_energy_error_j"]) * 10 <= abs(vs["traditional_energy_error_j"])


def test_the_data_rows_have_the_issues_keys_and_the_fit_says_why(presses) -> None:
    data = analyse(list(presses.values()))
    assert len(data["rows"]) == 3
    for row in data["rows"]:
        assert set(ROW_KEYS) <= set(row)
        assert abs(row["ledger_residual_j"]) <= LEDGER_TOLERANCE * row["exchanged_j"] + 1e-15
    real = next(r for r in data["rows"] if r["controller"] == "real")
    assert real["exchange_hz"] is None and real["energy_error_j"] == 0.0
    assert "exponent" in data
    fit = data["exponent_fit"]
    if not fit["within_band"]:
        assert fit["reasons"] and all(isinstance(s, str) and s for s in fit["reasons"])
    assert data["worst_ledger_residual_fraction"] <= LEDGER_TOLERANCE


def test_eq_2_25_the_terms_sum_to_the_bones_momentum_and_2_26_is_quadratic(presses) -> None:
    m = WorldParams().finger.bone_mass_kg
    terms = lagrangian_terms(presses["real"], m)
    scale = abs(terms["I"]) + abs(terms["B"]) + abs(terms["K"])
    assert abs(terms["momentum_residual_n_s"]) <= energy_bound(1e-9, scale, 2500, scale)
    # the terms nearly cancel: a 10 % error in the impulse is a large energy error
    assert abs(terms["sum_n_s"]) < 0.2 * abs(terms["I"])
    up, down = (magnification(terms, m, e)["I"] for e in (0.1, -0.1))
    # the same algebra two ways: a few operations on terms of the size I^2 / 2m
    size = terms["I"] ** 2 / (2 * m)
    assert abs(up["delta_energy_j"] - up["predicted_j"]) <= energy_bound(
        1e-12, up["predicted_j"], 8, size
    )
    # the symmetric part of the change is the quadratic term, eps^2 I^2 / 2m
    sym = 0.5 * (up["delta_energy_j"] + down["delta_energy_j"])
    assert sym == pytest.approx(0.01 * terms["I"] ** 2 / (2 * m), rel=1e-9)
    assert abs(up["delta_energy_j"]) > terms["energy_j"]


def test_fit_exponent_recovers_powers_and_refuses_too_few_points() -> None:
    rng = np.random.default_rng(3)
    x = np.geomspace(1e-4, 1e-2, 9)
    y = 3.0 * x**2 * np.exp(rng.normal(0, 0.05, x.size))
    fit = fit_exponent(x, -y)  # the sign does not matter: |error|
    assert fit["exponent"] == pytest.approx(2.0, abs=0.1) and fit["n"] == 9
    # eq. 2.17 with its linear damping term dominant is not quadratic
    lin = 200 * x * 3e-3 + 100 * x**2 + 3.0 * 1.0 * x
    assert fit_exponent(x, lin)["exponent"] < 1.3
    assert math.isnan(fit_exponent([1e-3, -1e-3, 0.0], [1.0, 1.0, 1.0])["exponent"])


def test_settle_index_needs_every_body_still_for_the_whole_window() -> None:
    t = np.arange(0, 0.4, 1e-3)
    decaying = 0.5 * np.exp(-t / 0.02) * np.cos(2 * np.pi * 30 * t)
    still = np.zeros_like(t)
    i = settle_index(np.column_stack([decaying, still]), 1e-3, 0)
    assert i is not None and abs(decaying[i]) <= 2e-3
    assert np.all(np.abs(decaying[i:]) <= 2e-3)
    ripple = 0.01 * np.sign(np.sin(2 * np.pi * 50 * t))  # a limit cycle never settles
    assert settle_index(np.column_stack([still, ripple]), 1e-3, 0) is None


@pytest.mark.parametrize(
    "field, value",
    [
        ("speed_deg_s", math.inf),
        ("speed_deg_s", math.nan),
        ("speed_deg_s", -50.0),
        ("speed_deg_s", 0.0),
        ("exchange_hz", math.nan),
        ("hold_s", 1e308 * 10),
        ("press_deg", -1.0),
        ("surface_deg", 1e9),
        ("damping_n_s_per_m", -1.0),
    ],
)
def test_a_bad_press_is_refused_in_one_line(field: str, value: float) -> None:
    kwargs = {"controller": "traditional", "exchange_hz": 29.0, "speed_deg_s": 200.0}
    kwargs[field] = value
    with pytest.raises(ValueError) as exc:
        Press(**kwargs)
    assert "\n" not in str(exc.value)


def test_an_unknown_controller_is_refused() -> None:
    with pytest.raises(ValueError, match="controller"):
        Press("", 29.0, 200.0)


def test_the_settled_traditional_wall_costs_energy_linear_in_its_penetration() -> None:
    """The measured exponent (not the source's 2): on the 1 kHz sampled wall, where a
    press settles inside the wall, the extra energy at 50 deg/s grows as x_s(t2)^1."""
    real = run_press(Press("real", 1000.0, 50.0))
    xs, errs = [], []
    for k in (500.0, 2000.0, 7142.0):
        r = run_press(
            Press(
                "traditional",
                1000.0,
                50.0,
                stiffness_n_per_m=k,
                damping_n_s_per_m=10.0,
                rig="sampled_wall",
            )
        )
        assert r.settled and r.x_s_m > 0
        assert abs(r.ledger["ledger_residual_j"]) <= _bound(r.ledger)
        xs.append(r.x_s_m)
        errs.append(r.energy_j - real.energy_j)
    # a stiffer wall penetrates less: x_s spans more than a decade over K
    assert xs[0] > 10 * xs[2] > 0
    fit = fit_exponent(xs, errs)
    assert fit["exponent"] == pytest.approx(1.0, abs=0.15)


def test_the_section_renders_its_table_figures_and_data(presses, tmp_path) -> None:
    import json

    import matplotlib

    matplotlib.use("Agg")
    from experiments.report import write_report
    from experiments.report_chapter2_energy import render

    section = render(list(presses.values()), tmp_path)
    for name in section["figures"]:
        assert (tmp_path / name).stat().st_size > 10_000  # a drawn PNG, not an empty one
    md = section["markdown"]
    assert "| controller | wall |" in md and md.count("| lockstep, K 7142") == 2
    assert "Eq. 2.26" in md
    write_report(
        tmp_path, [{**section, "name": "chapter2_energy", "seconds": 0.0}], 0.0, quick=True
    )
    data = json.loads((tmp_path / "data.json").read_text())["chapter2_energy"]
    assert {"rows", "exponent", "exponent_fit", "decaff_a_vs_traditional"} <= set(data)
    for row in data["rows"]:
        assert set(ROW_KEYS) <= set(row)
