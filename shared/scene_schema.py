"""The names a scene file may use: its tables, and the keys of the one table both programs read.

Rules of this module: names only (no values, no ranges, no parsing). A scene
file (TOML) is shared by the two programs: haptic-pc's simulation reads the
simulation's tables (:mod:`simulation.scene`), vr-pc reads its own
``[surface]`` / ``[contact]`` or, from a simulation scene, the surface of
``[wall]``. Both check names against these lists, so a typo (``[wal]``,
``stiffnes_n_per_m``) is refused by each program with the same words, instead of
one of them running on a default.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

__all__ = [
    "DISPLAY_TABLES",
    "SIMULATION_TABLES",
    "WALL_KEYS",
    "unknown_key",
    "unknown_table",
]

#: The simulation's tables (haptic-pc's simulated device and operator).
SIMULATION_TABLES = (
    "scene",
    "world",
    "finger",
    "drum",
    "wall",
    "operator",
    "effects",
    "foot_switch",
    "kill",
)
#: The display's own tables (vr-pc).
DISPLAY_TABLES = ("surface", "contact")
#: The simulation's sampled wall: the surface both programs read from a simulation scene.
WALL_KEYS = (
    "surface_deg",
    "stiffness_n_per_m",
    "damping_n_s_per_m",
    "sample_rate_hz",
    "delay_s",
    "force_max_n",
    "one_sided",
    "saturate",
)


def unknown_table(doc: Mapping, known: Iterable[str]) -> str:
    """The message for the first table of ``doc`` not in ``known`` ("" if none)."""
    known = tuple(known)
    for key in doc:
        if key not in known:
            return f"{key}: unknown table; known: {', '.join(known)}"
    return ""


def unknown_key(where: str, table: Mapping, known: Iterable[str]) -> str:
    """The message for the first key of ``table`` (named ``where``) not in ``known``."""
    known = tuple(known)
    for key in table:
        if key not in known:
            return f"{where}.{key}: unknown key; known: {', '.join(known)}"
    return ""
