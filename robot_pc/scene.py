"""The slave robot's scene: our TOML (``scenes/robot_*.toml``) and the one pure function
that turns it into MuJoCo's MJCF.

Rules of this module: pure (no MuJoCo, no file but the one :func:`load_robot_scene`
reads). SI inside; the scene file states angles in degrees (as every scene does), the
MJCF is in radians (``<compiler angle="radian">``).

The robot is one revolute finger (hinge about z, the finger plane x-y, gravity along
-z so it loads no joint): a link of ``finger_length_m`` from the knuckle to the centre
of a fingertip sphere of ``tip_radius_m``. Its joint angle q is the operator's bend
angle beta one to one (deg at the edges): q = 0 along +x, flexing toward +y. The object
is a slab whose face is placed so that the fingertip sphere touches it exactly at
``q = object.angle_deg`` (the face is the plane through the hinge axis at that angle,
moved ``tip_radius_m`` toward the object); only the fingertip can reach it.

Sensors at a fingertip site (``tip``): a MuJoCo ``rangefinder`` along the direction of
flexion (the tip's path), a ``touch`` sensor (the normal force on the tip, N), and the
joint's position and velocity. The proximity sensor of DECAFF-B is the rangefinder
thresholded at ``sensor.proximity_range_deg`` (:mod:`robot_pc.sensing`).

The object's softness is MuJoCo's soft contact, set so that the fingertip meets an object
of stiffness K (N/m) and damping ratio zeta as a mass-spring-damper would at impact: the
contact's natural frequency is ``sqrt(K / m_tip)`` (``m_tip = I / L**2``, the hinge's
inertia seen at the tip). ``solref`` given as negative numbers is ``(-k, -b)`` of the
reference acceleration ``a_ref = -b v - k r``; MuJoCo's solver reaches
``a = c a_ref`` with ``c = A / (A + R)``, A the contact's true inverse mass
(``1 / m_tip``), ``R = (1 - d) / d * A_hat`` its regulariser (``A_hat`` the finger
body's translational ``invweight0``, ``(L/2)**2 / I / 3``; d the impedance, held at
:data:`CONTACT_IMPEDANCE`). So ``k = K / (m_tip c)`` and ``b = 2 zeta sqrt(K / m_tip) / c``.
Held still, the same contact is stiffer than K (MuJoCo's static stiffness is
``k / (A_hat (1 - d))``, here about 1200 K: a grasp's steady penetration is a fraction of
a micrometre, its force set by the servo's torque, as against a rigid object). Measured,
not assumed: tests/robot_pc/test_robot_sim.py drives the finger into the object at a
known speed and checks the peak penetration against ``v sqrt(m_tip / K)``, and pushes it
still with a known torque (the static figure above).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from shared.ranges import Range

__all__ = [
    "CONTACT_IMPEDANCE",
    "FingerSpec",
    "ObjectSpec",
    "RobotScene",
    "RobotSceneError",
    "SensorSpec",
    "load_robot_scene",
    "parse_robot_scene",
    "to_mjcf",
]

#: The soft contact's impedance d (solimp dmin = dmax): constant over the penetration.
CONTACT_IMPEDANCE = 0.99
#: The link's own mass (kg) and its inertia about its centre (kg m^2): the rest of the
#: hinge's inertia is the joint's armature (the motor's reflected inertia).
LINK_MASS_KG = 0.002
LINK_IZZ_KG_M2 = 1e-7


class RobotSceneError(ValueError):
    """A robot scene that cannot be used: one line naming the file and the key."""


@dataclass(frozen=True, slots=True)
class FingerSpec:
    """The robotic finger and its position servo (SI; angles deg)."""

    finger_length_m: float = 0.08
    tip_radius_m: float = 0.008
    inertia_kg_m2: float = 1e-3
    servo_bandwidth_hz: float = 5.0
    servo_damping_ratio: float = 1.0
    velocity_limit_deg_s: float = 1000.0
    torque_limit_n_m: float = 0.6
    velocity_feedforward: bool = False
    start_deg: float = 20.0
    timestep_s: float = 0.0005

    @property
    def omega_rad_s(self) -> float:
        """The servo's natural frequency, rad/s (2 pi x the bandwidth)."""
        return 2.0 * math.pi * self.servo_bandwidth_hz

    @property
    def kp_n_m_per_rad(self) -> float:
        """The servo's stiffness I w**2, N m/rad."""
        return self.inertia_kg_m2 * self.omega_rad_s**2

    @property
    def kv_n_m_s_per_rad(self) -> float:
        """The servo's damping 2 zeta I w, N m s/rad."""
        return 2.0 * self.servo_damping_ratio * self.inertia_kg_m2 * self.omega_rad_s

    @property
    def tip_mass_kg(self) -> float:
        """The hinge's inertia seen at the fingertip, I / L**2, kg."""
        return self.inertia_kg_m2 / self.finger_length_m**2

    @property
    def contact_inverse_weight(self) -> float:
        """MuJoCo's approximate inverse mass of a contact on the finger, 1/kg: the
        finger body's translational ``invweight0`` (the module docstring)."""
        return (self.finger_length_m / 2) ** 2 / self.inertia_kg_m2 / 3.0

    @property
    def armature_kg_m2(self) -> float:
        """The joint armature: the hinge's inertia less the link's own."""
        link = LINK_MASS_KG * (self.finger_length_m / 2) ** 2 + LINK_IZZ_KG_M2
        return self.inertia_kg_m2 - link


@dataclass(frozen=True, slots=True)
class SensorSpec:
    """The fingertip sensors: the proximity range of the binary sensor, deg."""

    proximity_range_deg: float = 10.0


@dataclass(frozen=True, slots=True)
class ObjectSpec:
    """The grasped object: where the fingertip touches it and how soft it is."""

    angle_deg: float = 60.0
    stiffness_n_per_m: float = 20000.0
    damping_ratio: float = 1.0


@dataclass(frozen=True, slots=True)
class RobotScene:
    name: str = "robot"
    description: str = ""
    finger: FingerSpec = FingerSpec()
    sensor: SensorSpec = SensorSpec()
    object: ObjectSpec = ObjectSpec()

    def contact_solref(self) -> tuple[float, float]:
        """``(-k, -b)``: the object's K and damping ratio as MuJoCo's solref (module doc)."""
        d = CONTACT_IMPEDANCE
        f = self.finger
        inv_mass = 1.0 / f.tip_mass_kg
        c = inv_mass / (inv_mass + (1 - d) / d * f.contact_inverse_weight)
        w = math.sqrt(self.object.stiffness_n_per_m / f.tip_mass_kg)
        return -(w * w) / c, -2.0 * self.object.damping_ratio * w / c


#: Each key's range (a scene file's value outside it is refused, naming the key).
RANGES: dict[str, dict[str, Range]] = {
    "robot": {
        "finger_length_m": Range(0.02, 0.5, "m"),
        "tip_radius_m": Range(0.001, 0.05, "m"),
        "inertia_kg_m2": Range(1e-5, 1.0, "kg m^2"),
        "servo_bandwidth_hz": Range(0.1, 200.0, "Hz"),
        "servo_damping_ratio": Range(0.05, 5.0),
        "velocity_limit_deg_s": Range(1.0, 20_000.0, "deg/s"),
        "torque_limit_n_m": Range(0.0, 100.0, "N m", lo_open=True),
        "start_deg": Range(0.0, 180.0, "deg"),
        "timestep_s": Range(1e-5, 0.005, "s"),
    },
    "sensor": {"proximity_range_deg": Range(0.5, 50.0, "deg")},
    "object": {
        "angle_deg": Range(-90.0, 270.0, "deg"),
        "stiffness_n_per_m": Range(10.0, 200_000.0, "N/m"),
        "damping_ratio": Range(0.0, 5.0),
    },
}
_BOOLS = {"robot": {"velocity_feedforward"}}
_SPECS = {"robot": FingerSpec, "sensor": SensorSpec, "object": ObjectSpec}
#: The finger's joint range, deg: the object must lie inside it to be reached.
JOINT_RANGE_DEG = (0.0, 180.0)


def parse_robot_scene(table: dict, where: str = "scene") -> RobotScene:
    """A :class:`RobotScene` from a parsed TOML table; :class:`RobotSceneError` (one line,
    ``where: [table] key ...``) for an unknown table or key, a bad value, or an object
    the finger cannot reach."""
    known = {"scene", *_SPECS}
    for key in table:
        if key not in known:
            raise RobotSceneError(f"{where}: unknown table [{key}]; known: {', '.join(known)}")
    head = table.get("scene", {})
    if not isinstance(head, dict):
        raise RobotSceneError(f"{where}: [scene] must be a table")
    name = head.get("name", Path(where).stem)
    desc = head.get("description", "")
    if not isinstance(name, str) or not name or not isinstance(desc, str):
        raise RobotSceneError(f"{where}: [scene] name and description must be text")
    extra = set(head) - {"name", "description"}
    if extra:
        raise RobotSceneError(f"{where}: [scene] unknown key {sorted(extra)[0]!r}")
    parts = {}
    for section, spec in _SPECS.items():
        raw = table.get(section, {})
        if not isinstance(raw, dict):
            raise RobotSceneError(f"{where}: [{section}] must be a table")
        names = {f.name for f in fields(spec)}
        values: dict[str, object] = {}
        for key, value in raw.items():
            if key not in names:
                raise RobotSceneError(
                    f"{where}: [{section}] unknown key {key!r}; known: {', '.join(sorted(names))}"
                )
            if key in _BOOLS.get(section, ()):
                if not isinstance(value, bool):
                    raise RobotSceneError(f"{where}: [{section}] {key} must be true or false")
                values[key] = value
                continue
            if isinstance(value, (bool, str)) or not isinstance(value, (int, float)):
                raise RobotSceneError(f"{where}: [{section}] {key} must be a number")
            try:
                values[key] = float(RANGES[section][key].check(f"[{section}] {key}", value))
            except ValueError as exc:
                raise RobotSceneError(f"{where}: {exc}") from None
        parts[section] = spec(**values)
    scene = RobotScene(str(name), desc, parts["robot"], parts["sensor"], parts["object"])
    _check_reach(scene, where)
    return scene


def _check_reach(scene: RobotScene, where: str) -> None:
    f, o = scene.finger, scene.object
    lo, hi = JOINT_RANGE_DEG
    if not lo < o.angle_deg <= hi:
        raise RobotSceneError(
            f"{where}: [object] angle_deg = {o.angle_deg:g}: the finger cannot reach it "
            f"(its joint moves {lo:g}..{hi:g} deg)"
        )
    if o.angle_deg <= f.start_deg:
        raise RobotSceneError(
            f"{where}: [object] angle_deg = {o.angle_deg:g} is not beyond the finger's "
            f"[robot] start_deg = {f.start_deg:g}: the finger would start inside the object"
        )
    if f.armature_kg_m2 <= 0:
        raise RobotSceneError(
            f"{where}: [robot] inertia_kg_m2 = {f.inertia_kg_m2:g} is less than the link's own"
        )


def load_robot_scene(path: str | Path) -> RobotScene:
    """Read and check a robot scene file; :class:`RobotSceneError` (one line) otherwise."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise RobotSceneError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotSceneError(f"{p}: not TOML: {exc}") from None
    return parse_robot_scene(table, str(p))


def _f(x: float) -> str:
    return f"{x:.9g}"


def to_mjcf(scene: RobotScene) -> str:
    """The scene as an MJCF document (text): the finger, its sensors, the object."""
    f, o = scene.finger, scene.object
    L, rt = f.finger_length_m, f.tip_radius_m
    k, b = scene.contact_solref()
    d = CONTACT_IMPEDANCE
    half = 0.03  # the slab's half thickness, m: thick enough that nothing tunnels
    theta = math.radians(o.angle_deg)
    lo, hi = (math.radians(a) for a in JOINT_RANGE_DEG)
    return f"""<mujoco model="{scene.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(f.timestep_s)}" gravity="0 0 -9.81" integrator="implicitfast"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <default>
    <geom condim="1" solimp="{d} {d} 0.001 0.5 2"/>
  </default>
  <worldbody>
    <light pos="0.05 0.05 0.6" dir="0 0 -1"/>
    <camera name="side" pos="{_f(0.5 * L)} {_f(0.5 * L)} {_f(4.5 * L)}" xyaxes="1 0 0 0 1 0"/>
    <geom name="knuckle" type="cylinder" size="{_f(1.5 * rt)} {_f(rt)}" rgba="0.3 0.3 0.3 1"
          contype="0" conaffinity="0"/>
    <body name="object" euler="0 0 {_f(theta)}">
      <geom name="object" type="box" pos="{_f(1.3 * L)} {_f(rt + half)} 0"
            size="{_f(0.7 * L)} {_f(half)} {_f(2 * rt)}" solref="{_f(k)} {_f(b)}"
            rgba="0.85 0.45 0.2 1"/>
    </body>
    <body name="finger">
      <joint name="hinge" type="hinge" axis="0 0 1" range="{_f(lo)} {_f(hi)}"
             armature="{_f(f.armature_kg_m2)}" damping="0"/>
      <inertial pos="{_f(L / 2)} 0 0" mass="{LINK_MASS_KG}"
                diaginertia="{LINK_IZZ_KG_M2} {LINK_IZZ_KG_M2} {LINK_IZZ_KG_M2}"/>
      <geom name="link" type="capsule" fromto="0 0 0 {_f(L - rt)} 0 0" size="{_f(rt / 2)}"
            contype="0" conaffinity="0" rgba="0.4 0.6 0.9 1"/>
      <geom name="tip" type="sphere" pos="{_f(L)} 0 0" size="{_f(rt)}" rgba="0.2 0.4 0.9 1"/>
      <site name="tip" type="sphere" pos="{_f(L)} 0 0" size="{_f(1.5 * rt)}"
            zaxis="0 1 0" rgba="0 0 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="servo" joint="hinge"
           ctrlrange="{_f(-f.torque_limit_n_m)} {_f(f.torque_limit_n_m)}"/>
  </actuator>
  <sensor>
    <rangefinder name="range" site="tip"/>
    <touch name="touch" site="tip"/>
    <jointpos name="q" joint="hinge"/>
    <jointvel name="qdot" joint="hinge"/>
  </sensor>
</mujoco>
"""
