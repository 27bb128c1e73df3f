"""Example sweep functions, used by the tests and as templates.

They live in the package, not in the tests, because worker processes and
Dask workers import a sweep function by its module name, and test modules
collected with ``--import-mode=importlib`` are not importable by name.
Each is a pure function of its scene, apart from the side channels a test
asks for explicitly (``call_log``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from typing import Any


def demo_point(scene: Mapping[str, Any]) -> dict[str, Any]:
    """``{"x": x, "square": x*x, "tags": [...]}`` for ``scene["x"]``.

    Optional keys: ``delay_s`` (sleep first, to make points finish out of
    order), ``fail`` (raise ``ValueError`` naming ``x``), ``call_log`` (a file
    path; one line ``x`` is appended per call, so a test can count calls
    across processes), ``die`` (end the process at once, as a crash would:
    only for worker processes, never with ``workers=1``).
    """
    x = scene["x"]
    if scene.get("call_log"):
        with open(scene["call_log"], "a", encoding="utf-8") as f:
            f.write(f"{x}\n")
    if scene.get("delay_s"):
        time.sleep(float(scene["delay_s"]))
    if scene.get("die"):
        os._exit(3)
    if scene.get("fail"):
        raise ValueError(f"demo failure at x={x}")
    return {"x": x, "square": x * x, "tags": ["demo", str(x)]}


def worker_pid(scene: Mapping[str, Any]) -> int:
    """The id of the process that ran this point (after ``scene["delay_s"]``)."""
    time.sleep(float(scene.get("delay_s", 0.0)))
    return os.getpid()
