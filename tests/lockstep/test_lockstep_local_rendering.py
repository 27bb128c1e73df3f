"""Issue 24: the local impedance rendering in lockstep, and its stability guard.

Soft surfaces the source's law (the display's force code, 29 Hz) renders as a
0 <-> 100 % limit cycle rest still under DECAFF-A with the local rendering
(the device's own F = K x + B x' at 1 kHz), near the series-spring rest; a
surface above what the local loop holds is the drum's stop, said once.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.contact_semantics import contact_loop_spectral_radius
from lockstep import run_simulated
from shared.render_guard import guard, rest_equilibrium_deg, spectral_radius
from vr_pc.contact_model import ContactModel, ContactParams, Surface

SURFACE_DEG = 60.0
PRESS_DEG = 10.0
SECONDS = 2.5


def hold_run(controller: str, k: float, b: float):
    op = {"surface_deg": SURFACE_DEG, "depth_deg": PRESS_DEG, "hold_s": SECONDS}
    res = run_simulated(
        controller, Surface(SURFACE_DEG, k, b), "press_and_hold",
        seconds=SECONDS, exchange_hz=29.0, operator_params=op,
    )  # fmt: skip
    t = np.asarray(res.t_s)
    last = t >= t[-1] - 1.0
    return res, np.asarray(res.probes["true_deg"])[last], np.asarray(res.beta_deg)[last]


def test_the_guard_model_is_the_experiments_oracle_at_the_exchange() -> None:
    # the same plant and law as contact_semantics' oracle (built apart from the simulator)
    for k, b, hz in ((71.42, 6.5, 29.0), (300.0, 0.0, 11.0), (1000.0, 2.0, 100.0)):
        period = round(1000.0 / hz) / 1000.0
        ours = spectral_radius(k, b, period)
        assert ours == pytest.approx(contact_loop_spectral_radius(k, b, hz), rel=1e-9, abs=1e-12)
    # the figure: rho 1.108 at K = 71.42, B = 6.5, 29 Hz
    assert spectral_radius(71.42, 6.5, 0.034) == pytest.approx(1.108, abs=5e-4)


def test_local_rest_is_the_series_spring_rest_in_the_device_frame() -> None:
    # in the calibrated frame (the one the latch and the local law use) the finger rests
    # within 10 % (or 0.2 deg) of the model's series-spring rest, press and K as run
    k = 300.0
    _, _, cal_deg = hold_run("decaff-a-local", k, 0.0)
    rest = float(np.median(cal_deg)) - SURFACE_DEG
    # the scripted calibration reads the true 60 deg about 1.1 deg high (issue 24): the
    # operator's press, true 70 deg, is that much deeper in the calibrated frame
    from lockstep.builder import default_calibration
    from simulation.sensors import FINGER_POT

    bias = default_calibration().finger.beta_deg(FINGER_POT.volts(SURFACE_DEG)) - SURFACE_DEG
    want = rest_equilibrium_deg(k, PRESS_DEG + bias)
    assert abs(rest - want) <= max(0.1 * want, 0.2)


def test_a_surface_above_the_local_loop_is_the_drums_stop_said_once() -> None:
    r = guard(7000.0, 5.0, 1e-3, velocity_window=10)
    assert r.rendered_as == "stop" and r.requested_rho >= 1.0 and "stop" in r.reason
    r = guard(1000.0, 50.0, 1e-3, velocity_window=10)
    assert r.rendered_as == "local" and r.b_n_s_per_m < 50.0 and r.rho < 1.0
    assert spectral_radius(1000.0, r.b_n_s_per_m, 1e-3, 10) < 1.0
    # the display's guard chooses the surface it announces (on the grid, rounded toward the
    # stable side) and says why; haptic_pc's guard then finds it stable as announced
    display = ContactModel(Surface(SURFACE_DEG, 1000.0, 50.0), ContactParams(coding="local"))
    said = display.rendering
    assert "largest stable B" in said.reason and said.b_n_s_per_m <= r.b_n_s_per_m
    res, true_deg, _ = hold_run("decaff-a-local", 1000.0, 50.0)
    notes = [e for _, e in res.events if e.startswith("rendering:")]
    assert len(notes) == 1 and "as asked" in notes[0], notes
    assert f"B {said.b_n_s_per_m:g} N·s/m" in notes[0], notes
    assert np.ptp(true_deg) <= 1.0


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0])
def test_the_guard_refuses_bad_surfaces_by_name(bad: float) -> None:
    with pytest.raises(ValueError, match="K"):
        guard(bad, 0.0, 1e-3)
    with pytest.raises(ValueError, match="B"):
        guard(300.0, bad, 1e-3)
    with pytest.raises(ValueError, match="period"):
        spectral_radius(300.0, 0.0, bad if bad != -1.0 else 0.0)


def test_the_display_announces_the_rendered_surface_after_the_class() -> None:
    m = ContactModel(Surface(SURFACE_DEG, 300.0, 0.0), ContactParams(coding="local"))
    st = m.update(20, 0.0)
    assert st.announcement is not None and len(st.impedance) == 8
    assert m.update(21, 0.03).impedance == b""  # again only with the class (1 s)
    m.surface = Surface(SURFACE_DEG, 20000.0, 5.0)
    st = m.update(22, 0.06)
    assert m.rendering.rendered_as == "stop" and st.rigid and len(st.impedance) == 8
    # the source's codings are untouched: no impedance bytes
    plain = ContactModel(Surface(SURFACE_DEG, 300.0, 0.0))
    assert plain.update(20, 0.0).impedance == b"" and plain.rendering is None


def test_the_local_law_never_hands_a_non_finite_duty_on() -> None:
    from haptic_pc.controllers import DecaffLocal, ExchangeContext, FingerState
    from protocol import Force, PreContact

    c = DecaffLocal()
    c.on_surface_class(False)
    c.on_impedance(300.0, 5.0)
    c.on_command(PreContact(10), ExchangeContext(50.0, 50.0, 0.0, 0.034, (50.0,)))
    c.on_command(Force(5), ExchangeContext(61.0, 61.0, 0.0, 0.034, (60.0, 61.0)))
    for rate in (float("nan"), float("inf"), -float("inf"), 1e300):
        out = c.output(FingerState(1.0, 62.0, rate, 62.0))
        assert math.isfinite(out.duty) and 0.0 <= out.duty <= 1.0, (rate, out)
    out = c.output(FingerState(1.0, 62.0, 0.0, 62.0))  # 2 deg in: K x of 300 N/m
    assert out.duty == pytest.approx(300.0 * 0.08 * math.radians(2.0) / 10.0, rel=1e-9)
