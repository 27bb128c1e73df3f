"""``robot-pc``: the slave robot machine of tele-operation, on MuJoCo.

It stands where vr-pc stands, the display side of the same wire: each finger
angle beta that haptic_pc sends commands the robotic finger's position servo,
and the reply is what the robot's sensors say (the source's §3.2, §3.4,
§5.2.1, fig. 5.2):

* DECAFF-B: the zone bit from a binary proximity sensor at a preset range;
* DECAFF-A: alpha from a distance sensor (the gap to the object, as an angle);
* in contact (any controller): the force code from the fingertip force
  sensor, scaled (``--force-scale``).

Modules: :mod:`~robot_pc.scene` (the robot scene TOML and the one pure
function that turns it into MJCF), :mod:`~robot_pc.sensing` (pure: the
sensors' readings to the reply code), :mod:`~robot_pc.servo` (pure: the
position servo's law), :mod:`~robot_pc.sim` (the MuJoCo model stepping, the
only module that imports ``mujoco``), :mod:`~robot_pc.model` (one beta in, one
reply out: what the responder and the lockstep peer call),
:mod:`~robot_pc.delay` (the delayed link), :mod:`~robot_pc.grasp` (pure: what
a grasp's trace measures), :mod:`~robot_pc.cli` (the program).
"""
