"""``./run demo`` refuses every bad value itself (issue 26): one line, exit 2, no run folder.

The 26 values of the issue each reached a child process and ended as "vr-pc
/ haptic-pc / the board emulator did not start" (exit 1) with a run folder
left behind; an empty ``--seconds=`` printed the whole usage text. In-process
(``demo.__main__.main``): nothing is started, so nothing must be.
"""

from __future__ import annotations

import pytest

from demo.__main__ import main
from demo.checks import DEMO_RANGES
from haptic_pc.cli import FLAG_RANGES as HAPTIC_RANGES
from vr_pc.cli import FLAG_RANGES as VR_RANGES

HAND = ["--fingers", "3"]
ISSUE_26 = [
    *[["--stiffness", v] for v in ("nan", "inf", "-1", "1e308")],
    *[["--damping", v] for v in ("nan", "inf", "-1", "1e308")],
    *[["--exchange-hz", v] for v in ("0", "nan", "inf", "-1", "1e308")],
    ["--seconds", "1e308"],
    *[["--device", "firmata", "--board-baud", v] for v in ("0", "-1")],
    *[[*HAND, "--object", f"cylinder:{v}"] for v in ("0", "nan", "inf", "-1", "1e308", "")],
    *[["--operator-param", f"press_deg={v}"] for v in ("nan", "inf", "1e308", "")],
]
EMPTY = [[f"{flag}="] for flag in DEMO_RANGES] + [["--operator-param="], ["--operator="]]


def test_the_issues_list_is_26_values() -> None:
    assert len(ISSUE_26) == 26


def _exit_code(argv: list[str]) -> int:
    """main's return, or the parser's exit (a numeric flag is refused as it is parsed)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


@pytest.mark.parametrize("argv", ISSUE_26 + EMPTY, ids=lambda a: " ".join(a))
def test_a_bad_value_is_one_line_exit_2_and_no_run_folder(argv, tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert _exit_code([*argv, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr()
    lines = [ln for ln in err.err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines  # one line, never the usage text
    assert not out.exists()  # no run folder, so no process either
    assert err.out == ""


def test_the_demo_uses_the_programs_own_ranges() -> None:
    for flag in ("--surface", "--stiffness", "--damping"):
        assert DEMO_RANGES[flag] is VR_RANGES[flag]
    for flag in ("--exchange-hz", "--fingers", "--finger-stagger", "--board-baud"):
        assert DEMO_RANGES[flag] is HAPTIC_RANGES[flag]
