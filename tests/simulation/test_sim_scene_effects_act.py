"""A scene's effects must act on something in it; the peak is tracked only when asked."""

from __future__ import annotations

import math

import pytest

from simulation import world as world_module
from simulation.scene import SceneError, parse_scene

BASE = {
    "scene": {"name": "t", "duration_s": 0.05},
    "operator": {"script": "fast_grasp", "target_deg": 70.0},
}


def scene(world: dict, effects: dict | None = None, wall: bool = False, **sc) -> dict:
    raw = {**BASE, "world": world, "scene": {**BASE["scene"], **sc}}
    if effects is not None:
        raw["effects"] = effects
    if wall:
        raw["wall"] = {"surface_deg": 45.0}
    return raw


@pytest.mark.parametrize("name", ["actuator_lag", "slew_limit", "pwm_ripple", "cable_friction"])
@pytest.mark.parametrize("drum", ["none", "fixed"])
def test_a_drum_effect_without_a_servo_drum_is_refused_in_one_line(name, drum) -> None:
    with pytest.raises(SceneError) as exc:
        parse_scene(scene({"drum": drum}, {name: True}), "my.toml")
    msg = str(exc.value)
    assert msg.startswith(f"my.toml: effects.{name}: acts on the servo drum") and "\n" not in msg


@pytest.mark.parametrize("name", ["wire_time", "transport_delay", "protocol_quantization"])
def test_a_wall_effect_without_a_wall_is_refused(name) -> None:
    with pytest.raises(SceneError, match=f"effects.{name}: acts on the sampled wall"):
        parse_scene(scene({"drum": "servo"}, {name: True}))


def test_effects_that_act_are_accepted_and_neutral_ones_are_not_refused() -> None:
    parse_scene(scene({"drum": "servo"}, {"cable_friction": True, "slew_limit": True}))
    parse_scene(scene({"drum": "none", "coupled": True}, {"transport_delay": True}, wall=True))
    parse_scene(scene({"drum": "none"}, {"cable_friction": {"coefficient": 0.0}}))
    parse_scene(scene({"drum": "none"}, {"sensor_noise": True, "energy_observer": True}))


@pytest.mark.parametrize("bad", ["yes", 1, 0.0, math.nan])
def test_scene_peak_must_be_a_bool(bad) -> None:
    with pytest.raises(SceneError, match="scene.peak"):
        parse_scene(scene({"drum": "fixed"}, peak=bad))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1e-3, 0.0, 1e9])
def test_toggling_period_out_of_range_is_refused(bad) -> None:
    raw = scene({"drum": "fixed"})
    raw["operator"] = {"script": "toggling", "period_s": bad}
    with pytest.raises(SceneError, match="operator.period_s"):
        parse_scene(raw)


def test_peak_tracking_off_never_locates_a_peak(monkeypatch) -> None:
    calls = []
    real = world_module.piece_maximum

    def counted(*args, **kw):
        calls.append(1)
        return real(*args, **kw)

    monkeypatch.setattr(world_module, "piece_maximum", counted)
    for peak, expect_calls in ((True, True), (False, False)):
        calls.clear()
        sc = parse_scene(scene({"drum": "fixed", "fixed_drum_deg": 179.0}, peak=peak))
        world = sc.build_world(track_peak=sc.wants_peak)
        world.advance_to(0.3)
        assert world.track_peak is peak
        assert bool(calls) is expect_calls
