"""Scene files: every value finite and in its stated range, required tables and keys required,
unreadable files refused, all with one line naming the file and the key."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest

from experiments.__main__ import main as experiments_main
from experiments.run_scene import run_scene
from shared.ranges import Range
from simulation import EFFECTS, SceneError, load_scene, parse_scene
from simulation.operator import PARAM_RANGES, SCRIPTS
from simulation.scene import (
    DRUM_KEYS,
    FINGER_KEYS,
    REQUIRED,
    SCENE_KEYS,
    WALL_KEYS,
    WORLD_KEYS,
)

WALL_SCENE = {
    "scene": {"name": "t", "duration_s": 0.05, "seed": 5},
    "world": {"drum": "none", "coupled": True},
    "wall": {"surface_deg": 45.0, "stiffness_n_per_m": 7142.0, "damping_n_s_per_m": 40.0},
    "operator": {"script": "fast_grasp", "target_deg": 70.0, "peak_speed_deg_s": 600.0},
}
TABLES = {"scene": SCENE_KEYS, "world": WORLD_KEYS, "finger": FINGER_KEYS, "drum": DRUM_KEYS}
TABLES["wall"] = WALL_KEYS
NUMERIC = [
    (table, key, kind)
    for table, keys in TABLES.items()
    for key, kind in keys.items()
    if isinstance(kind, Range)
]
BAD = [math.nan, math.inf, -math.inf, 1e308, -1e308]


def finger_scene_files(folder: Path) -> list[Path]:
    """The finger scenes (``multidof_*.toml`` are the multi-DOF mechanisms'
    scenes, another format: tests/experiments/test_multidof_scenes.py; ``robot_*.toml``
    the slave robot's, robot_pc.scene)."""
    other = ("multidof_", "robot_")
    return sorted(p for p in folder.glob("*.toml") if not p.name.startswith(other))


def _patched(table: str, key: str, value: object) -> dict:
    raw = copy.deepcopy(WALL_SCENE)
    raw.setdefault(table, {})[key] = value
    return raw


@pytest.mark.parametrize("value", BAD, ids=repr)
@pytest.mark.parametrize(("table", "key", "kind"), NUMERIC, ids=lambda x: str(x))
def test_every_numeric_scene_value_is_finite_and_in_range(table, key, kind, value) -> None:
    with pytest.raises(SceneError) as exc:
        parse_scene(_patched(table, key, value), "my.toml")
    msg = str(exc.value)
    assert msg.startswith(f"my.toml: {table}.{key} = {value!r} ") and "\n" not in msg, msg
    assert kind.describe() in msg


@pytest.mark.parametrize(("table", "key", "kind"), NUMERIC, ids=lambda x: str(x))
def test_just_outside_the_stated_range_is_refused(table, key, kind) -> None:
    outside = [kind.hi * 1.5 + 1.0] + ([] if kind.lo_open else [kind.lo - abs(kind.lo) - 1.0])
    if kind.lo_open:
        outside.append(kind.lo)
    for v in outside:
        with pytest.raises(SceneError, match=f"{table}.{key} = "):
            parse_scene(_patched(table, key, v), "my.toml")


@pytest.mark.parametrize(
    ("table", "key"),
    [(t, k) for t, keys in (("finger", FINGER_KEYS), ("drum", DRUM_KEYS), ("wall", WALL_KEYS))
     for k in keys],
)  # fmt: skip
def test_the_stated_range_ends_run_finite(table, key) -> None:
    """What the ranges let through, the simulation runs: no exception, finite state."""
    kind = TABLES[table][key]
    for end in (kind.hi,) if kind.lo_open else (kind.lo, kind.hi):
        raw = _patched(table, key, end)
        if table == "drum":  # the drum table matters with a drum: a servo-held one
            raw["world"] = {"drum": "servo", "drum_target_deg": 60.0}
            del raw["wall"]
        report = run_scene(parse_scene(raw))
        assert report["finite"] is True, (table, key, end)


@pytest.mark.parametrize(
    "override",
    [
        # f86380c: NameError from generated code
        "drum.coupled_inertia_kg=inf",
        # f86380c: LinAlgError
        "finger.hand_stiffness_n_per_m=inf",
        # f86380c: ran and reported a 6e71 deg penetration as finite
        "wall.force_max_n=inf",
        "wall.force_max_n=nan",
        "wall.stiffness_n_per_m=1e308",
        "finger.bone_mass_kg=0",
        "scene.duration_s=1e308",
    ],
)
def test_experiments_run_set_goes_through_the_same_checks(override, capsys) -> None:
    scene = Path(__file__).resolve().parents[2] / "scenes" / "factorial_Khi_Bhi_S29.toml"
    assert experiments_main(["run", str(scene), "--set", override]) == 2
    err = capsys.readouterr().err
    key, value = override.split("=")
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert f"factorial_Khi_Bhi_S29.toml: {key} = " in err and "expected" in err


@pytest.mark.parametrize("value", [math.nan, math.inf, 1e308, -1e308])
@pytest.mark.parametrize("key", sorted(PARAM_RANGES))
def test_every_operator_parameter_is_checked(key, value) -> None:
    script = next(name for name, cls in SCRIPTS.items() if key in cls.__dataclass_fields__)
    raw = copy.deepcopy(WALL_SCENE)
    raw["operator"] = {"script": script, key: value}
    with pytest.raises(SceneError) as exc:
        parse_scene(raw, "my.toml")
    assert f"my.toml: operator.{key} = " in str(exc.value)
    assert PARAM_RANGES[key].describe() in str(exc.value)


EFFECT_PARAMS = [
    (name, key) for name, cls in EFFECTS.items() for key, d in cls.params.items()
    if not isinstance(d, bool)
]  # fmt: skip


@pytest.mark.parametrize(("effect", "key"), EFFECT_PARAMS)
def test_every_effect_parameter_is_checked(effect, key) -> None:
    cls = EFFECTS[effect]
    for value in (math.nan, 1e308, -1.0, "x"):
        raw = {**copy.deepcopy(WALL_SCENE), "effects": {effect: {key: value}}}
        with pytest.raises(SceneError, match=f"effects.{effect}.{key} = "):
            parse_scene(raw, "my.toml")
    raw = {**copy.deepcopy(WALL_SCENE), "effects": {effect: {key: math.inf}}}
    if cls.neutral.get(key) == math.inf:  # documented: inf = the effect is off
        assert effect not in parse_scene(raw).effect_build().names
    else:
        with pytest.raises(SceneError, match="is not finite"):
            parse_scene(raw, "my.toml")


@pytest.mark.parametrize("table", sorted(REQUIRED))
def test_required_tables_are_required(table) -> None:
    # f86380c: a scene missing a table ran silently with defaults
    raw = copy.deepcopy(WALL_SCENE)
    del raw[table]
    with pytest.raises(SceneError, match=rf"my.toml: \[{table}\]: missing table"):
        parse_scene(raw, "my.toml")


@pytest.mark.parametrize(("table", "key"), [(t, k) for t, ks in REQUIRED.items() for k in ks])
def test_required_keys_are_required(table, key) -> None:
    raw = copy.deepcopy(WALL_SCENE)
    del raw[table][key]
    with pytest.raises(SceneError, match=rf"my.toml: {table}.{key}: missing key"):
        parse_scene(raw, "my.toml")


def test_unknown_keys_are_named() -> None:
    for table in ("scene", "world", "finger", "drum", "wall"):
        with pytest.raises(SceneError, match=rf"my.toml: {table}.bogus_key: unknown key"):
            parse_scene(_patched(table, "bogus_key", 1.0), "my.toml")


def test_shipped_scenes_state_every_required_key(scenes_dir: Path) -> None:
    import tomllib

    for f in finger_scene_files(scenes_dir):
        raw = tomllib.loads(f.read_text())
        for table, keys in REQUIRED.items():
            assert table in raw, (f.name, table)
            for key in keys:
                assert key in raw[table], (f.name, table, key)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        # f86380c: a binary file or a directory gave a traceback
        (lambda p: p.write_bytes(bytes(range(256)) * 8), "not valid TOML: not UTF-8 text"),
        (lambda p: p.mkdir(), "is a directory, not a scene file"),
        # f86380c: an empty file ran silently with defaults
        (lambda p: p.write_text(""), "empty scene file"),
        (lambda p: p.write_text("# nothing but a comment\n"), "empty scene file"),
        (lambda p: p.write_text('[scene]\nname = "x"\n'), "[world]: missing table"),
    ],
)
def test_unreadable_or_empty_files_are_one_line_errors(tmp_path, capsys, make, message) -> None:
    path = tmp_path / "s.toml"
    make(path)
    with pytest.raises(SceneError) as exc:
        load_scene(path)
    assert str(exc.value).startswith(str(path)) and message in str(exc.value)
    assert experiments_main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_haptic_pc_scene_errors_exit_2_with_one_line(tmp_path, capsys) -> None:
    from haptic_pc.cli import main

    empty = tmp_path / "empty.toml"
    empty.write_text("")
    inf = tmp_path / "inf.toml"
    inf.write_text(
        '[scene]\nname = "x"\n[world]\ndrum = "none"\ncoupled = true\n'
        '[drum]\ncoupled_inertia_kg = inf\n[operator]\nscript = "tapping"\n'
    )
    for path, message in ((empty, "empty scene file"), (inf, "drum.coupled_inertia_kg = inf")):
        assert main(["--port", "x", "--no-keys", "--scene", str(path)]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
