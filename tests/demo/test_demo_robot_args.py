"""``./run demo --robot``: its flags are checked before anything starts (one line, exit 2)."""

from __future__ import annotations

from pathlib import Path

import pytest

from demo.__main__ import main


@pytest.mark.parametrize(
    "argv",
    [
        ["--link-delay-ms", v] for v in ("nan", "inf", "-1", "1e308")
    ] + [
        ["--closing-speed", v] for v in ("nan", "inf", "0", "-600", "1e308")
    ] + [
        ["--force-scale", v] for v in ("nan", "inf", "0", "-1")
    ] + [
        ["--depth", "nan"], ["--seconds", "0"], ["--fingers", "2"], ["--mechanism", "rrr"],
        ["--robot-scene", "no_such_scene"], ["--controller", "braking-pulse"],
    ],
)  # fmt: skip
def test_bad_robot_flags_exit_2_in_one_line(argv, capsys, tmp_path: Path) -> None:
    code = main(["--robot", "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("demo: "), err
    assert not any(tmp_path.iterdir()), "a run folder was made for a refused command"


def test_a_malformed_robot_scene_names_the_key(capsys, tmp_path: Path) -> None:
    scene = tmp_path / "robot_bad.toml"
    scene.write_text("[object]\nangle_deg = 250.0\n")
    code = main(["--robot", "--out", str(tmp_path / "out"), "--robot-scene", str(scene)])
    err = capsys.readouterr().err
    assert code == 2 and "cannot reach" in err and len(err.strip().splitlines()) == 1
