"""vr_pc: the display machine (docs/display.md).

Receives the finger bend beta from haptic_pc one byte at a time, answers each
with a pre-contact distance or a contact force (:mod:`vr_pc.contact_model`),
and shows the virtual finger and surface.

Modules: :mod:`~vr_pc.contact_model` (pure physics and coding),
:mod:`~vr_pc.scene` (the frame: layout and readouts, pure) with
:mod:`~vr_pc.shapes` (its primitives and palette),
:mod:`~vr_pc.finger_geometry` (three phalanges from one beta) and
:mod:`~vr_pc.display_state` (link status and trace, from the responder),
:mod:`~vr_pc.display_peer` (vr_pc's connection and model as an in-process
peer, for the lockstep runs), :mod:`~vr_pc.menu` (the
terminal menu and scene files), :mod:`~vr_pc.live_controls` (keys that change
the surface while running), :mod:`~vr_pc.responder` (the serial thread),
:mod:`~vr_pc.view` (the only module that imports pyglet) and
:mod:`~vr_pc.cli` (``vr-pc``). Several fingers: :mod:`~vr_pc.hand_model`
(one contact model per finger, answering report frames slot by slot),
:mod:`~vr_pc.grasp` (an object sets each finger's surface from the hand
layout), :mod:`~vr_pc.hand_flags` (``--fingers`` / ``--surfaces`` /
``--object`` resolved) and :mod:`~vr_pc.hand_scene` (the hand view, pure).
Importing this package never imports pyglet or opens a port.
"""

from .contact_model import (
    CODINGS,
    ContactModel,
    ContactParams,
    ContactState,
    Surface,
    velocity_step_m_per_s,
)

__all__ = [
    "CODINGS",
    "ContactModel",
    "ContactParams",
    "ContactState",
    "Surface",
    "velocity_step_m_per_s",
]
