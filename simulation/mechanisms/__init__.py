"""Mechanisms beyond the one-joint finger (the source's section 5.2.2).

* :mod:`~simulation.mechanisms.joint` -- a bilateral joint: a link between
  two motor-driven contact stops, stepped exactly between events, energy
  balanced;
* :mod:`~simulation.mechanisms.bilateral` -- the prismatic (eqs. 5.10,
  5.11) and revolute (eqs. 5.12, 5.13) designs as joint parameters;
* :mod:`~simulation.mechanisms.threep` -- the 3P device: three
  independent prismatic axes, exact;
* :mod:`~simulation.mechanisms.rrr` -- the RRR arm's joint-space dynamics
  (the vector form of eq. 2.19), integrated with a stated, verified error
  bound.
"""

from .bilateral import LEVER_M, prismatic_params, revolute_params
from .joint import BilateralJoint, JointParams
from .threep import ThreePrismatic

__all__ = [
    "LEVER_M",
    "BilateralJoint",
    "JointParams",
    "ThreePrismatic",
    "prismatic_params",
    "revolute_params",
]
