"""The slave robot on MuJoCo: the one class that steps the model (the only ``mujoco`` import).

:class:`RobotSim` builds the model from a :class:`~robot_pc.scene.RobotScene`
(:func:`~robot_pc.scene.to_mjcf`), holds the finger at its start angle, and
:meth:`RobotSim.advance` steps it to a simulated time with the position servo
(:mod:`robot_pc.servo`) computing the motor torque every step. Time is the caller's:
the lockstep runs hand it simulated exchange times, robot-pc live the wall clock's
seconds since its start (the model then runs in real time, a step at a time up to each
arrival). :meth:`RobotSim.reading` is what the sensors say now
(:class:`~robot_pc.sensing.RobotReading`); :meth:`RobotSim.snapshot_png` renders it
offscreen (``MUJOCO_GL=egl``), copying the state under the
caller's lock (the thread that steps the model holds it).

Faults for the tests and the command line (``inject``): ``range-nan``,
``range-stuck``, ``touch-nan`` from a given time on.
"""

from __future__ import annotations

import contextlib
import math
import os
from typing import Any

import mujoco
import numpy as np

from .scene import RobotScene, to_mjcf
from .sensing import TOUCH_THRESHOLD_N, RobotReading, trip_distance_m
from .servo import ServoReference, servo_torque

__all__ = ["FAULTS", "RobotSim"]

FAULTS = ("range-nan", "range-stuck", "touch-nan")


class RobotSim:
    """The MuJoCo model of ``scene``, stepped to the times it is given."""

    def __init__(self, scene: RobotScene, t0_s: float = 0.0) -> None:
        self.scene = scene
        self.spec = scene.finger
        self.model = mujoco.MjModel.from_xml_string(to_mjcf(scene))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._range = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "range")]
        self._touch = m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "touch")]
        self.dt = float(m.opt.timestep)
        self.reference = ServoReference(self.spec)
        self.torque_n_m = 0.0
        self.saturated = False
        #: steps in which the torque limit clipped the servo
        self.saturated_steps = 0
        self.steps = 0
        self.faults: dict[str, float] = {}
        self._stuck_value: float | None = None
        self.t0_s = t0_s
        f = self.spec
        #: the rangefinder distance at which the binary proximity sensor trips, m
        self.trip_m = trip_distance_m(
            scene.sensor.proximity_range_deg, f.finger_length_m, f.tip_radius_m
        )
        #: the proximity sensor tripped at some step since the last reading
        self.tripped = False
        #: the largest touch force at any step since the last reading, N
        self.peak_touch_n = 0.0
        #: the step (count) at which it last went from clear to tripped, or None
        self.trip_step: int | None = None
        self._near = False
        self.reset(t0_s)

    def reset(self, t0_s: float) -> None:
        """The finger at rest at its start angle, holding it, at simulated time ``t0_s``."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[0] = math.radians(self.spec.start_deg)
        self.t0_s = t0_s
        self.reference.start(self.spec.start_deg, t0_s)
        mujoco.mj_forward(self.model, self.data)

    def inject(self, fault: str, at_s: float) -> None:
        if fault not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; known: {', '.join(FAULTS)}")
        self.faults[fault] = at_s

    @property
    def t_s(self) -> float:
        return self.t0_s + float(self.data.time)

    def command(self, angle_deg: float, t_s: float) -> None:
        """The operator's beta (deg) received at ``t_s``: the servo's new command."""
        self.reference.command(angle_deg, t_s)

    def advance(self, t_s: float) -> None:
        """Step the model until its time reaches ``t_s`` (no step if it is already there)."""
        m, d, spec, ref = self.model, self.data, self.spec, self.reference
        end = t_s - self.t0_s - 0.5 * self.dt
        while d.time < end:
            r, rate = ref.advance(self.t0_s + float(d.time) + self.dt)
            tau, sat = servo_torque(spec, r, rate, float(d.qpos[0]), float(d.qvel[0]))
            d.ctrl[0] = tau
            mujoco.mj_step(m, d)
            self.steps += 1
            self.torque_n_m, self.saturated = tau, sat
            self.saturated_steps += sat
            self._sense_proximity()

    def _sense_proximity(self) -> None:
        """The binary proximity sensor at this step (the robot's own sampling: the sensors
        as the step computed them, at the state it started from)."""
        d = self.data
        rng = float(d.sensordata[self._range])
        touch = float(d.sensordata[self._touch])
        near = (0.0 <= rng <= self.trip_m) or touch > TOUCH_THRESHOLD_N
        if near and not self._near:
            self.trip_step = self.steps
        self._near = near
        self.tripped = self.tripped or near
        if touch > self.peak_touch_n:
            self.peak_touch_n = touch

    def reading(self) -> RobotReading:
        """The sensors now (faults applied); the proximity latch is read and cleared."""
        d = self.data
        proximity, self.tripped = self.tripped or self._near, False
        t = self.t_s
        rng = float(d.sensordata[self._range])
        touch = float(d.sensordata[self._touch])
        peak, self.peak_touch_n = max(self.peak_touch_n, touch), 0.0
        f = self.faults
        if "range-nan" in f and t >= f["range-nan"]:
            rng = math.nan
        if "touch-nan" in f and t >= f["touch-nan"]:
            touch = peak = math.nan
        if "range-stuck" in f and t >= f["range-stuck"]:
            if self._stuck_value is None:
                self._stuck_value = rng if rng >= 0 else 0.05
            rng = self._stuck_value
        return RobotReading(
            t_s=t,
            q_deg=math.degrees(float(d.qpos[0])),
            qdot_deg_s=math.degrees(float(d.qvel[0])),
            range_m=rng,
            touch_n=touch,
            torque_n_m=self.torque_n_m,
            saturated=self.saturated,
            proximity=proximity if not math.isnan(rng) else None,
            peak_touch_n=peak,
        )

    def snapshot_png(
        self, path: str, width: int = 640, height: int = 480, lock: Any = None
    ) -> None:
        """Render the robot and the object offscreen (EGL unless MUJOCO_GL says otherwise)
        into a PNG at ``path``."""
        os.environ.setdefault("MUJOCO_GL", "egl")
        import pyglet  # its PNG encoder (pure Python: no window, no GL context)

        pyglet.options["headless"] = True
        with mujoco.Renderer(self.model, height, width) as renderer:
            with lock if lock is not None else contextlib.nullcontext():
                renderer.update_scene(self.data, camera="side")  # a copy of the state
            pixels = np.ascontiguousarray(renderer.render(), dtype=np.uint8)
        h, w = pixels.shape[:2]
        # MuJoCo's rows run top to bottom: a negative pitch says so
        image = pyglet.image.ImageData(w, h, "RGB", pixels.tobytes(), pitch=-3 * w)
        image.save(path)
