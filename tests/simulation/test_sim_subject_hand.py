"""Issue 24's small truth: a script with a subject carries the subject's hand to the world."""

from __future__ import annotations

from haptic_pc.simulated import make_operator, open_simulated
from simulation.operator import Subject
from simulation.params import FingerParams, WorldParams


def test_with_subject_carries_the_hand_into_the_simulated_world() -> None:
    subject = Subject(hand_stiffness_n_per_m=300.0, hand_damping_n_s_per_m=5.0, reaction_s=0.1)
    script = make_operator("hold").with_subject(subject)
    assert script.subject == subject
    finger = open_simulated(script).world.finger
    assert (finger.hand_stiffness_n_per_m, finger.hand_damping_n_s_per_m) == (300.0, 5.0)
    # without a subject: the nominal hand; with world params given: the caller's
    nominal = open_simulated(make_operator("hold")).world.finger
    assert nominal.hand_stiffness_n_per_m == FingerParams().hand_stiffness_n_per_m
    given = open_simulated(script, world_params=WorldParams()).world.finger
    assert given.hand_stiffness_n_per_m == FingerParams().hand_stiffness_n_per_m
