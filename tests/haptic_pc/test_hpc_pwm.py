"""PWM: long-run duty error for every duty 0..1 in 0.01 steps, and the ripple of each."""

from __future__ import annotations

import itertools

import pytest

from haptic_pc.pwm import (
    NESTED_LONG_RUN_BOUND,
    ErrorAccumulatingPwm,
    NestedLoopPwm,
    make_modulator,
    nested_loop_plan,
)

DUTIES = [k / 100 for k in range(101)]
N_CYCLES = 7400  # a whole number of the source example's 2/3 - 1/37 pattern (3 * 37 ...)
WINDOW = 10  # cycles: 10 ms at 1 kHz, the order of the motor's and the finger's low-pass


def _measure(mod, duty: float, n: int = N_CYCLES, w: int = WINDOW) -> tuple[float, float]:
    out = [mod.step(duty) for _ in range(n)]
    long_run = abs(sum(out) / n - duty)
    cs = [0, *itertools.accumulate(out)]
    ripple = max(abs((cs[i + w] - cs[i]) / w - duty) for i in range(n - w + 1))
    return long_run, ripple


@pytest.fixture(scope="module")
def table() -> dict[str, list[tuple[float, float]]]:
    return {
        name: [_measure(make_modulator(name), d) for d in DUTIES]
        for name in ("nested", "accumulator")
    }


def test_source_example_0_64_is_two_thirds_minus_one_37th() -> None:
    assert nested_loop_plan(0.64) == (2, 3, 37, -1)
    assert nested_loop_plan(0.80) == (4, 5, 0, 0)  # "4 on, 1 off"
    m = NestedLoopPwm()
    n = 3 * 37 * 20
    on = sum(m.step(0.64) for _ in range(n))
    assert on / n == pytest.approx(2 / 3 - 1 / 37, abs=2 / n)


def test_nested_loop_long_run_error_within_documented_bound(table) -> None:
    errors = [e for e, _ in table["nested"]]
    assert max(errors) <= NESTED_LONG_RUN_BOUND
    assert errors[0] == 0 and errors[100] == 0


def test_accumulator_long_run_error_within_half_a_cycle(table) -> None:
    for d, (err, _) in zip(DUTIES, table["accumulator"], strict=True):
        assert err <= 0.5 / N_CYCLES + 1e-12, d


def test_accumulator_ripple_is_at_most_one_over_window(table) -> None:
    ripples = [r for _, r in table["accumulator"]]
    assert max(ripples) <= 1 / WINDOW + 1e-12


def test_accumulator_beats_nested_loops(table) -> None:
    nested_err = sum(e for e, _ in table["nested"])
    acc_err = sum(e for e, _ in table["accumulator"])
    assert acc_err < nested_err
    nested_rip = max(r for _, r in table["nested"])
    acc_rip = max(r for _, r in table["accumulator"])
    assert acc_rip < nested_rip
    # the nested loops' ripple is bounded too (measured: 0.16 over 10 cycles)
    assert nested_rip <= 0.2


@pytest.mark.parametrize("name", ["nested", "accumulator"])
def test_extremes_and_nan_are_exact(name) -> None:
    m = make_modulator(name)
    assert not any(m.step(0.0) for _ in range(500))
    assert all(m.step(1.0) for _ in range(500))
    assert not any(m.step(float("nan")) for _ in range(100))
    assert not any(m.step(-3.0) for _ in range(100))
    assert all(m.step(7.0) for _ in range(100))


def test_accumulator_window_bound_holds_across_duty_changes() -> None:
    m = ErrorAccumulatingPwm()
    duties = [0.9] * 37 + [0.05] * 50 + [0.5] * 33 + [0.31] * 100
    out = [m.step(d) for d in duties]
    # |sum(out) - sum(duty)| <= 1/2 from reset, for every prefix
    s_out = s_d = 0.0
    for o, d in zip(out, duties, strict=True):
        s_out += o
        s_d += d
        assert abs(s_out - s_d) <= 0.5 + 1e-9


def test_unknown_modulator() -> None:
    with pytest.raises(ValueError, match="accumulator"):
        make_modulator("pdm")
