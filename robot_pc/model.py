"""One beta in, one reply out: the slave robot as the display side of the wire.

:class:`RobotModel` has the contact model's interface (``update(beta_deg, t_s) ->
ContactState``, ``params``, ``surface``, ``last``, ``reset``, ``handle_status``), so
vr_pc's :class:`~vr_pc.responder.Responder` answers a live link with it and vr_pc's
:class:`~vr_pc.display_peer.DisplayPeer` a lockstep one, unchanged: the handshake, the
coding, STOP and the watchdog stay theirs.

Each beta arriving at ``t_s``: the robot is stepped to ``t_s`` (under the commands it
had), its sensors are read, the reply is chosen from them (:func:`robot_pc.sensing.reply_for`)
and the beta becomes the servo's new command. The robot announces no surface class:
the source's tele-operation laws (§5.2.1) hold the drum at the latch and apply the
sensed force in contact, without the VR's rigid/soft distinction.

Faults: a sensor reading NaN or infinity, or stuck (:class:`~robot_pc.sensing.SensorWatch`),
puts the model in its safe state: the servo holds where the finger is, every reply is
the force code 0 % (nothing pushes the operator; no latch moves), and :attr:`fault`
says why (robot-pc logs it, sends STOP and exits 5). A servo at its torque limit while
it is far behind the operator (:attr:`cannot_follow`) is noted once per episode and
counted; the robot goes on answering with what its sensors say.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass

import protocol
from protocol import Force, StatusCode
from shared.spec import DEVICE
from vr_pc.contact_model import (
    MODE_NAMES,
    ContactParams,
    ContactState,
    Surface,
    checked_report,
)

from .scene import RobotScene
from .sensing import RobotReading, SensorFault, SensorWatch, reply_for
from .sim import RobotSim

__all__ = ["FOLLOW_ERROR_DEG", "RobotModel", "RobotSample"]

#: "Cannot follow": the servo saturated for FOLLOW_S while this far behind, out of contact.
FOLLOW_ERROR_DEG = 10.0
FOLLOW_S = 0.2


@dataclass(frozen=True, slots=True)
class RobotSample:
    """One answered beta: what the robot did and said (the trace the plots and grasp
    metrics read). Angles deg, force N, time s."""

    t_s: float
    beta_deg: int
    q_deg: float
    touch_n: float
    gap_deg: float | None
    reply_byte: int
    torque_n_m: float
    saturated: bool
    #: the largest fingertip force at any robot step since the previous beta, N
    peak_touch_n: float = 0.0


class RobotModel:
    """The slave robot answering betas (module docstring).

    Args:
        scene: the robot and its object.
        force_scale: reflected force / robot force (dimensionless; the code is
            ``100 * force_scale * F_robot / f_max_n``, capped at 100 %).
        coding: the coding until haptic_pc announces its own.
        force_only: answer force codes only (a traditional controller announced it).
        f_max_n: the display's F_max (100 %), N.
        keep_trace: keep every :class:`RobotSample` (the lockstep and the demo's log).
    """

    def __init__(
        self,
        scene: RobotScene,
        *,
        force_scale: float = 1.0,
        coding: str = "decaff-a",
        force_only: bool = False,
        f_max_n: float = DEVICE.f_max_n,
        keep_trace: bool = True,
    ) -> None:
        if not (math.isfinite(force_scale) and force_scale > 0):
            raise ValueError(f"force_scale must be a finite number > 0, got {force_scale!r}")
        self.scene = scene
        self.sim = RobotSim(scene)
        self.force_scale = float(force_scale)
        self.force_only = force_only
        self.params = ContactParams(
            f_max_n=f_max_n,
            fingertip_length_m=scene.finger.finger_length_m,
            coding=coding,
            zone_rule="fixed",
            zone_depth_deg=scene.sensor.proximity_range_deg,
            announce=False,
        )
        o = scene.object
        self.surface = Surface(o.angle_deg, o.stiffness_n_per_m, 0.0)
        self.last: ContactState | None = None
        self.haptic_mode: str | None = None
        self.invalid_bytes = 0
        self.keep_trace = keep_trace
        self.trace: list[RobotSample] = []
        self.watch = SensorWatch()
        #: Why the model is in its safe state (a sensor fault), or None.
        self.fault: str | None = None
        self.cannot_follow = 0
        self.cannot_follow_notice = ""
        self._behind_since: float | None = None
        self._pending_notice = ""
        self._started = False
        self.betas = 0
        self.last_reading: RobotReading | None = None
        #: Held while a beta is answered (a snapshot copies the model's state under it).
        self.lock = threading.Lock()

    # -- the contact model's interface ------------------------------------------------

    def reset(self) -> None:
        """A pause in the link (STOP, silence): the servo holds its reference, and the next
        beta is not differenced across the pause."""
        if self._started:
            ref = self.sim.reference
            ref.start(math.degrees(ref.r_rad), self.sim.t_s)

    def handle_status(self, code: StatusCode) -> None:
        if code in MODE_NAMES:
            self.haptic_mode = MODE_NAMES[code]

    def respond(self, beta_byte: int, t_s: float) -> int | None:
        msg = protocol.decode_report(beta_byte)
        if isinstance(msg, protocol.FingerAngle):
            return self.update(msg.beta_deg, t_s).reply_byte
        self.invalid_bytes += 1
        return None

    def update(self, beta_deg: int, t_s: float) -> ContactState:
        """The reply to finger angle ``beta_deg`` (whole deg) arriving at ``t_s`` (s)."""
        t = checked_report(beta_deg, t_s)
        with self.lock:
            return self._update(beta_deg, t)

    def _update(self, beta_deg: int, t: float) -> ContactState:
        sim = self.sim
        if not self._started:
            sim.reset(t)
            self._started = True
        self.betas += 1
        if self.fault is None:
            sim.advance(t)
        reading = sim.reading()
        self.last_reading = reading
        gap: float | None = None
        if self.fault is None:
            try:
                self.watch.check(reading)
                coding = None if self.force_only else self.params.coding
                f = self.scene.finger
                command, gap = reply_for(
                    coding,
                    beta_deg,
                    reading,
                    finger_length_m=f.finger_length_m,
                    tip_radius_m=f.tip_radius_m,
                    proximity_range_deg=self.scene.sensor.proximity_range_deg,
                    force_scale=self.force_scale,
                    f_max_n=self.params.f_max_n,
                    alpha_max_deg=self.params.alpha_max_deg,
                )
            except SensorFault as exc:
                self.fault = str(exc)
                sim.reference.start(reading.q_deg if math.isfinite(reading.q_deg) else 0.0, t)
        if self.fault is not None:
            command = Force(0)
        else:
            sim.command(beta_deg, t)
            self._note_follow(beta_deg, reading)
        state = self._state(beta_deg, t, reading, command, gap)
        self.last = state
        if self.keep_trace:
            self.trace.append(
                RobotSample(
                    t, beta_deg, reading.q_deg, reading.touch_n, gap, state.reply_byte,
                    reading.torque_n_m, reading.saturated,
                    reading.peak_touch_n if reading.peak_touch_n is not None else reading.touch_n,
                )
            )  # fmt: skip
        return state

    # -- the rest -------------------------------------------------------------------------

    def _note_follow(self, beta_deg: int, r: RobotReading) -> None:
        behind = beta_deg - r.q_deg
        if r.saturated and abs(behind) >= FOLLOW_ERROR_DEG and not r.in_contact:
            if self._behind_since is None:
                self._behind_since = r.t_s
            elif r.t_s - self._behind_since >= FOLLOW_S and not self.cannot_follow_notice:
                self.cannot_follow += 1
                self._pending_notice = self.cannot_follow_notice = (
                    f"the robot cannot follow: its servo is at its torque limit "
                    f"({self.scene.finger.torque_limit_n_m:g} N m) {abs(behind):.0f} deg "
                    "from the operator's finger"
                )
        else:
            self._behind_since = None
            self.cannot_follow_notice = ""

    def _state(
        self, beta: int, t: float, r: RobotReading, command, gap: float | None
    ) -> ContactState:
        o = self.scene.object
        pen_deg = max(0.0, r.q_deg - o.angle_deg) if math.isfinite(r.q_deg) else 0.0
        touch = r.touch_n if math.isfinite(r.touch_n) else 0.0
        percent = min(100.0, 100.0 * self.force_scale * touch / self.params.f_max_n)
        alpha = float(self.params.alpha_max_deg) if gap is None else r.q_deg + gap - beta
        notice, self._pending_notice = self._pending_notice, ""  # said once an episode
        return ContactState(
            beta_deg=beta,
            t_s=t,
            alpha_deg=alpha,
            penetration_deg=pen_deg,
            penetration_m=self.scene.finger.finger_length_m * math.radians(pen_deg),
            velocity_m_per_s=self.scene.finger.finger_length_m * math.radians(r.qdot_deg_s)
            if math.isfinite(r.qdot_deg_s)
            else 0.0,
            spring_force_n=touch,
            damping_force_n=0.0,
            force_n=touch,
            force_percent=percent,
            saturated=r.saturated,
            command=command,
            reply_byte=protocol.encode_command(command),
            rigid=False,
            zone_depth_deg=self.scene.sensor.proximity_range_deg,
            announcement=None,
            notice=notice,
        )

    def with_params(self, **changes: object) -> None:
        self.params = dataclasses.replace(self.params, **changes)
