"""scenes/multidof_*.toml: every one runs finite and passive through
``python -m experiments run``; DECAFF-A holds the tip at the wall where
traditional control penetrates; malformed keys get one-line errors (exit 2)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from experiments.__main__ import main as experiments_main
from experiments.multidof_loop import run_multidof
from simulation.mechanisms.scene import is_multidof, load_multidof, parse_multidof
from simulation.scene import SceneError

SCENES = Path(__file__).resolve().parents[2] / "scenes"
MULTIDOF = sorted(p.name for p in SCENES.glob("multidof_*.toml"))
FINGER_KEYS = {
    "scene", "controller", "effects", "peak_penetration_deg", "contact_error_deg",
    "oscillation_deg", "peak_force_n", "finite", "sim_seconds", "wall_seconds",
    "real_time_factor", "events", "segments", "sticks",
}  # fmt: skip
TIP_KEYS = {"contact_error_mm", "max_penetration_mm", "oscillation_mm"}


def test_every_mechanism_has_a_wall_and_a_box_and_there_is_a_hard_case() -> None:
    for mech in ("prismatic", "revolute", "3p", "rrr"):
        assert f"multidof_{mech}_wall.toml" in MULTIDOF
        assert f"multidof_{mech}_box.toml" in MULTIDOF
    assert "multidof_rrr_edge_of_reach.toml" in MULTIDOF
    assert all(is_multidof(SCENES / n) for n in MULTIDOF)
    assert not is_multidof(SCENES / "decaff_rigid_hold.toml")


@pytest.mark.parametrize("name", MULTIDOF)
def test_every_multidof_scene_runs_finite_with_no_energy_added(name: str, capsys) -> None:
    """Through the CLI, shortened to 1 s: finite, the integrator's energy
    under 1e-9 of the energy exchanged (exact joints ~1e-14, the RRR's DOP853
    ~1e-11), the finger keys and the tip keys present."""
    code = experiments_main(["run", str(SCENES / name), "--set", "scene.duration_s=1.0"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0
    assert FINGER_KEYS | TIP_KEYS <= set(report)
    assert report["finite"] and report["mechanism"] in name
    assert report["sim_seconds"] == pytest.approx(1.0)
    assert report["energy_exchanged_j"] > 0.0
    assert abs(report["energy_injected_fraction"]) < 1e-9
    assert report["max_penetration_mm"] >= 0.0
    assert math.isfinite(report["oscillation_mm"])


@pytest.mark.parametrize("mech", ["prismatic", "revolute", "rrr"])
def test_decaff_a_stops_at_the_wall_and_traditional_penetrates_3x_more(mech: str) -> None:
    decaff = run_multidof(load_multidof(SCENES / f"multidof_{mech}_wall.toml"))
    trad = run_multidof(
        load_multidof(SCENES / f"multidof_{mech}_wall.toml", ['scene.controller="traditional"'])
    )
    assert decaff["max_penetration_mm"] < 1.0
    assert abs(decaff["contact_error_mm"]) < 1.0
    assert trad["max_penetration_mm"] > 3 * decaff["max_penetration_mm"]


def _raw() -> dict:
    return {
        "scene": {
            "name": "t", "duration_s": 0.1, "mechanism": "rrr", "controller": "decaff-a",
            "exchange_rate_hz": 29.0,
        },
        "start": {"q_deg": [40.0, -20.0, 0.0]},
        "operator": {"goal_mm": [30.0, 0.0, 0.0], "approach_s": 0.6},
        "shape": [{"kind": "plane", "point_mm": [20.0, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0]}],
    }  # fmt: skip


def _patched(path: str, value) -> dict:
    raw = _raw()
    node = raw
    parts = path.split(".")
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node.setdefault(p, {})
    if value is KeyError:
        del node[parts[-1]]
    else:
        node[parts[-1]] = value
    return raw


@pytest.mark.parametrize(
    "path, value, fragments",
    [
        ("scene.mechanism", "delta", ["scene.mechanism", "'delta'", "'prismatic'"]),
        ("scene.controller", "pid", ["scene.controller", "'pid'", "'decaff-a'"]),
        ("scene.exchange_rate_hz", 0.0, ["scene.exchange_rate_hz", "positive"]),
        ("scene.exchange_rate_hz", KeyError, ["scene.exchange_rate_hz", "missing"]),
        ("scene.brake", "yes", ["scene.brake", "true or false"]),
        ("scene.speed", 1.0, ["scene.speed", "unknown key"]),
        ("start.q_deg", [40.0, -20.0], ["start.q_deg", "3 numbers"]),
        ("start.q_deg", [40.0, "x", 0.0], ["start.q_deg[1]", "'x'"]),
        ("start.q_mm", [0.0, 0.0, 0.0], ["start.q_mm", "unknown key"]),
        ("operator.goal_mm", [1.0, 2.0, 1e9], ["operator.goal_mm[2]", "out of range"]),
        ("operator.approach_s", KeyError, ["operator.approach_s", "missing"]),
        ("control.alpha_star_mm", 5.0, ["control.alpha_star_mm", "rrr joint takes deg"]),
        ("control.alpha_star_deg", 60.0, ["control.alpha_star_deg", "alpha_max_deg"]),
        ("control.zone_kind", "blob", ["control.zone_kind", "'cube'"]),
        ("shape.0.kind", "cone", ["shape[0].kind", "'plane'"]),
        ("shape.0.normal", [0.0, 0.0, 0.0], ["shape[0].normal", "non-zero"]),
        ("shape.0.radius", 1.0, ["shape[0].radius", "unknown key"]),
        ("shape.0.point_mm", [-10.0, 0.0, 0.0], ["start tip is inside a shape"]),
        ("shape", [], ["[[shape]]", "at least one"]),
        ("wall", {}, ["wall", "unknown table"]),
    ],
)
def test_malformed_keys_are_named(path: str, value, fragments: list[str]) -> None:
    with pytest.raises(SceneError) as err:
        parse_multidof(_patched(path, value), "my.toml")
    msg = str(err.value)
    assert msg.startswith("my.toml: ") and "\n" not in msg
    for f in fragments:
        assert f in msg, (f, msg)


def test_bad_scene_exits_2_with_one_line(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "multidof_bad.toml"
    bad.write_text((SCENES / "multidof_rrr_wall.toml").read_text().replace('"rrr"', '"rrrr"'))
    assert experiments_main(["run", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "scene.mechanism" in err and "\n" not in err
    assert experiments_main(["run", str(SCENES / "multidof_rrr_wall.toml"),
                             "--set", "scene.exchange_rate_hz=inf"]) == 2  # fmt: skip
    assert "scene.exchange_rate_hz" in capsys.readouterr().err


def test_the_docs_scene_example_is_a_valid_scene() -> None:
    import re
    import tomllib

    doc = (Path(__file__).resolve().parents[2] / "docs" / "multidof.md").read_text()
    (block,) = re.findall(r"```toml\n(.*?)```", doc, flags=re.S)
    scene = parse_multidof(tomllib.loads(block), "docs/multidof.md")
    assert scene.mechanism == "rrr" and scene.loop.zone_m == pytest.approx(0.01)
