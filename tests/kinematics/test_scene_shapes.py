"""kinematics.scene_shapes: the scenes' [start] and [[shape]] read without the simulation,
exactly as the experiments' loader reads them (it uses this module)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from kinematics import scene_shapes as ss
from kinematics.zones import Box, Plane
from simulation.mechanisms.bilateral import LEVER_M
from simulation.mechanisms.scene import load_multidof
from simulation.scene import read_scene_table

REPO = Path(__file__).resolve().parents[2]
SCENES = sorted((REPO / "scenes").glob("multidof_*.toml"))


def test_the_revolute_lever_is_the_simulated_devices():
    assert ss.REVOLUTE_LEVER_M == LEVER_M
    assert ss.geometry("revolute").lever_m == LEVER_M


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_every_bundled_scene_reads_as_the_experiments_read_it(path):
    raw = read_scene_table(path)
    mech = raw["scene"]["mechanism"]
    q0 = ss.parse_start(raw, mech)
    shapes = ss.parse_shapes(raw, ss.geometry(mech).tip(q0))
    scene = load_multidof(path)
    assert q0 == scene.q0
    assert shapes == scene.shapes
    assert all(isinstance(s, Plane | Box) for s in shapes)


def test_importing_it_loads_no_simulation_nor_either_program():
    out = subprocess.run(
        [sys.executable, "-c", "import sys, kinematics.scene_shapes; print(sorted(m for m in "
         "sys.modules if m.split('.')[0] in ('simulation', 'haptic_pc', 'vr_pc', "
         "'experiments')))"],
        capture_output=True, text=True, check=True, cwd=REPO,
    )  # fmt: skip
    assert out.stdout.strip() == "[]"


def _raw(**over):
    raw = {
        "scene": {"mechanism": "3p"},
        "start": {"q_mm": [0.0, 0.0, 0.0]},
        "shape": [{"kind": "plane", "point_mm": [10.0, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]}],
    }
    raw.update(over)
    return raw


def test_shapes_are_placed_from_the_start_tip_in_metres():
    raw = _raw(start={"q_mm": [5.0, 0.0, 0.0]})
    raw["shape"].append({"kind": "box", "center_mm": [-20.0, 0, 0], "half_mm": [2, 3, 4]})
    q0 = ss.parse_start(raw, "3p")
    assert q0 == pytest.approx((0.005, 0.0, 0.0))
    plane, box = ss.parse_shapes(raw, ss.geometry("3p").tip(q0))
    assert plane.signed_distance_m((0.005, 0.0, 0.0)) == pytest.approx(0.010)
    assert box.center_m == pytest.approx((-0.015, 0.0, 0.0))
    assert box.half_m == pytest.approx((0.002, 0.003, 0.004))
    assert ss.parse_start({"start": {"q_deg": [90.0]}}, "revolute") == (math.pi / 2,)


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ({"start": {}}, "start.q_mm: missing key; a 3p scene states it"),
        ({"start": {"q_deg": [0, 0, 0]}}, "start.q_deg: unknown key; known: q_mm"),
        ({"start": {"q_mm": [0, 0]}}, "start.q_mm = [0, 0]: expected a list of 3 numbers"),
        ({"start": {"q_mm": [0, "a", 0]}}, "start.q_mm[1] = 'a': expected a number"),
        ({"start": {"q_mm": [0, 2000, 0]}}, "start.q_mm[1] = 2000"),
        ({"shape": []}, "[[shape]]: missing"),
        ({"shape": [{"kind": "cone"}]}, "shape[0].kind = 'cone': expected one of 'plane', 'box'"),
        ({"shape": [{"kind": "box", "center_mm": [1, 1, 1]}]}, "shape[0].half_mm: missing key"),
        (
            {"shape": [{"kind": "plane", "point_mm": [1, 0, 0], "normal": [0, 0, 0]}]},
            "shape[0].normal = [0, 0, 0]: expected a non-zero vector",
        ),
        (
            {"shape": [{"kind": "box", "center_mm": [0, 0, 0], "half_mm": [1, 1, 1]}]},
            "the start tip is inside a shape",
        ),
        (
            {"shape": [{"kind": "box", "center_mm": [9, 0, 0], "half_mm": [1, 0, 1]}]},
            "shape[0].half_mm[1] = 0",
        ),
        (
            {"shape": [{"kind": "plane", "point_mm": [1, 0, 0], "normal": [1, 0, 0], "x": 1}]},
            "shape[0].x: unknown key",
        ),
    ],
)
def test_a_bad_start_or_shape_is_one_line_naming_the_key(change, says):
    raw = _raw(**change)
    with pytest.raises(ss.ShapeError) as err:
        q0 = ss.parse_start(raw, "3p")
        ss.parse_shapes(raw, ss.geometry("3p").tip(q0))
    assert says in str(err.value)
    assert "\n" not in str(err.value)


def test_an_unknown_mechanism_is_refused():
    with pytest.raises(ValueError, match="mechanism must be one of"):
        ss.geometry("scara")
