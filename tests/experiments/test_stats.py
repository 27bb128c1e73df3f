"""Tests of experiments.stats: unit tests, then the source's published figures (§4.3.5–4.3.6).

The published figures come from experiments.source_figures (a transcription);
nothing here reads the source. Where a printed figure does not follow from the
printed effects, a test asserts the discrepancy and says why (see
experiments/STATS-NOTES.md); the code is not adjusted to match.
"""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from experiments import source_figures as src
from experiments import stats

KBS = ("K", "B", "S")
CKBS = ("C", "K", "B", "S")
REPO = Path(__file__).resolve().parents[2]


def phi(x: float) -> float:
    """Standard normal CDF by hand (no scipy), for checking the power formula."""
    return 0.5 * (1.0 + math.erf(x / math.sqrt(2.0)))


# ============================================================================ design / effects


def test_effect_names_yates_order_2_3():
    assert stats.effect_names(KBS) == ("K", "B", "KB", "S", "KS", "BS", "KBS")


def test_effect_names_2_4_are_the_sources_names():
    assert stats.effect_names(CKBS) == (
        "C", "K", "CK", "B", "CB", "KB", "CKB",
        "S", "CS", "KS", "CKS", "BS", "CBS", "KBS", "CKBS",
    )  # fmt: skip
    assert set(stats.effect_names(CKBS)) == set(src.ACCURACY_COMBINED.effects)


def test_design_matrix_standard_order():
    # (1), k, b, kb, s, ks, bs, kbs — the first factor alternates fastest.
    expected = np.array(
        [[-1, -1, -1], [1, -1, -1], [-1, 1, -1], [1, 1, -1],
         [-1, -1, 1], [1, -1, 1], [-1, 1, 1], [1, 1, 1]],
        dtype=float,
    )  # fmt: skip
    np.testing.assert_array_equal(stats.design_matrix(KBS), expected)


def test_effects_hand_made_2_3_linear_ramp():
    # y = 1..8 in Yates order: K contrast = (-1+2-3+4-5+6-7+8) = 4, E = 2/8*4 = 1;
    # B contrast = 8 -> 2; S contrast = 16 -> 4; all interactions cancel.
    e = stats.effects([1, 2, 3, 4, 5, 6, 7, 8], KBS)
    assert e == pytest.approx({"K": 1, "B": 2, "KB": 0, "S": 4, "KS": 0, "BS": 0, "KBS": 0})
    assert list(e) == list(stats.effect_names(KBS))


def test_effects_hand_made_2_3_single_run():
    # A single response of 1 at run "kb" (index 3): each effect is 2/8 times the sign of
    # that run in the effect's column: K+, B+, S-, so KB+, KS-, BS-, KBS-.
    y = np.zeros(8)
    y[3] = 1.0
    e = stats.effects(y, KBS)
    q = 0.25
    assert e == pytest.approx({"K": q, "B": q, "KB": q, "S": -q, "KS": -q, "BS": -q, "KBS": -q})


def test_effects_hand_made_2_3_from_a_model():
    # y = 10 + 2 xK - 1.5 xB + 0.5 xK xB + 3 xS + 0.25 xK xB xS  -> E = 2 * coefficient
    x = stats.design_matrix(KBS)
    xk, xb, xs = x.T
    y = 10 + 2 * xk - 1.5 * xb + 0.5 * xk * xb + 3 * xs + 0.25 * xk * xb * xs
    e = stats.effects(y, KBS)
    assert e == pytest.approx({"K": 4, "B": -3, "KB": 1, "S": 6, "KS": 0, "BS": 0, "KBS": 0.5})
    assert stats.grand_mean(y) == pytest.approx(10)
    assert stats.model_coefficients(e, ["K", "KBS"]) == pytest.approx({"K": 2, "KBS": 0.25})


def test_effects_2_4_from_a_model():
    x = stats.design_matrix(CKBS)
    xc, xk, xb, xs = x.T
    y = 5 - 1.375 * xc + 0.5 * xk * xs + 0.2 * xc * xk * xb * xs
    e = stats.effects(y, CKBS)
    expected = dict.fromkeys(stats.effect_names(CKBS), 0.0)
    expected.update(C=-2.75, KS=1.0, CKBS=0.4)
    assert e == pytest.approx(expected)


finite = st.floats(-100, 100, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(finite, min_size=16, max_size=16))
def test_2_4_effects_are_built_from_the_two_2_3_halves(y):
    """With C fastest, the 2^4 main/interaction effects are the mean of the two 2^3
    effects and the C-interactions half their difference (C high minus C low)."""
    y = np.array(y)
    lo, hi = stats.effects(y[0::2], KBS), stats.effects(y[1::2], KBS)
    e4 = stats.effects(y, CKBS)
    for name in stats.effect_names(KBS):
        assert e4[name] == pytest.approx((lo[name] + hi[name]) / 2, abs=1e-9)
        assert e4["C" + name] == pytest.approx((hi[name] - lo[name]) / 2, abs=1e-9)
    assert e4["C"] == pytest.approx(y[1::2].mean() - y[0::2].mean(), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(finite, st.lists(finite, min_size=7, max_size=7))
def test_responses_from_effects_round_trips(mean, values):
    e = dict(zip(stats.effect_names(KBS), values, strict=True))
    y = stats.responses_from_effects(mean, e, KBS)
    assert stats.grand_mean(y) == pytest.approx(mean, abs=1e-9)
    assert stats.effects(y, KBS) == pytest.approx(e, abs=1e-9)


def test_replicated_responses_use_run_means_and_n_is_the_number_of_runs():
    rng = np.random.default_rng(7)
    y = rng.normal(size=(8, 12))  # 8 runs x 12 subjects
    assert stats.effects(y, KBS) == pytest.approx(stats.effects(y.mean(axis=1), KBS))
    # Montgomery: E = contrast / (r 2^(k-1)) over all observations.
    sign_k = stats.design_matrix(KBS)[:, 0]
    assert stats.effects(y, KBS)["K"] == pytest.approx((sign_k @ y.sum(axis=1)) / (12 * 4))


def test_replicate_standard_error_matches_least_squares():
    rng = np.random.default_rng(3)
    r = 5
    y = rng.normal(size=(8, r)) + np.arange(8)[:, None]
    se, dof = stats.replicate_standard_error(y)
    assert dof == 8 * (r - 1)
    # Full-model regression on all observations: effect = 2 * coefficient.
    cols = [np.ones(8)] + [c for c in stats._sign_table(3).T]
    xmat = np.repeat(np.stack(cols, axis=1), r, axis=0)
    obs = y.reshape(-1)
    beta, res, *_ = np.linalg.lstsq(xmat, obs, rcond=None)
    s2 = float(res[0]) / (obs.size - xmat.shape[1])
    cov = s2 * np.linalg.inv(xmat.T @ xmat)
    assert se == pytest.approx(2 * math.sqrt(cov[1, 1]))


# ============================================================================ standard error / t


def test_standard_error_is_rms_of_pooled_effects():
    e = {"K": 5.0, "B": 1.0, "KB": 0.3, "S": 2.0, "KS": -0.4, "BS": 3.0, "KBS": 0.0}
    assert stats.standard_error(e, ["KB", "KS", "KBS"]) == pytest.approx(math.sqrt(0.25 / 3))
    assert stats.standard_error(e, ["KB"]) == pytest.approx(0.3)


def test_default_negligible_is_interactions_of_more_than_half_the_factors():
    e3 = dict.fromkeys(stats.effect_names(KBS), 1.0)
    e4 = dict.fromkeys(stats.effect_names(CKBS), 1.0)
    e2 = dict.fromkeys(stats.effect_names(("A", "B")), 1.0)
    assert stats.default_negligible(e3) == ("KB", "KS", "BS", "KBS")
    assert stats.default_negligible(e4) == ("CKB", "CKS", "CBS", "KBS", "CKBS")
    assert stats.default_negligible(e2) == ("AB",)
    # Order of the dict does not matter (the source lists C first).
    assert set(stats.default_negligible(src.ACCURACY_COMBINED.effects)) == set(
        stats.default_negligible(e4)
    )


def test_multi_letter_factor_names():
    names = stats.effect_names(("Kp", "Bd", "Srate"))
    assert names == ("Kp", "Bd", "KpBd", "Srate", "KpSrate", "BdSrate", "KpBdSrate")
    e = dict.fromkeys(names, 1.0)
    assert stats.interaction_order("KpBdSrate", e) == 3
    assert stats.default_negligible(e) == ("KpBd", "KpSrate", "BdSrate", "KpBdSrate")


@pytest.mark.parametrize(
    ("confidence", "dof", "t"),
    [  # two-sided t table values
        (0.95, 1, 12.7062),
        (0.95, 3, 3.1824),
        (0.95, 4, 2.7764),
        (0.95, 5, 2.5706),
        (0.99, 5, 4.0321),
        (0.999, 5, 6.8688),
        (0.95, 30, 2.0423),
    ],
)
def test_half_width_uses_t_quantiles(confidence, dof, t):
    assert stats.half_width(1.0, dof, confidence) == pytest.approx(t, abs=5e-5)
    assert stats.half_width(0.5, dof, confidence) == pytest.approx(t / 2, abs=5e-5)


# ============================================================================ power


def test_power_formula_by_hand():
    delta, sigma, n = 2.75, 3.724, 12
    z = 1.959963984540054  # z_{0.025}
    shift = delta * math.sqrt(n) / sigma  # 2.5580...
    beta = phi(z - shift) - phi(-z - shift)
    assert stats.type_ii_error(delta, sigma, n) == pytest.approx(beta, abs=1e-12)
    assert stats.power(delta, sigma, n) == pytest.approx(1 - beta, abs=1e-12)
    assert stats.power(delta, sigma, n) == pytest.approx(0.72512, abs=1e-5)


def test_power_limits_and_symmetry():
    assert stats.power(0.0, 1.0, 12) == pytest.approx(0.05)  # no effect: power = alpha
    assert stats.power(0.0, 1.0, 12, alpha=0.01) == pytest.approx(0.01)
    assert stats.power(-2.75, 3.724, 12) == pytest.approx(stats.power(2.75, 3.724, 12))
    powers = [stats.power(1.0, 3.0, n) for n in range(2, 60, 4)]
    assert powers == sorted(powers)


def test_pooled_standard_deviation():
    a = [1.0, 2.0, 3.0, 4.0]
    b = [2.0, 4.0, 9.0]
    s2 = (np.var(a, ddof=1) * 3 + np.var(b, ddof=1) * 2) / (3 + 2)
    assert stats.pooled_standard_deviation(a, b) == pytest.approx(math.sqrt(s2))
    assert stats.pooled_standard_deviation(a) == pytest.approx(np.std(a, ddof=1))


# ============================================================================ bad input


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: stats.effects(np.zeros(7), KBS), r"shape \(8,\)"),
        (lambda: stats.effects(np.zeros(16), KBS), r"Yates"),
        (lambda: stats.effects(np.zeros((4, 3)), KBS), r"replicates"),
        (lambda: stats.effects(np.zeros((8, 0)), KBS), r"no replicates"),
        (lambda: stats.effects([np.nan] * 8, KBS), r"finite"),
        (lambda: stats.effects(np.zeros(8), "KBS"), r"not the string"),
        (lambda: stats.effects(np.zeros(8), ("K", "K", "S")), r"distinct"),
        (lambda: stats.effects(np.zeros(8), ("A", "B", "AB")), r"concatenation"),
        (lambda: stats.effects(np.zeros(1), ()), r"1 to"),
        (lambda: stats.standard_error({"K": 1.0, "KB": 1.0, "B": 1.0}, ["KX"]), r"unknown.*KX"),
        (lambda: stats.standard_error({"K": 1.0, "KB": 1.0, "B": 1.0}, []), r"at least one"),
        (lambda: stats.standard_error({"K": 1.0, "KB": 1.0, "B": 1.0}, "KB"), r"not the string"),
        (lambda: stats.standard_error({"K": 1.0}), r"one-factor"),
        (lambda: stats.half_width(1.0, 3, 95), r"confidence.*between 0 and 1"),
        (lambda: stats.half_width(1.0, 3, 0.0), r"confidence"),
        (lambda: stats.half_width(1.0, 3, 1.0), r"confidence"),
        (lambda: stats.half_width(1.0, 3, -0.5), r"confidence"),
        (lambda: stats.half_width(1.0, 0, 0.95), r"dof"),
        (lambda: stats.half_width(-1.0, 3, 0.95), r"se"),
        (lambda: stats.power(1.0, 0.0, 12), r"sigma"),
        (lambda: stats.power(1.0, 1.0, 0), r"\bn\b"),
        (lambda: stats.power(1.0, 1.0, 12, alpha=1.0), r"alpha"),
        (lambda: stats.responses_from_effects(0.0, {"K": 1.0}, KBS), r"missing"),
        (lambda: stats.replicate_standard_error(np.zeros((8, 1))), r"r >= 2"),
        (lambda: stats.effect_table({"K": 1, "B": 1, "KB": 0.1}, None, [0.95, 99]), r"confidence"),
    ],
)  # fmt: skip
def test_bad_input_raises_clear_value_error(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ============================================================================ markdown table


def test_markdown_table_flags_significance():
    a = src.AMPLITUDE_COMBINED
    table = stats.effect_table(a.effects, a.inferred_pooled, title="amplitude 2^4")
    md = table.to_markdown()
    rows = {line.split("|")[1].strip(): line for line in md.splitlines() if line.startswith("| ")}
    assert "| C | -6.490 | *** |" in rows["C"]
    for name in ("B", "KB", "KS"):
        assert "| ** |" in rows[name]
    assert "|  |" in rows["BS"]  # |-1.26| < 1.276: not significant
    assert "pooled into s.e." in rows["CKBS"]
    assert "s.e. = 0.497 from CKB, CKS, CBS, KBS, CKBS (5 dof)" in md
    assert "±2.002 (99%)" in md and "±3.410 (99.9%)" in md
    assert md.startswith("**amplitude 2^4**")
    assert len([r for r in rows if r not in ("effect",)]) == 15


def test_markdown_table_with_mean():
    a = src.ACCURACY_TRADITIONAL
    md = stats.effect_table(a.effects, a.inferred_pooled, [0.95], mean=a.mean).to_markdown()
    assert "| mean | 7.260 |" in md
    assert "| K | -3.125 | * |" in md


# ============================================================================ purity


def test_stats_module_is_pure():
    code = (
        "import sys, experiments.stats, experiments.source_figures;"
        "bad = [m for m in ('matplotlib', 'pyglet', 'serial', 'pandas') if m in sys.modules];"
        "print(bad)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "[]"


# ============================================================================ the source's figures
#
# Which effects the source pooled is not printed; `inferred_pooled` is the subset
# that reproduces its figures, and it is the module's default pool in every case
# except the traditional-accuracy table (which left out the significant BS).

REPRODUCED = [  # (analysis, confidence, published half-width, digits printed)
    (src.ACCURACY_TRADITIONAL, 0.95, 0.882, 3),
    (src.ACCURACY_DECAFF, 0.95, 2.41, 2),
    (src.ACCURACY_COMBINED, 0.95, 1.80, 2),
    (src.AMPLITUDE_DECAFF, 0.95, 1.19, 2),
    (src.AMPLITUDE_COMBINED, 0.99, 2.00, 2),
    (src.AMPLITUDE_COMBINED, 0.999, 3.41, 2),
]


@pytest.mark.parametrize(("a", "confidence", "published", "digits"), REPRODUCED)
def test_published_half_widths_reproduce(a, confidence, published, digits):
    se = stats.standard_error(a.effects, a.inferred_pooled)
    hw = stats.half_width(se, len(a.inferred_pooled), confidence)
    assert round(hw, digits) == published


@pytest.mark.parametrize(
    "a",
    [src.ACCURACY_TRADITIONAL, src.ACCURACY_DECAFF, src.AMPLITUDE_DECAFF, src.AMPLITUDE_COMBINED],
    ids=lambda a: a.name,
)
def test_published_standard_errors_reproduce(a):
    assert round(stats.standard_error(a.effects, a.inferred_pooled), 3) == a.standard_error


def test_default_pool_is_what_the_source_used_except_traditional_accuracy():
    for a in (
        src.ACCURACY_DECAFF,
        src.ACCURACY_COMBINED,
        src.AMPLITUDE_DECAFF,
        src.AMPLITUDE_COMBINED,
    ):
        assert set(stats.default_negligible(a.effects)) == set(a.inferred_pooled)
    a = src.ACCURACY_TRADITIONAL
    assert set(stats.default_negligible(a.effects)) - set(a.inferred_pooled) == {"BS"}
    # With BS pooled the s.e. would be 1.02 (±2.83 at 4 dof) and only K would be significant.
    se = stats.standard_error(a.effects)
    assert round(se, 2) == 1.02
    assert stats.effect_table(a.effects, confidences=[0.95]).significant() == ("K",)


@pytest.mark.parametrize(
    "a",
    [src.ACCURACY_TRADITIONAL, src.ACCURACY_DECAFF, src.ACCURACY_COMBINED, src.AMPLITUDE_DECAFF,
     src.AMPLITUDE_COMBINED],
    ids=lambda a: a.name,
)  # fmt: skip
def test_published_significance_lists_reproduce(a):
    table = stats.effect_table(a.effects, a.inferred_pooled, [0.95])
    assert set(table.significant(0.95)) == set(a.significant)


def test_combined_amplitude_significance_at_each_level():
    a = src.AMPLITUDE_COMBINED
    table = stats.effect_table(a.effects, a.inferred_pooled)
    for confidence, names in src.AMPLITUDE_COMBINED_SIGNIFICANT.items():
        assert set(table.significant(confidence)) == set(names)


def test_predictive_model_eq_4_4_reproduces():
    a = src.ACCURACY_TRADITIONAL
    coefficients = stats.model_coefficients(a.effects, a.significant)
    for term, published in src.PREDICTIVE_MODEL_TRADITIONAL_ACCURACY.items():
        if term != "mean":
            assert round(coefficients[term], 2) == published


def test_amplitude_power_reproduces():
    p = src.POWER_AMPLITUDE
    assert round(stats.type_ii_error(p.delta, p.sigma, p.n), 4) == p.beta
    assert round(stats.power(p.delta, p.sigma, p.n), 3) == p.power


# ------------------------------------------------------------------------ expected discrepancies


def test_discrepancy_power_0_726_is_a_normal_table_lookup():
    """Exact Φ gives β = 0.2749, power 0.725; the source prints β = 0.274, power 0.726.
    Reading Φ from a two-decimal normal table, Φ(1.96 − 2.558) = Φ(−0.60) = 0.2743,
    gives exactly the printed figures. The module keeps the exact Φ."""
    p = src.POWER_ACCURACY
    assert round(stats.power(p.delta, p.sigma, p.n), 3) == 0.725 != p.power
    assert round(stats.type_ii_error(p.delta, p.sigma, p.n), 3) == 0.275 != p.beta
    shift = p.delta * math.sqrt(p.n) / p.sigma
    table_beta = phi(round(1.96 - shift, 2)) - phi(round(-1.96 - shift, 2))
    assert round(table_beta, 3) == p.beta
    assert round(1 - table_beta, 3) == p.power


def test_discrepancy_traditional_amplitude_se_0_279_matches_no_pool():
    """No subset of the printed effects has an RMS that rounds to 0.279 (only KS, 0.19,
    is smaller than 0.279, and no mix with it lands there). The printed pair 0.279 / ±0.89
    is self-consistent at 3 dof (0.279 × 3.182 = 0.888), like 0.277 / ±0.882 printed for
    the accuracy table above it; the default pool gives s.e. 2.43 (±6.74)."""
    a = src.AMPLITUDE_TRADITIONAL
    names = list(a.effects)
    rms = [
        stats.standard_error(a.effects, pool)
        for r in range(1, len(names) + 1)
        for pool in itertools.combinations(names, r)
    ]
    assert all(round(v, 3) != a.standard_error for v in rms)
    assert round(stats.half_width(a.standard_error, 3, 0.95), 2) == a.half_widths[0.95]
    table = stats.effect_table(a.effects, confidences=[0.95])
    assert round(table.standard_error, 2) == 2.43
    assert round(table.half_widths[0.95], 2) == 6.74
    assert table.significant() == ()  # the source finds K, B, KB, BS with its ±0.89


def test_discrepancy_combined_accuracy_se_printed_0_708_is_0_702():
    """The five 3- and 4-factor interactions give s.e. 0.702 and ±1.804, so the printed
    ±1.80 follows; the printed s.e. 0.708 would give ±1.82. Rounding of the printed
    effects (±0.005 each) moves the s.e. by at most 0.004, not 0.006."""
    a = src.ACCURACY_COMBINED
    se = stats.standard_error(a.effects, a.inferred_pooled)
    assert round(se, 3) == 0.702 != a.standard_error
    assert round(stats.half_width(a.standard_error, 5, 0.95), 2) == 1.82 != a.half_widths[0.95]
    bound = sum(abs(a.effects[n]) for n in a.inferred_pooled) * 0.005 / (5 * se)
    assert se + bound < a.standard_error - 0.0005


def test_discrepancy_combined_amplitude_95_percent_half_width():
    """s.e. 0.497 (reproduced) × t(0.975, 5) = 2.5706 gives ±1.28, printed ±1.29; any
    s.e. that rounds to 0.497 gives 1.2763–1.2789. The 99 % and 99.9 % values reproduce."""
    a = src.AMPLITUDE_COMBINED
    se = stats.standard_error(a.effects, a.inferred_pooled)
    assert round(stats.half_width(se, 5, 0.95), 2) == 1.28 != a.half_widths[0.95]
    assert stats.half_width(0.4975, 5, 0.95) < 1.285
    # The significance list is unaffected: BS (|-1.26|) is out either way.
    assert "BS" not in stats.effect_table(a.effects, a.inferred_pooled).significant()


def test_discrepancy_combined_amplitude_prose_names_other_effects():
    a = src.AMPLITUDE_COMBINED
    table = stats.effect_table(a.effects, a.inferred_pooled, [0.95])
    assert set(table.significant()) == set(a.significant)
    assert set(table.significant()) != set(a.significant_text)


@pytest.mark.parametrize(
    ("trad", "decaff", "combined"),
    [
        (src.ACCURACY_TRADITIONAL, src.ACCURACY_DECAFF, src.ACCURACY_COMBINED),
        (src.AMPLITUDE_TRADITIONAL, src.AMPLITUDE_DECAFF, src.AMPLITUDE_COMBINED),
    ],
    ids=["accuracy", "amplitude"],
)
def test_discrepancy_2_4_tables_disagree_with_the_2_3_tables(trad, decaff, combined):
    """The 2^4 design is the two 2^3 designs side by side, so its effects are fixed by
    theirs (E4(X) = mean of the two, E4(CX) = half the difference, C high = DECAFF).
    C, KB, S, CS agree in both (B, KBS, CKBS too for amplitude); K, CK, CB, CKB, KS, CKS,
    BS, CBS disagree in both, far beyond the rounding of the printed effects."""
    y = np.empty(16)
    y[0::2] = stats.responses_from_effects(trad.mean, trad.effects, KBS)
    y[1::2] = stats.responses_from_effects(decaff.mean, decaff.effects, KBS)
    derived = stats.effects(y, CKBS)
    agree = {n for n in derived if abs(derived[n] - combined.effects[n]) < 0.011}
    assert {"C", "KB", "S", "CS"} <= agree
    assert {"K", "CK", "CB", "CKB", "KS", "CKS", "BS", "CBS"}.isdisjoint(agree)
    # The 2^3 tables imply plausible (positive) cell means; ...
    assert y.min() > 0


def test_discrepancy_published_2_4_amplitude_implies_a_negative_amplitude():
    a = src.AMPLITUDE_COMBINED
    grand = (src.MEANS["amplitude_traditional"] + src.MEANS["amplitude_decaff"]) / 2
    y = stats.responses_from_effects(grand, a.effects, CKBS)
    # Run "c" (DECAFF, K, B, S all low) would have amplitude -3.5 degrees: impossible
    # for max - min. Its significance conclusions are nevertheless what we reproduce.
    assert y.min() < -3
    assert int(np.argmin(y)) == 1
