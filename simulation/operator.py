"""Operator scripts: the intended finger trajectory, deterministic from a seed.

Rules of this module: a script is a pure function of time returning the
intended bend angle and rate (deg, deg/s); the world samples it on its
operator grid and the hand's impedance (k_h, b_h) turns it into force on the
bone. Nothing here knows about the drum or the controller — except through
the "operator reaction" effect, which lives in :mod:`simulation.effects`.

Scripts (the names scenes use):

* ``slow_approach`` — constant speed toward a target beyond the surface;
* ``fast_grasp`` — a minimum-jerk flexion with a given peak speed (up to
  974 deg/s = 17 rad/s, the fastest finger motion reported, Hasser 1995);
* ``tapping`` — raised-cosine taps between a rest angle and a press angle;
* ``press_and_hold`` — approach, then hold an intent ``depth_deg`` past the
  surface (a steady force ``k_h * depth`` at the fingertip);
* ``edge_sweep`` — the source's edge-finding: approach, then back-and-forth
  sweeps across the surface of shrinking amplitude, then hold at the edge.

A :class:`Subject` (hand stiffness, damping, speed scale, reaction delay) is
drawn from a seed by :func:`random_subject`; it scales a script's speed and
delays its start.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from shared.ranges import Range

__all__ = [
    "PARAM_RANGES",
    "SCRIPTS",
    "EdgeSweep",
    "FastGrasp",
    "OperatorScript",
    "PressAndHold",
    "SlowApproach",
    "Subject",
    "Tapping",
    "check_params",
    "make_script",
    "random_subject",
]


@dataclass(frozen=True, slots=True)
class Subject:
    """One operator. Defaults: the nominal hand (see :mod:`simulation.params`)."""

    hand_stiffness_n_per_m: float = 100.0
    hand_damping_n_s_per_m: float = 2.0
    speed_scale: float = 1.0
    reaction_s: float = 0.0


def random_subject(seed: int) -> Subject:
    """A subject drawn from a spread of hands: k_h and b_h ×/÷ 1.5 (log-uniform),
    speed ×/÷ 2 (log-uniform), reaction delay 0–150 ms (uniform)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5B1EC7]))
    return Subject(
        hand_stiffness_n_per_m=float(100.0 * 1.5 ** rng.uniform(-1, 1)),
        hand_damping_n_s_per_m=float(2.0 * 1.5 ** rng.uniform(-1, 1)),
        speed_scale=float(2.0 ** rng.uniform(-1, 1)),
        reaction_s=float(rng.uniform(0.0, 0.15)),
    )


class OperatorScript:
    """Base: ``intent_deg(t) -> (angle_deg, rate_deg_s)`` and an optional foot switch."""

    #: the script's natural length (s); scenes may run longer (it then holds).
    duration_s: float = 1.0

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        raise NotImplementedError

    def foot_switch(self, t_s: float) -> bool:
        return True

    #: The subject whose hand this script's intent drives (None: the nominal hand).
    #: The intent alone cannot carry a hand's stiffness and damping: whoever builds
    #: the world applies it (``haptic_pc.simulated.open_simulated``, ``simulation.scene``).
    subject: Subject | None = None

    def with_subject(self, subject: Subject) -> OperatorScript:
        """This script at the subject's speed and reaction delay, carrying the subject (its
        hand stiffness and damping go to the world that runs it: :attr:`subject`)."""
        out = _Scaled(self, subject.speed_scale, subject.reaction_s)
        out.subject = subject
        return out

    def intent_m(self, radius_m: float):
        """The intent in fingertip metres, for :class:`simulation.world.World`."""
        k = radius_m * math.pi / 180.0

        def intent(t_s: float) -> tuple[float, float]:
            a, r = self.intent_deg(t_s)
            return a * k, r * k

        return intent


class _Scaled(OperatorScript):
    def __init__(self, base: OperatorScript, speed: float, delay_s: float) -> None:
        if speed <= 0:
            raise ValueError("speed_scale must be > 0")
        self.base, self.speed, self.delay_s = base, speed, delay_s
        self.duration_s = base.duration_s / speed + delay_s

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        tau = max(0.0, t_s - self.delay_s) * self.speed
        a, r = self.base.intent_deg(tau)
        return a, r * self.speed if t_s >= self.delay_s else 0.0

    def foot_switch(self, t_s: float) -> bool:
        return self.base.foot_switch(max(0.0, t_s - self.delay_s) * self.speed)


def _min_jerk(t: float, t0: float, dur: float, a0: float, a1: float) -> tuple[float, float]:
    if t <= t0:
        return a0, 0.0
    if t >= t0 + dur:
        return a1, 0.0
    s = (t - t0) / dur
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / dur
    return a0 + (a1 - a0) * pos, (a1 - a0) * vel


@dataclass
class SlowApproach(OperatorScript):
    start_deg: float = 20.0
    target_deg: float = 80.0
    speed_deg_s: float = 30.0

    def __post_init__(self) -> None:
        if self.speed_deg_s <= 0:
            raise ValueError("speed_deg_s must be > 0")
        self.duration_s = abs(self.target_deg - self.start_deg) / self.speed_deg_s

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        sign = 1.0 if self.target_deg >= self.start_deg else -1.0
        if t_s >= self.duration_s:
            return self.target_deg, 0.0
        return self.start_deg + sign * self.speed_deg_s * t_s, sign * self.speed_deg_s


@dataclass
class FastGrasp(OperatorScript):
    """Minimum-jerk flexion; peak speed = 1.875 * distance / duration."""

    start_deg: float = 20.0
    target_deg: float = 90.0
    peak_speed_deg_s: float = 974.0
    start_s: float = 0.05

    def __post_init__(self) -> None:
        if self.peak_speed_deg_s <= 0:
            raise ValueError("peak_speed_deg_s must be > 0")
        self.move_s = 1.875 * abs(self.target_deg - self.start_deg) / self.peak_speed_deg_s
        self.duration_s = self.start_s + self.move_s

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        return _min_jerk(t_s, self.start_s, self.move_s, self.start_deg, self.target_deg)


@dataclass
class Tapping(OperatorScript):
    rest_deg: float = 30.0
    press_deg: float = 75.0
    rate_hz: float = 2.0
    taps: int = 4

    def __post_init__(self) -> None:
        if self.rate_hz <= 0 or self.taps < 1:
            raise ValueError("rate_hz must be > 0 and taps >= 1")
        self.duration_s = self.taps / self.rate_hz

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        if t_s >= self.duration_s or t_s <= 0.0:
            return self.rest_deg, 0.0
        w = 2 * math.pi * self.rate_hz
        amp = self.press_deg - self.rest_deg
        return self.rest_deg + 0.5 * amp * (1 - math.cos(w * t_s)), 0.5 * amp * w * math.sin(
            w * t_s
        )


@dataclass
class PressAndHold(OperatorScript):
    start_deg: float = 20.0
    surface_deg: float = 60.0
    depth_deg: float = 10.0
    peak_speed_deg_s: float = 200.0
    hold_s: float = 1.0

    def __post_init__(self) -> None:
        self._grasp = FastGrasp(
            self.start_deg, self.surface_deg + self.depth_deg, self.peak_speed_deg_s, 0.0
        )
        self.duration_s = self._grasp.duration_s + self.hold_s

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        return self._grasp.intent_deg(t_s)


@dataclass
class EdgeSweep(OperatorScript):
    """Approach, sweep across the edge with shrinking amplitude, hold at it."""

    start_deg: float = 20.0
    surface_deg: float = 60.0
    approach_speed_deg_s: float = 150.0
    amplitude_deg: float = 8.0
    final_amplitude_deg: float = 1.0
    sweep_hz: float = 1.5
    sweeps: int = 4
    press_deg: float = 2.0

    def __post_init__(self) -> None:
        if self.sweep_hz <= 0 or self.sweeps < 1:
            raise ValueError("sweep_hz must be > 0 and sweeps >= 1")
        self._approach = FastGrasp(self.start_deg, self.surface_deg, self.approach_speed_deg_s, 0.0)
        self.t_sweep = self._approach.duration_s
        self.sweep_s = self.sweeps / self.sweep_hz
        self.duration_s = self.t_sweep + self.sweep_s + 0.5

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        if t_s < self.t_sweep:
            return self._approach.intent_deg(t_s)
        tau = t_s - self.t_sweep
        centre = self.surface_deg + self.press_deg * min(1.0, tau / self.sweep_s)
        rate_c = self.press_deg / self.sweep_s if tau < self.sweep_s else 0.0
        if tau >= self.sweep_s:
            return centre, 0.0
        ratio = self.final_amplitude_deg / self.amplitude_deg
        lam = math.log(ratio) / self.sweep_s
        amp = self.amplitude_deg * math.exp(lam * tau)
        w = 2 * math.pi * self.sweep_hz
        # sin starts at 0 and ends at 0 (whole sweeps): continuous at both ends
        pos = centre + amp * math.sin(w * tau)
        vel = rate_c + amp * (lam * math.sin(w * tau) + w * math.cos(w * tau))
        return pos, vel


@dataclass
class Toggling(OperatorScript):
    """The intent jumps between two angles every ``period_s`` (held between:
    the bone force is a square wave; the numerical hard case of a force that
    toggles each millisecond against a stiff contact)."""

    rest_deg: float = 40.0
    press_deg: float = 50.0
    period_s: float = 1e-3
    hold_s: float = 1.0

    def __post_init__(self) -> None:
        if not self.period_s > 0:
            raise ValueError("period_s must be > 0")
        self.duration_s = self.hold_s

    def intent_deg(self, t_s: float) -> tuple[float, float]:
        k = math.floor(t_s / self.period_s + 1e-9)
        return (self.press_deg if k % 2 == 0 else self.rest_deg), 0.0


SCRIPTS: dict[str, type[OperatorScript]] = {
    "slow_approach": SlowApproach,
    "fast_grasp": FastGrasp,
    "tapping": Tapping,
    "press_and_hold": PressAndHold,
    "edge_sweep": EdgeSweep,
    "toggling": Toggling,
}


_ANGLE = Range(-10.0, 190.0, "deg")
_SPEED = Range(0.0, 20_000.0, "deg/s", lo_open=True)
_AMPLITUDE = Range(0.0, 90.0, "deg", lo_open=True)
_TIME = Range(0.0, 3600.0, "s")
_FREQUENCY = Range(0.0, 100.0, "Hz", lo_open=True)
_COUNT = Range(1, 100_000, whole=True)

#: The range of every script parameter, by name (a name means the same in every script).
PARAM_RANGES: dict[str, Range] = {
    "start_deg": _ANGLE,
    "target_deg": _ANGLE,
    "rest_deg": _ANGLE,
    "surface_deg": _ANGLE,
    "press_deg": _ANGLE,  # tapping: the press angle; edge_sweep: the depth past the edge
    "depth_deg": Range(0.0, 180.0, "deg"),
    "amplitude_deg": _AMPLITUDE,
    "final_amplitude_deg": _AMPLITUDE,
    "speed_deg_s": _SPEED,
    "peak_speed_deg_s": _SPEED,
    "approach_speed_deg_s": _SPEED,
    "start_s": _TIME,
    "hold_s": _TIME,
    "period_s": Range(1e-6, 10.0, "s"),
    "rate_hz": _FREQUENCY,
    "sweep_hz": _FREQUENCY,
    "taps": _COUNT,
    "sweeps": _COUNT,
}


def check_params(
    name: str, params: Mapping[str, object], where: str = "operator."
) -> dict[str, float | int]:
    """``params`` of script ``name`` checked against :data:`PARAM_RANGES`.

    Values may be numbers or their text (a command line's). Raises
    ValueError naming ``where + KEY`` (``operator.taps``, ``--operator-param
    taps``), the value and the range, or an unknown key with the known ones.
    """
    cls = SCRIPTS.get(name)
    if cls is None:
        raise ValueError(f"unknown operator script {name!r}; known: {', '.join(sorted(SCRIPTS))}")
    known = [f.name for f in fields(cls)]
    out: dict[str, float | int] = {}
    for key, value in params.items():
        if key not in known:
            raise ValueError(
                f"{where}{key}: unknown parameter of {name!r}; known: {', '.join(known)}"
            )
        out[key] = PARAM_RANGES[key].check(f"{where}{key}", value)
    return out


def make_script(name: str, **params: float) -> OperatorScript:
    """Build a script by its scene name, every parameter checked (:func:`check_params`)."""
    checked = check_params(name, params)  # raises for an unknown name too
    return SCRIPTS[name](**checked)
