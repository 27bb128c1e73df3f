"""The optional extras: which ``decaff[...]`` brings a missing library, said in one line.

The run-time core needs pyserial, pyglet, numpy and scipy; the rest is an
extra (``pyproject.toml``). Where an import of an extra's library fails, the
program says, in one line, what is missing and the ``pip install`` that brings
it (:func:`install_hint`), never a traceback.
"""

from __future__ import annotations

__all__ = ["EXTRA_OF", "install_hint", "missing_extra"]

#: top-level module -> the extra that installs it
EXTRA_OF: dict[str, str] = {
    "matplotlib": "experiments",
    "markdown_it": "experiments",
    "tqdm": "experiments",
    "dask": "experiments",
    "distributed": "experiments",
    "pyfirmata2": "firmata",
    "mujoco": "robot",
}


def install_hint(extra: str) -> str:
    """``pip install 'decaff[EXTRA]'`` (in a clone: ``./run setup`` installs every extra)."""
    return f"pip install 'decaff[{extra}]' (in a clone of the repository: ./run setup)"


def missing_extra(exc: ImportError) -> str | None:
    """One line for an import that failed because an extra is not installed, else None."""
    top = (getattr(exc, "name", None) or "").split(".")[0]
    extra = EXTRA_OF.get(top)
    if extra is None:
        return None
    return f"this needs the '{extra}' extra ({top} is not installed): {install_hint(extra)}"
