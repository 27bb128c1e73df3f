"""haptic_pc test fixtures (the suite-wide ones live in tests/conftest.py).

:class:`ScriptedDevice` (fixture ``scripted_device``, the class) plays a
finger-angle trajectory ``beta_of_t(t)`` and a drum that reaches its target
instantly in position mode. With ``blocking`` the finger cannot pass a
position-controlled drum (a kinematic wall): enough to test the core's
plumbing, safety and the control laws' geometry without the simulated world.
"""

from __future__ import annotations

# (BLAS threads are pinned once, by tests/conftest.py, before numpy loads.)
import math
from collections.abc import Callable

import pytest

from haptic_pc.calibration import Calibration
from shared.device import ActuatorCommand, Device, DriveMode, SensorReading

V_MAX = 5.0


def volts(beta_deg: float) -> float:
    """Nominal pot: 0..180 deg over 0..5 V."""
    return V_MAX * beta_deg / 180.0


class ScriptedDevice(Device):
    name = "scripted"

    def __init__(
        self,
        beta_of_t: Callable[[float], float],
        *,
        blocking: bool = True,
        foot: Callable[[float], bool] | None = None,
        kill: Callable[[float], bool] | None = None,
        drum_deg: float = 180.0,
    ) -> None:
        self.beta_of_t = beta_of_t
        self.blocking = blocking
        self.foot = foot
        self.kill = kill
        self.drum_deg = drum_deg
        self.commands: list[ActuatorCommand] = []
        self.beta_deg = beta_of_t(0.0)

    def read(self, t_s: float) -> SensorReading:
        intent = self.beta_of_t(t_s)
        last = self.commands[-1] if self.commands else None
        engaged = last is not None and last.mode is DriveMode.POSITION
        beta = min(intent, self.drum_deg) if (self.blocking and engaged) else intent
        self.beta_deg = beta
        return SensorReading(
            t_s,
            volts(beta) if math.isfinite(beta) else beta,
            volts(self.drum_deg),
            True if self.foot is None else self.foot(t_s),
            False if self.kill is None else self.kill(t_s),
        )

    def write(self, cmd: ActuatorCommand) -> None:
        self.commands.append(cmd)
        if cmd.mode is DriveMode.POSITION:
            self.drum_deg = 180.0 * cmd.servo_target_v / V_MAX


@pytest.fixture
def scripted_device() -> type[ScriptedDevice]:
    """The :class:`ScriptedDevice` class (pots: 0..5 V for 0..180 deg)."""
    return ScriptedDevice


@pytest.fixture
def nominal_cal() -> Calibration:
    """Both pots linear, 0..5 V for 0..180 deg."""
    return Calibration.nominal(0.0, V_MAX)


@pytest.fixture(scope="session")
def sim_calibration() -> Calibration:
    """The scripted calibration recorded once against the simulated operator (about 1 s)."""
    from haptic_pc.simulated import simulated_calibration

    return simulated_calibration()


def answer_as_vr_pc(link, model, stop) -> None:
    """vr_pc's job in miniature, on a thread: answer every byte at once (through vr_pc's
    own connection, :class:`vr_pc.display_peer.DisplayPeer`) until ``stop`` is set."""
    from shared.link import LinkLost
    from vr_pc.display_peer import DisplayPeer

    display = DisplayPeer(model)
    t = 0.0
    while not stop.is_set():
        try:
            data = link.receive(0.01)
        except LinkLost:
            return
        for b in data:
            t += 1e-3
            for reply in display(b, t):
                link.send(reply)


@pytest.fixture
def vr_responder() -> Callable:
    """:func:`answer_as_vr_pc`: ``vr_responder(link, model, stop)`` on a thread."""
    return answer_as_vr_pc
