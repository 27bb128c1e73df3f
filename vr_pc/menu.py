"""Where the surface comes from: the start-up text menu, a scene file, or flags.

Rules of this module: no pyglet, no port. Input and output are injected
(``ask`` reads one line given a prompt, ``say`` prints one), so tests drive
the menu with a list of answers. By default the menu talks on stderr and
reads stdin, so stdout carries only the program's ``READY`` line.

The menu follows the source's VR test bed (§3.5): a text screen asking for
the surface placement (0..180 deg in the finger's frame: 0 = at the fully
extended finger, 90 = half-way), the stiffness K and the damping B, then the
few options a user needs (coding, F_max, fingertip length). Every question
shows the current value in brackets; Enter keeps it. A non-number, an
out-of-range value or an unknown choice gets a message saying what is allowed,
and the question again. End of input aborts (:class:`MenuAborted`).

Scene files are TOML::

    [surface]
    position_deg = 60        # 0..180
    stiffness_n_per_m = 7142 # K >= 0
    damping_n_s_per_m = 650  # B >= 0

    [contact]                # all optional
    coding = "decaff-a"      # or "decaff-b"
    f_max_n = 10.0
    fingertip_length_m = 0.08
    alpha_max_deg = 50
    zone_depth_deg = 10.0

Other tables haptic_pc reads (a shared scene may describe the operator or the
device) are ignored; a table neither program knows, and an unknown key inside
these two or in ``[wall]``, is an error naming it (the names are
:mod:`shared.scene_schema`'s, which haptic-pc checks too), so a typo is not
silently dropped.

The simulation's scene files (``scenes/*.toml``) describe the surface as a
sampled ``[wall]`` instead; a file with a ``[wall]`` table and no
``[surface]`` table is read from it (``surface_deg``, ``stiffness_n_per_m``,
``damping_n_s_per_m``, ``force_max_n``; its other keys belong to the
simulator), so ``vr-pc --scene scenes/factorial_Khi_Bhi_S29.toml`` shows the
same surface the simulated run used.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import tomllib
from collections.abc import Callable
from dataclasses import dataclass

from shared.scene_schema import (
    DISPLAY_TABLES,
    SIMULATION_TABLES,
    WALL_KEYS,
    unknown_key,
    unknown_table,
)

from . import contact_model as cm
from .contact_model import CODINGS, ContactParams, Surface

__all__ = [
    "ask_hand",
    "MenuAborted",
    "SceneFileError",
    "Settings",
    "ask_choice",
    "ask_number",
    "load_scene_file",
    "run_menu",
]

Ask = Callable[[str], str]
Say = Callable[[str], None]


class MenuAborted(Exception):
    """The menu's input ended (EOF) before the questions were answered."""


class SceneFileError(ValueError):
    """A scene file could not be read or holds a bad value (message names the file)."""


@dataclass(frozen=True, slots=True)
class Settings:
    """A surface and the contact parameters: everything the menu asks for."""

    surface: Surface = Surface(60.0, 7142.0, 650.0)
    params: ContactParams = ContactParams()


def _stderr_ask(prompt: str) -> str:
    sys.stderr.write(prompt)
    sys.stderr.flush()
    line = sys.stdin.readline()
    if line == "":
        raise EOFError
    return line.rstrip("\n")


def _stderr_say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _fmt(x: float) -> str:
    return f"{x:g}"


def ask_number(
    question: str,
    default: float,
    lo: float,
    hi: float = math.inf,
    *,
    unit: str = "",
    whole: bool = False,
    above: bool = False,
    ask: Ask = _stderr_ask,
    say: Say = _stderr_say,
) -> float:
    """Ask until the answer is a number in ``lo..hi`` (Enter keeps ``default``);
    ``above``: ``lo`` itself is refused (the range is ``> lo``, up to ``hi``), and the
    prompt says so.

    Raises :class:`MenuAborted` at end of input.
    """
    if above:
        span = f"> {_fmt(lo)}" + (f", up to {_fmt(hi)}" if math.isfinite(hi) else "")
    else:
        span = f"{_fmt(lo)}..{_fmt(hi)}" if math.isfinite(hi) else f">= {_fmt(lo)}"
    u = f" {unit}" if unit else ""
    while True:
        try:
            raw = ask(f"{question} ({span}{u}) [{_fmt(default)}]: ").strip()
        except EOFError:
            raise MenuAborted(f"input ended while asking for {question}") from None
        if raw == "":
            return default
        try:
            value = float(raw.replace(",", "."))  # accept a decimal comma too
        except ValueError:
            say(f"  '{raw}' is not a number. Please enter a number in {span}{u}.")
            continue
        if not math.isfinite(value):
            say(f"  '{raw}' is not a finite number. Please enter a number in {span}{u}.")
            continue
        if above and value == lo:
            say(
                f"  {question} must be greater than {_fmt(lo)}{u}. Please enter a number {span}{u}."
            )
            continue
        if not lo <= value <= hi:
            say(f"  {_fmt(value)} is out of range. Please enter a number in {span}{u}.")
            continue
        if whole and value != int(value):
            say(f"  {_fmt(value)} is not a whole number. Please enter a whole number in {span}.")
            continue
        return int(value) if whole else value


def ask_choice(
    question: str,
    default: str,
    choices: tuple[str, ...],
    *,
    aliases: dict[str, str] | None = None,
    ask: Ask = _stderr_ask,
    say: Say = _stderr_say,
) -> str:
    """Ask until the answer is one of ``choices`` (case-insensitive; a unique prefix will
    do) or one of ``aliases`` (short names, e.g. ``b`` for ``decaff-b``, shown in the
    prompt)."""
    alias = {k.lower(): v for k, v in (aliases or {}).items()}
    shown = " / ".join(choices) + (f", or {' / '.join(alias)}" if alias else "")
    while True:
        try:
            raw = ask(f"{question} ({shown}) [{default}]: ").strip().lower()
        except EOFError:
            raise MenuAborted(f"input ended while asking for {question}") from None
        if raw == "":
            return default
        if raw in alias:
            return alias[raw]
        hits = [c for c in choices if c == raw] or [c for c in choices if c.startswith(raw)]
        if len(hits) == 1:
            return hits[0]
        say(f"  '{raw}' is not one of: {', '.join(choices)}.")


def _yes(raw: str) -> bool | None:
    r = raw.strip().lower()
    if r in ("", "y", "yes"):
        return True
    if r in ("n", "no"):
        return False
    return None


def run_menu(
    initial: Settings = Settings(), *, ask: Ask = _stderr_ask, say: Say = _stderr_say
) -> Settings:
    """The start-up text menu; returns the settings the user confirmed.

    Raises :class:`MenuAborted` at end of input.
    """
    current = initial
    while True:
        s, p = current.surface, current.params
        say("")
        say("DECAFF VR test bed: virtual surface")
        say("-----------------------------------")
        say("Surface placement is an angle in the finger's frame:")
        say("0 = at the fully extended finger, 90 = half-way, 180 = fully retracted.")
        pos = ask_number("Surface position", s.position_deg, 0, 180, unit="deg", ask=ask, say=say)
        k = ask_number(
            "Stiffness K", s.stiffness_n_per_m, 0, cm.STIFFNESS_MAX_N_PER_M, unit="N/m", ask=ask,
            say=say,
        )  # fmt: skip
        b = ask_number(
            "Damping B", s.damping_n_s_per_m, 0, cm.DAMPING_MAX_N_S_PER_M, unit="N·s/m", ask=ask,
            say=say,
        )  # fmt: skip
        # "a" / "b": the window's "C coding A/B" names them so
        coding = ask_choice(
            "Pre-contact coding", p.coding, CODINGS, aliases=CODING_LETTERS, ask=ask, say=say
        )
        f_max = _ask_positive("Maximum force F_max", p.f_max_n, cm.F_MAX_MAX_N, "N", ask, say)
        r = ask_number(
            "Fingertip length r", p.fingertip_length_m, cm.FINGERTIP_LENGTH_MIN_M,
            cm.FINGERTIP_LENGTH_MAX_M, unit="m", ask=ask, say=say,
        )  # fmt: skip
        zone = p.zone_depth_deg
        if coding == "decaff-b":
            zone = ask_number("DECAFF-B zone depth", zone, 0, 180, unit="deg", ask=ask, say=say)
        current = Settings(
            Surface(pos, k, b),
            dataclasses.replace(
                p, coding=coding, f_max_n=f_max, fingertip_length_m=r, zone_depth_deg=zone
            ),
        )
        say("")
        say(summary(current))
        while True:
            try:
                ok = _yes(ask("Start with these values? [Y/n]: "))
            except EOFError:
                raise MenuAborted("input ended at the confirmation") from None
            if ok is not None:
                break
            say("  Please answer y or n.")
        if ok:
            return current


def ask_hand(
    default: str,
    resolve: Callable[[str], object],
    *,
    ask: Ask = _stderr_ask,
    say: Say = _stderr_say,
):
    """Ask for the hand's surfaces: per-finger angles ``A1,A2,...`` (deg, ``A:K[:B]`` for a
    finger's own K and B) or one object ``cylinder:R_MM[@X,Y]`` / ``sphere:...``.

    ``resolve(text)`` turns an answer into the hand (the CLI's flag rules, the grasp's
    geometry) or raises ValueError, whose one line is said before asking again; Enter
    keeps ``default``. Returns what ``resolve`` returned. Raises :class:`MenuAborted`.
    """
    say("")
    say("Hand: each finger's surface (deg, finger 1 first: 40,55,60) or one object for")
    say("the whole hand (cylinder:R_MM[@X,Y] or sphere:R_MM[@X,Y], mm in the finger plane).")
    while True:
        try:
            raw = ask(f"Hand surfaces or object [{default}]: ").strip()
        except EOFError:
            raise MenuAborted("input ended while asking for the hand") from None
        try:
            return resolve(raw or default)
        except ValueError as exc:
            say(f"  {exc}")


#: The codings by the letter the window's key hint uses ("C coding A/B").
CODING_LETTERS = {c.rsplit("-", 1)[-1]: c for c in CODINGS}


def _ask_positive(
    question: str, default: float, most: float, unit: str, ask: Ask, say: Say
) -> float:
    return ask_number(question, default, 0, most, unit=unit, above=True, ask=ask, say=say)


def summary(settings: Settings) -> str:
    """One line naming every value (for the menu, the log and the READY line's neighbours)."""
    s, p = settings.surface, settings.params
    return (
        f"surface {s.position_deg:g} deg, K {s.stiffness_n_per_m:g} N/m, "
        f"B {s.damping_n_s_per_m:g} N·s/m, {p.coding}, F_max {p.f_max_n:g} N, "
        f"r {p.fingertip_length_m:g} m, alpha_max {p.alpha_max_deg} deg"
        + (f", zone {p.zone_depth_deg:g} deg" if p.coding == "decaff-b" else "")
    )


_SURFACE_KEYS = {"position_deg", "stiffness_n_per_m", "damping_n_s_per_m"}
_CONTACT_KEYS = {f.name for f in dataclasses.fields(ContactParams)}
#: The simulation's ``[wall]`` keys -> this file's ``[surface]`` keys.
_WALL_KEYS = {
    "surface_deg": "position_deg",
    "stiffness_n_per_m": "stiffness_n_per_m",
    "damping_n_s_per_m": "damping_n_s_per_m",
}


def load_scene_file(path: str, base: Settings = Settings()) -> Settings:
    """``base`` with the values a TOML scene file sets. Raises :class:`SceneFileError`.

    The file must hold a ``[surface]`` table (or the simulation's ``[wall]``);
    ``[contact]`` is optional; each key present is checked (finite, in the
    contact model's range) and an error names the file, the table and the key.
    """
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise SceneFileError(f"cannot read scene file {path!r}: {exc.strerror or exc}") from exc
    except UnicodeDecodeError as exc:
        raise SceneFileError(
            f"scene file {path!r} is not valid TOML: not UTF-8 text (a binary file?)"
        ) from exc
    except tomllib.TOMLDecodeError as exc:
        raise SceneFileError(f"scene file {path!r} is not valid TOML: {exc}") from exc
    surf = doc.get("surface", {})
    cont = doc.get("contact", {})
    wall = doc.get("wall")
    # the tables haptic-pc reads are ignored here, but only names one of the two
    # programs knows: a typo is refused by both with the same words
    bad = unknown_table(doc, (*DISPLAY_TABLES, *SIMULATION_TABLES))
    if not bad and isinstance(wall, dict):
        bad = unknown_key("wall", wall, WALL_KEYS)
    if bad:
        raise SceneFileError(f"scene file {path!r}: {bad}")
    # where each value came from, for the messages: (table, key in the file)
    origin = {("surface", k): ("surface", k) for k in _SURFACE_KEYS}
    origin.update({("contact", k): ("contact", k) for k in _CONTACT_KEYS})
    if "surface" not in doc and isinstance(wall, dict):
        surf = {mine: wall[theirs] for theirs, mine in _WALL_KEYS.items() if theirs in wall}
        origin.update({("surface", mine): ("wall", theirs) for theirs, mine in _WALL_KEYS.items()})
        if "force_max_n" in wall and isinstance(cont, dict) and "f_max_n" not in cont:
            cont = {**cont, "f_max_n": wall["force_max_n"]}
            origin[("contact", "f_max_n")] = ("wall", "force_max_n")
    for name, table, allowed in (
        ("surface", surf, _SURFACE_KEYS),
        ("contact", cont, _CONTACT_KEYS),
    ):
        if not isinstance(table, dict):
            raise SceneFileError(f"scene file {path!r}: [{name}] must be a table")
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise SceneFileError(
                f"scene file {path!r}: unknown key(s) in [{name}]: {', '.join(unknown)} "
                f"(allowed: {', '.join(sorted(allowed))})"
            )
    checks = [("surface", k, v, base.surface) for k, v in surf.items()]
    checks += [("contact", k, v, base.params) for k, v in cont.items()]
    for name, key, value, obj in checks:
        try:
            dataclasses.replace(obj, **{key: value})
        except ValueError as exc:
            table, their_key = origin[(name, key)]
            raise SceneFileError(
                f"scene file {path!r}: [{table}] {their_key} = {value!r}: {exc}"
            ) from exc
    if "surface" not in doc and not isinstance(wall, dict):
        raise SceneFileError(
            f"scene file {path!r}: no [surface] table (position_deg, stiffness_n_per_m, "
            "damping_n_s_per_m) and no simulation [wall] table: nothing to display"
        )
    try:
        surface = dataclasses.replace(base.surface, **surf)
        params = dataclasses.replace(base.params, **cont)
    except ValueError as exc:
        raise SceneFileError(f"scene file {path!r}: {exc}") from exc
    return Settings(surface, params)
