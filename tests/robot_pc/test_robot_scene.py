"""robot_pc.scene: the robot scene TOML and the pure TOML-to-MJCF function."""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from robot_pc.scene import (
    CONTACT_IMPEDANCE,
    RobotSceneError,
    load_robot_scene,
    parse_robot_scene,
    to_mjcf,
)

REPO = Path(__file__).resolve().parents[2]
SCENES = sorted((REPO / "scenes").glob("robot_*.toml"))
BAD = [math.nan, math.inf, -math.inf, 1e308, -1e308, -1.0]


def test_bundled_robot_scenes_exist_and_load() -> None:
    names = [p.stem for p in SCENES]
    assert "robot_slow" in names  # the default: the slow robot of the source's §2.3
    slow = load_robot_scene(REPO / "scenes" / "robot_slow.toml")
    assert slow.finger.servo_bandwidth_hz == 5.0
    assert slow.object.angle_deg == 60.0


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_mjcf_carries_the_scene(path: Path) -> None:
    scene = load_robot_scene(path)
    root = ET.fromstring(to_mjcf(scene))
    f, o = scene.finger, scene.object
    assert float(root.find("option").get("timestep")) == pytest.approx(f.timestep_s)
    hinge = root.find(".//joint[@name='hinge']")
    assert [float(x) for x in hinge.get("range").split()] == pytest.approx([0.0, math.pi])
    obj = root.find(".//body[@name='object']")
    assert float(obj.get("euler").split()[2]) == pytest.approx(math.radians(o.angle_deg))
    tip = root.find(".//geom[@name='tip']")
    assert float(tip.get("size")) == pytest.approx(f.tip_radius_m)
    assert float(tip.get("pos").split()[0]) == pytest.approx(f.finger_length_m)
    servo = root.find(".//motor[@name='servo']")
    lo, hi = (float(x) for x in servo.get("ctrlrange").split())
    assert (lo, hi) == pytest.approx((-f.torque_limit_n_m, f.torque_limit_n_m))
    # the object's K as solref: its impact frequency sqrt(K / m_tip) over the solver's c
    k, b = (float(x) for x in obj.find("geom").get("solref").split())
    assert k < 0 and b < 0
    w2 = o.stiffness_n_per_m / f.tip_mass_kg
    assert w2 <= -k <= w2 * 1.05
    solimp = [float(x) for x in root.find("default/geom").get("solimp").split()]
    assert solimp[:2] == [CONTACT_IMPEDANCE, CONTACT_IMPEDANCE]  # d constant in depth
    sensors = {e.tag: e.get("site") or e.get("joint") for e in root.find("sensor")}
    assert sensors == {"rangefinder": "tip", "touch": "tip", "jointpos": "hinge",
                       "jointvel": "hinge"}  # fmt: skip


def test_mjcf_compiles_in_mujoco() -> None:
    mujoco = pytest.importorskip("mujoco")
    scene = load_robot_scene(REPO / "scenes" / "robot_slow.toml")
    model = mujoco.MjModel.from_xml_string(to_mjcf(scene))
    assert model.nq == 1 and model.nu == 1 and model.nsensor == 4
    # the hinge's inertia is what the servo gains were computed for
    assert model.dof_invweight0[0] == pytest.approx(1.0 / scene.finger.inertia_kg_m2, rel=1e-6)


def _table(path: Path) -> dict:
    return tomllib.loads(path.read_text())


@pytest.mark.parametrize("value", BAD)
@pytest.mark.parametrize(
    "section,key",
    [("robot", "servo_bandwidth_hz"), ("robot", "torque_limit_n_m"),
     ("object", "stiffness_n_per_m"), ("sensor", "proximity_range_deg")],
)  # fmt: skip
def test_bad_numbers_are_one_line_naming_the_key(section: str, key: str, value: float) -> None:
    table = _table(SCENES[0])
    table[section][key] = value
    with pytest.raises(RobotSceneError) as err:
        parse_robot_scene(table, "x.toml")
    text = str(err.value)
    assert "\n" not in text and f"[{section}] {key}" in text and text.startswith("x.toml: ")


def test_unknown_keys_tables_and_types_are_refused() -> None:
    for mutate, words in [
        (lambda t: t["robot"].update(bandwith_hz=5), "unknown key 'bandwith_hz'"),
        (lambda t: t.update(gripper={}), "unknown table [gripper]"),
        (lambda t: t["robot"].update(velocity_feedforward=1), "true or false"),
        (lambda t: t["object"].update(angle_deg=True), "must be a number"),
        (lambda t: t["object"].update(angle_deg="60"), "must be a number"),
        (lambda t: t.update(object=[]), "must be a table"),
    ]:
        table = _table(SCENES[0])
        mutate(table)
        with pytest.raises(RobotSceneError, match=None) as err:
            parse_robot_scene(table, "x.toml")
        assert words in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("angle", [181.0, 200.0, 0.0, -10.0, 15.0, 20.0])
def test_an_object_the_finger_cannot_reach_is_refused(angle: float) -> None:
    table = _table(SCENES[0])
    table["object"]["angle_deg"] = angle
    with pytest.raises(RobotSceneError) as err:
        parse_robot_scene(table, "x.toml")
    assert "cannot reach" in str(err.value) or "start inside" in str(err.value)


def test_a_file_that_is_not_toml_or_missing(tmp_path: Path) -> None:
    bad = tmp_path / "robot_bad.toml"
    bad.write_text("[robot\nservo = 5")
    with pytest.raises(RobotSceneError, match="not TOML"):
        load_robot_scene(bad)
    with pytest.raises(RobotSceneError, match="cannot read"):
        load_robot_scene(tmp_path / "none.toml")
    empty = tmp_path / "robot_empty.toml"
    empty.write_text("")
    assert load_robot_scene(empty).object.angle_deg == 60.0  # every default
