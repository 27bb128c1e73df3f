"""robot-pc's command line: bad input is one line and its exit code; no MuJoCo says how to
install it (in-process: no port is opened before the input is checked)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from robot_pc import cli

REPO = Path(__file__).resolve().parents[2]


def _run(capsys, *argv: str) -> tuple[int, str]:
    code = cli.main(["--port", "/nonexistent/tty", *argv])
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    "flag", ["--force-scale", "--link-delay-ms", "--handshake-timeout", "--screenshot-every",
             "--seconds"],
)  # fmt: skip
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e308", "-1", ""])
def test_bad_numbers_exit_2_in_one_line(capsys, flag: str, value: str) -> None:
    code, err = _run(capsys, flag, value)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and flag in err


def test_force_scale_zero_and_a_bad_fault_are_refused(capsys) -> None:
    bad = [["--force-scale", "0"], ["--sensor-fault", "sonar:1"],
           ["--sensor-fault", "range-nan:nan"], ["--sensor-fault", "range-nan:-1"]]  # fmt: skip
    for argv in bad:
        code, err = _run(capsys, *argv)
        assert code == 2 and len(err.strip().splitlines()) == 1, (argv, err)


def test_a_malformed_or_unreachable_scene_is_one_line(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "robot_bad.toml"
    for text, words in [
        ("[robot\n", "not TOML"),
        ("[object]\nangle_deg = 200.0\n", "cannot reach"),
        ("[object]\nangle_deg = 10.0\n", "start inside"),
        ("[robot]\nservo_bandwidth_hz = nan\n", "servo_bandwidth_hz"),
        ("[robot]\nspeed = 1\n", "unknown key"),
    ]:
        bad.write_text(text)
        code, err = _run(capsys, "--scene", str(bad))
        assert code == 2, err
        assert len(err.strip().splitlines()) == 1 and words in err, err
    code, err = _run(capsys, "--scene", "no_such_robot_scene")
    assert code == 2 and len(err.strip().splitlines()) == 1


def test_screenshot_flags_need_each_other(capsys) -> None:
    assert _run(capsys, "--screenshot", "x.png")[0] == 2
    assert _run(capsys, "--headless", "--screenshot-every", "1")[0] == 2


def test_an_existing_log_is_never_overwritten(capsys, tmp_path: Path) -> None:
    log = tmp_path / "robot.csv"
    log.write_text("keep")
    code, err = _run(capsys, "--log", str(log))
    assert code == 2 and "exists" in err and log.read_text() == "keep"


def test_without_mujoco_it_says_how_to_install_it(capsys, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    code, err = _run(capsys)
    assert code == 5
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "pip install 'decaff[robot]'" in lines[0]


def test_a_missing_port_is_exit_3(capsys) -> None:
    pytest.importorskip("mujoco")
    code, err = _run(capsys, "--seconds", "1")
    assert code == 3, err


def test_help_and_version(capsys) -> None:
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "--link-delay-ms" in out and "--force-scale" in out and "exit codes" in out
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("robot-pc ")
