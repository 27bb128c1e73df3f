"""shared.ranges: the checked numbers every flag, scene value and operator parameter uses."""

from __future__ import annotations

import argparse
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from shared.ranges import EXIT_CONFIG, OneLineParser, Range


def test_describe_states_the_interval_and_unit() -> None:
    assert Range(0, 180, "deg").describe() == "0..180 deg"
    assert Range(0, 3600, "s", lo_open=True).describe() == "a positive number up to 3600 s"
    assert Range(1, 99, whole=True).describe() == "a whole number 1..99"
    assert Range(0.001, 60, "s").describe() == "0.001..60 s"
    assert Range(50, 4_000_000, "baud").describe() == "50..4000000 baud"  # no 4e+06
    assert Range(-10, 190, "deg").describe() == "-10..190 deg"


@pytest.mark.parametrize(
    ("value", "problem"),
    [
        (math.nan, "is not finite"),
        (math.inf, "is not finite"),
        (-math.inf, "is not finite"),
        ("nan", "is not finite"),
        ("inf", "is not finite"),
        ("1e308", "is out of range"),
        (1e308, "is out of range"),
        (10**400, "is not finite"),  # an int beyond the float range
        (-1, "is out of range"),
        (181, "is out of range"),
        ("abc", "is not a number"),
        ("", "is not a number"),
        (True, "is not a number"),
        (None, "is not a number"),
        ([1], "is not a number"),
    ],
)
def test_check_refuses_with_one_line_naming_the_key(value, problem) -> None:
    with pytest.raises(ValueError) as exc:
        Range(0, 180, "deg").check("wall.surface_deg", value)
    msg = str(exc.value)
    assert msg.startswith("wall.surface_deg = ") and problem in msg and "0..180 deg" in msg
    assert "\n" not in msg


def test_check_returns_the_value_ends_included() -> None:
    r = Range(0, 180, "deg")
    assert (
        r.check("k", 0) == 0.0 and r.check("k", "180") == 180.0 and r.check("k", " 45.5 ") == 45.5
    )
    assert isinstance(r.check("k", 3), float)
    with pytest.raises(ValueError, match="out of range"):
        Range(0, 1, lo_open=True).check("k", 0)
    assert Range(0, 1, lo_open=True).check("k", 1e-300) == 1e-300


def test_whole_ranges_return_ints_and_refuse_fractions() -> None:
    r = Range(1, 100, whole=True)
    assert r.check("taps", "20") == 20 and isinstance(r.check("taps", 20.0), int)
    with pytest.raises(ValueError, match="taps = 2.5 is not a whole number"):
        r.check("taps", 2.5)


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_anything_that_passes_is_finite_and_inside(x: float) -> None:
    r = Range(-5, 7.5, "m")
    try:
        got = r.check("x", x)
    except ValueError:
        assert not (math.isfinite(x) and -5 <= x <= 7.5)
    else:
        assert math.isfinite(got) and -5 <= got <= 7.5 and got == x


def test_a_range_must_itself_be_finite() -> None:
    with pytest.raises(ValueError):
        Range(0, math.inf)
    with pytest.raises(ValueError):
        Range(2, 1)


def test_one_line_parser_error_is_one_line_exit_2(capsys) -> None:
    p = OneLineParser(prog="prog")
    p.add_argument("--rate", type=Range(1, 20_000, "Hz").arg_type(), default=1000.0)
    assert p.parse_args(["--rate", "500"]).rate == 500.0
    for bad in ("1e308", "nan", "inf", "-1", "fast"):
        with pytest.raises(SystemExit) as exc:
            p.parse_args(["--rate", bad])
        assert exc.value.code == EXIT_CONFIG == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        assert err.startswith(f"prog: error: argument --rate: '{bad}' ")
        assert "1..20000 Hz" in err and "prog --help" in err
    with pytest.raises(SystemExit) as exc:
        p.parse_args(["--nope"])
    assert exc.value.code == 2 and capsys.readouterr().err.count("\n") == 1


def test_arg_type_is_an_argparse_type() -> None:
    parse = Range(0, 10, "s").arg_type()
    assert parse("2.5") == 2.5
    with pytest.raises(argparse.ArgumentTypeError, match="'11' is out of range; expected 0..10 s"):
        parse("11")


def test_the_readme_ranges_table_matches_both_programs() -> None:
    """docs/running.md's "Checked values" table states the ranges the code checks."""
    import re
    from pathlib import Path

    from haptic_pc.cli import FLAG_RANGES as HAPTIC
    from vr_pc.cli import FLAG_RANGES as VR

    text = (Path(__file__).resolve().parents[2] / "docs" / "running.md").read_text()
    table = text[text.index("| haptic-pc flag | range |") :].split("\n\n")[0]
    stated: dict[tuple[str, str], set[float]] = {}
    for row in table.splitlines()[2:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        for program, (flags, rng) in (("haptic", cells[0:2]), ("vr", cells[2:4])):
            spaced = rng.replace("..", " ")
            numbers = {float(x) for x in re.findall(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e\d+)?", spaced)}
            for flag in re.findall(r"`(--[a-z-]+)`", flags):
                stated[(program, flag)] = numbers
    for program, ranges in (("haptic", HAPTIC), ("vr", VR)):
        for flag, r in ranges.items():
            numbers = stated[(program, flag)]
            assert r.hi in numbers, (program, flag, numbers)
            assert r.lo_open or r.lo in numbers, (program, flag, numbers)
