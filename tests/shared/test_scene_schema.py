"""One list of scene names for both programs (issue 26): a typo is refused by each."""

from __future__ import annotations

import dataclasses

import pytest

from haptic_pc import cli as haptic_cli
from shared.app import ExitCode
from shared.scene_schema import SIMULATION_TABLES, WALL_KEYS
from simulation import scene as sim_scene
from simulation.params import WallParams
from vr_pc import cli as vr_cli

GOOD = """
[scene]
name = "typo"
[operator]
script = "press_and_hold"
[wall]
surface_deg = 60.0
stiffness_n_per_m = 7142.0
"""


def test_the_simulation_uses_the_shared_names() -> None:
    assert sim_scene.TOP_KEYS == SIMULATION_TABLES
    assert set(sim_scene.WALL_KEYS) <= set(WALL_KEYS)  # (its numbers; the flags are bools)
    assert {f.name for f in dataclasses.fields(WallParams)} == set(WALL_KEYS)


@pytest.mark.parametrize(
    ("text", "named"),
    [
        (
            GOOD.replace("stiffness_n_per_m", "stiffnes_n_per_m"),
            "wall.stiffnes_n_per_m: unknown key",
        ),
        (GOOD + "\n[wal]\nsurface_deg = 50.0\n", "wal: unknown table"),
    ],
)
def test_a_misspelt_scene_name_is_refused_by_both_programs(tmp_path, capsys, text, named):
    path = tmp_path / "typo.toml"
    path.write_text(text)
    rc = vr_cli.main(["--port", str(tmp_path / "no-tty"), "--no-window", "--scene", str(path)])
    err = capsys.readouterr().err
    assert rc == ExitCode.CONFIG and named in err, err
    rc = haptic_cli.main(["--port", str(tmp_path / "no-tty"), "--scene", str(path), "--no-keys"])
    err = capsys.readouterr().err
    assert rc == ExitCode.CONFIG and named in err, err


def test_the_correct_file_is_taken_by_vr_pc(tmp_path, capsys) -> None:
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    # it gets past the scene (to the missing port: exit 3, not a scene error)
    assert (
        vr_cli.main(["--port", str(tmp_path / "no-tty"), "--no-window", "--scene", str(path)]) == 3
    )
    assert "unknown" not in capsys.readouterr().err
