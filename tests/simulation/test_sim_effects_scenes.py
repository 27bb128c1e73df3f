"""Effects registry rules, scene validation, the device, the operator, the CLI."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import pytest

from experiments.__main__ import main as experiments_main
from shared.device import ActuatorCommand, DriveMode, SensorReading
from simulation import (
    EFFECTS,
    EffectError,
    SceneError,
    SimulatedDevice,
    apply_overrides,
    build_effects,
    load_scene,
    parse_scene,
    random_subject,
)
from simulation.operator import SCRIPTS, EdgeSweep, FastGrasp, make_script
from simulation.world_state import DrumMode


def finger_scene_files(folder: Path) -> list[Path]:
    """The finger scenes (``multidof_*.toml`` are the multi-DOF mechanisms'
    scenes, another format: tests/experiments/test_multidof_scenes.py; ``robot_*.toml``
    the slave robot's, robot_pc.scene)."""
    other = ("multidof_", "robot_")
    return sorted(p for p in folder.glob("*.toml") if not p.name.startswith(other))


WALL_SCENE = {
    "scene": {"name": "t", "duration_s": 0.6, "seed": 5},
    "world": {"drum": "none", "coupled": True},
    "wall": {"surface_deg": 45.0, "stiffness_n_per_m": 7142.0, "damping_n_s_per_m": 40.0},
    "operator": {"script": "fast_grasp", "target_deg": 70.0, "peak_speed_deg_s": 600.0},
}
SERVO_SCENE = {
    "scene": {"name": "s", "duration_s": 0.6, "seed": 5},
    "world": {"drum": "servo", "initial_drum_deg": 80.0},
    "operator": {"script": "tapping", "rest_deg": 30.0, "press_deg": 70.0, "rate_hz": 3.0},
}
NEUTRAL = {
    "actuator_lag": {"tau_s": 0.0},
    "slew_limit": {"max_deg_per_s": math.inf},
    "pwm_ripple": {"relay_delay_s": 0.0},
    "adc_quantization": {"bits": 0},
    "sensor_noise": {"std_v": 0.0},
    "cable_friction": {"coefficient": 0.0},
    "wire_time": {"baud": math.inf},
    "transport_delay": {"delay_s": 0.0},
    "protocol_quantization": {"step_deg": 0.0},
    "operator_reaction": {"gain_deg_per_n": 0.0},
    "energy_observer": {"enabled": False},
}


def _run(raw: dict, cycles: int = 600) -> list[tuple]:
    """Drive a scene's device with a small follower controller; record everything."""
    scene = parse_scene(raw)
    dev = scene.build_device()
    out = []
    for k in range(1, cycles + 1):
        r = dev.read(k / 1000)
        finger_deg = dev.finger_pot.angle_deg(r.finger_pot_v)
        if k % 200 < 100:
            target = dev.drum_pot.volts(min(finger_deg + 10.0, 180.0))
            dev.write(ActuatorCommand(DriveMode.POSITION, target, True))
        else:
            dev.write(ActuatorCommand(DriveMode.FORCE, r.drum_pot_v, k % 3 == 0))
        out.append((r.finger_pot_v, r.drum_pot_v, dev.world.s))
    return out


def test_every_effect_has_a_neutral_setting_covered_here() -> None:
    assert set(NEUTRAL) == set(EFFECTS)


@pytest.mark.parametrize("name", sorted(NEUTRAL))
@pytest.mark.parametrize("base", [WALL_SCENE, SERVO_SCENE], ids=["wall", "servo"])
def test_neutral_effect_is_bit_identical_to_absent(name: str, base: dict) -> None:
    with_neutral = {**base, "effects": {name: NEUTRAL[name]}}
    assert _run(with_neutral, 300) == _run(base, 300)


def test_each_effect_has_its_own_random_stream() -> None:
    # the noise on the pots depends only on (seed, effect name), not on other effects
    # (a servo drum: pwm_ripple acts only on one, and a scene refuses an inert effect)
    base = SERVO_SCENE

    def noise(effects: dict) -> list[float]:
        dev = parse_scene({**base, "effects": effects}).build_device()
        vals = []
        for k in range(1, 200):
            r = dev.read(k / 1000)
            vals.append(r.finger_pot_v - dev.finger_pot.volts(dev.world.finger_deg))
        return vals

    alone = noise({"sensor_noise": {"std_v": 0.01}})
    with_others = noise(
        {
            "sensor_noise": {"std_v": 0.01},
            "operator_reaction": {"gain_deg_per_n": 2.0},
            "energy_observer": {},
            "pwm_ripple": {},
        }
    )
    assert alone == pytest.approx(with_others, abs=1e-12)
    assert max(abs(v) for v in alone) > 0.005


def test_unknown_effect_is_a_clear_error_listing_the_known_ones() -> None:
    with pytest.raises(EffectError) as exc:
        build_effects({"sensor_nosie": {}}, 0, 0.08)
    msg = str(exc.value)
    assert "sensor_nosie" in msg
    for name in EFFECTS:
        assert name in msg
    with pytest.raises(SceneError, match="known effects"):
        parse_scene({**WALL_SCENE, "effects": {"warp_drive": {}}})


def test_unknown_effect_parameter_is_named() -> None:
    with pytest.raises(EffectError, match="std_volts.*known: std_v"):
        build_effects({"sensor_noise": {"std_volts": 1.0}}, 0, 0.08)


def test_effects_only_add_what_they_need() -> None:
    none = build_effects({}, 0, 0.08)
    assert none.names == [] and none.sensor_hooks == [] and not none.track_energy
    two = build_effects({"adc_quantization": {}, "sensor_noise": {}}, 0, 0.08)
    assert two.names == ["adc_quantization", "sensor_noise"] and len(two.sensor_hooks) == 2


def test_adc_quantization_gives_12_bit_codes() -> None:
    dev = parse_scene({**WALL_SCENE, "effects": {"adc_quantization": {}}}).build_device()
    lsb = 5.0 / 4096
    for k in range(1, 50):
        r = dev.read(k / 1000)
        code = r.finger_pot_v / lsb - 0.5
        assert code == pytest.approx(round(code), abs=1e-9)


# ----------------------------------------------------------------- scenes


def test_shipped_scenes_load(scenes_dir: Path) -> None:
    files = finger_scene_files(scenes_dir)
    names = {f.stem for f in files}
    assert sum(n.startswith("factorial_") for n in names) == 8
    for f in files:
        scene = load_scene(f)
        assert scene.duration_s > 0


@pytest.mark.parametrize(
    "patch, fragments",
    [
        ({"wall": {"stiffness_n_per_m": "stiff"}}, ["wall.stiffness_n_per_m", "'stiff'", "number"]),
        ({"wall": {"sample_rate_hz": 0.0}}, ["wall.sample_rate_hz", "0.0", "positive"]),
        ({"world": {"drum": "rubber"}}, ["world.drum", "'rubber'", "'servo'"]),
        ({"world": {"drumm": "servo"}}, ["world.drumm", "unknown key"]),
        ({"operator": {"script": "juggle"}}, ["operator.script", "'juggle'", "fast_grasp"]),
        ({"operator": {"script": "tapping", "taps": -1}}, ["operator.taps", "-1", "1..100000"]),
        ({"wall": {"surface_deg": 400.0}}, ["wall.surface_deg", "400.0", "-10..190 deg"]),
        ({"scene": {"seed": 1.5}}, ["scene.seed", "1.5", "whole number"]),
        ({"walls": {}}, ["walls", "unknown table"]),
        ({"effects": {"sensor_noise": {"std_v": -1.0}}}, ["sensor_noise.std_v", "-1.0", "0..5 V"]),
    ],
)
def test_scene_errors_name_key_value_and_expectation(patch: dict, fragments: list[str]) -> None:
    raw = json.loads(json.dumps(WALL_SCENE))
    for table, values in patch.items():
        if "script" in values:
            raw[table] = dict(values)
        else:
            raw.setdefault(table, {}).update(values)
    with pytest.raises(SceneError) as exc:
        parse_scene(raw, "my.toml")
    msg = str(exc.value)
    assert msg.startswith("my.toml: ")
    for frag in fragments:
        assert frag in msg, (frag, msg)


def test_overrides_use_dotted_keys_and_toml_values() -> None:
    raw = apply_overrides(
        WALL_SCENE,
        ["wall.stiffness_n_per_m=71.42", "scene.name=swept", "effects.wire_time.baud=9600"],
    )
    assert raw["wall"]["stiffness_n_per_m"] == 71.42
    assert raw["scene"]["name"] == "swept"
    assert raw["effects"] == {"wire_time": {"baud": 9600}}
    assert WALL_SCENE["wall"]["stiffness_n_per_m"] == 7142.0  # the original is untouched
    with pytest.raises(SceneError, match="KEY=VALUE"):
        apply_overrides(WALL_SCENE, ["nonsense"])


# ----------------------------------------------------------------- device


def test_device_reads_volts_and_advances_time() -> None:
    dev = parse_scene(SERVO_SCENE).build_device()
    assert isinstance(dev, SimulatedDevice)
    r0 = dev.read(0.1)
    assert isinstance(r0, SensorReading) and r0.t_s == pytest.approx(0.1)
    assert 0.0 <= r0.finger_pot_v <= 5.0 and 0.0 <= r0.drum_pot_v <= 5.0
    assert r0.foot_switch_pressed and not r0.kill
    r_back = dev.read(0.05)  # time never runs backwards
    assert r_back.t_s == pytest.approx(0.1)
    # the pots are not ideal: calibration has something to do
    assert dev.finger_pot.volts(0.0) > 0.2 and dev.finger_pot.volts(180.0) < 4.8


def test_position_command_moves_the_drum_to_the_pot_target() -> None:
    dev = parse_scene(SERVO_SCENE).build_device()
    target_v = dev.drum_pot.volts(120.0)
    for k in range(1, 801):
        dev.read(k / 1000)
        dev.write(ActuatorCommand(DriveMode.POSITION, target_v, True))
    assert dev.true_state().drum_deg == pytest.approx(120.0, abs=0.05)
    dev.close()
    assert dev.world.drum_mode is DrumMode.OFF


def test_energy_observer_through_the_device() -> None:
    raw = {**SERVO_SCENE, "effects": {"energy_observer": {}}}
    dev = parse_scene(raw).build_device()
    for k in range(1, 500):
        dev.read(k / 1000)
        dev.write(ActuatorCommand(DriveMode.FORCE, 2.0, k % 2 == 0))
    obs = dev.energy_observer()
    assert abs(obs["injected_j"]) < 1e-9
    assert obs["dissipated_j"] > 0


def test_foot_switch_and_kill_are_scriptable() -> None:
    raw = {
        **SERVO_SCENE,
        "foot_switch": {"released": [[0.2, 0.3]]},
        "kill": {"active": [[0.4, 0.5]]},
    }
    dev = parse_scene(raw).build_device()
    assert dev.read(0.1).foot_switch_pressed
    assert not dev.read(0.25).foot_switch_pressed
    assert dev.read(0.35).foot_switch_pressed and not dev.read(0.35).kill
    assert dev.read(0.45).kill
    assert not dev.read(0.55).kill
    with pytest.raises(SceneError, match="kill.active"):
        parse_scene({**SERVO_SCENE, "kill": {"active": [[0.1]]}})


# --------------------------------------------------------------- operator


def test_fast_grasp_reaches_974_deg_per_s() -> None:
    g = FastGrasp(20.0, 90.0, 974.0)
    peak = max(g.intent_deg(g.start_s + i * g.move_s / 2000)[1] for i in range(2001))
    assert peak == pytest.approx(974.0, rel=1e-4)


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_scripts_are_finite_and_deterministic(name: str) -> None:
    a, b = make_script(name), make_script(name)
    for i in range(400):
        t = i * 0.01
        pa, pb = a.intent_deg(t), b.intent_deg(t)
        assert pa == pb and all(math.isfinite(v) for v in pa)


def test_edge_sweep_ends_holding_at_the_edge() -> None:
    e = EdgeSweep(surface_deg=55.0, press_deg=2.0)
    assert e.intent_deg(e.duration_s) == (57.0, 0.0)


def test_random_subjects_are_deterministic_from_the_seed() -> None:
    assert random_subject(4) == random_subject(4)
    assert random_subject(4) != random_subject(5)
    s = random_subject(4)
    assert 100 / 1.5 <= s.hand_stiffness_n_per_m <= 150 and 0 <= s.reaction_s <= 0.15


def test_unknown_script_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="edge_sweep"):
        make_script("moonwalk")


# -------------------------------------------------------------------- CLI


def test_experiments_run_writes_the_report(tmp_path: Path, scenes_dir: Path, capsys) -> None:
    out = tmp_path / "r.json"
    scene = scenes_dir / "hard_wall_1khz_active.toml"
    rc = experiments_main(
        [
            "run",
            str(scene),
            "--set",
            "scene.duration_s=0.5",
            "--set",
            "effects.energy_observer.enabled=true",
            "--json",
            str(out),
        ]
    )
    assert rc == 0
    report = json.loads(out.read_text())
    for key in (
        "peak_penetration_deg",
        "contact_error_deg",
        "oscillation_deg",
        "peak_force_n",
        "energy_injected_j",
        "finite",
        "sim_seconds",
        "wall_seconds",
    ):
        assert key in report
    assert report["finite"] is True and report["sim_seconds"] == pytest.approx(0.5)
    assert abs(report["energy_injected_j"]) < 1e-9
    assert json.loads(capsys.readouterr().out) == report


def test_experiments_run_reports_scene_errors(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[wall]\nstiffness_n_per_m = "x"\n')
    assert experiments_main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "wall.stiffness_n_per_m" in err and "'x'" in err


def test_decaff_stop_versus_traditional_wall(scenes_dir: Path) -> None:
    from experiments.run_scene import run_scene

    decaff = run_scene(load_scene(scenes_dir / "decaff_rigid_hold.toml", ["scene.duration_s=1.5"]))
    trad = run_scene(
        load_scene(scenes_dir / "factorial_Khi_Bhi_S29.toml", ["scene.duration_s=1.5"])
    )
    assert abs(decaff["contact_error_deg"]) < 1e-6  # a real stop at the surface
    assert trad["peak_penetration_deg"] > 10 * decaff["peak_penetration_deg"]
    assert decaff["finite"] and trad["finite"]


def test_shipped_scene_tables_are_plain_toml(scenes_dir: Path) -> None:
    for f in scenes_dir.glob("*.toml"):
        tomllib.loads(f.read_text())


@pytest.mark.parametrize(
    "scene_file",
    [p.name for p in finger_scene_files(Path(__file__).resolve().parents[2] / "scenes")],
)
def test_every_shipped_scene_runs_finite_and_passive(scene_file: str, scenes_dir: Path) -> None:
    from experiments.run_scene import run_scene

    report = run_scene(
        load_scene(
            scenes_dir / scene_file,
            ["scene.duration_s=0.4", "effects.energy_observer.enabled=true"],
        )
    )
    assert report["finite"]
    assert abs(report["energy_injected_j"]) < 1e-9
    assert abs(report["energy_injected_fraction"]) < 1e-9  # stiff scenes ~1e-10
    assert report["sim_seconds"] == pytest.approx(0.4, abs=0.1)


def test_protocol_quantization_rounds_halves_up_as_the_wire_does():
    """The effect models the byte's whole degrees with the protocol's rule (halves up).

    Python's round() would send 0.5 -> 0, 2.5 -> 2 and 60.5 -> 60 (halves to even);
    the angles are ones whose deg -> m -> deg round trip is exact (checked first).
    """
    import protocol
    from simulation.params import deg_to_m, m_to_deg

    r = 0.08  # restated on purpose: any radius works, this is the device's
    (hook,) = build_effects({"protocol_quantization": {"step_deg": 1.0}}, 0, r).wall_measure_hooks
    for deg, wire in ((0.5, 1), (2.5, 3), (44.5, 45), (60.5, 61), (60.4, 60)):
        assert m_to_deg(deg_to_m(deg, r), r) == deg
        assert protocol.round_half_up(deg) == wire
        assert m_to_deg(hook(deg_to_m(deg, r)), r) == pytest.approx(wire, abs=1e-9)
