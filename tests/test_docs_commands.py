"""Every runnable block of the README and docs/*.md runs, as written, and exits as it says.

A fenced ``sh`` or ``python`` block carries a marker on the line before it:

* ``<!-- run: [timeout=S] [exit=N] [cwd=tmp] -->``: this test runs it (``sh``
  with ``bash -eu``, ``python`` with this venv's interpreter) in the clone's
  root, or with ``cwd=tmp`` in a fresh folder (the clone's ``tools/`` linked
  in, as in a user's folder beside a clone), with the venv's ``bin`` first on
  ``PATH``; it must end with exit code N (0) within S seconds (60). Whatever
  it left running (a cable, a program in the background) is stopped after it.
* ``<!-- output -->`` on a plain block after a run block: that block is the
  run's standard output, compared line by line (trailing spaces aside).
* ``<!-- not run: why -->``: shown, not run (it needs hardware, or a terminal).

A ``sh`` or ``python`` block with neither marker fails the test: a command
in the docs is either run here or says why not.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
BIN = Path(sys.executable).parent

pytestmark = pytest.mark.integration

FENCE = re.compile(r"^(\s*)```(\w*)\s*$")
MARKER = re.compile(r"^\s*<!--\s*(run|output|not run)\s*:?\s*(.*?)\s*-->\s*$")


@dataclass
class Block:
    page: Path
    line: int  # of the opening fence, 1-based
    lang: str
    text: str
    marker: str | None  # run / output / not run / None
    options: dict[str, str]
    output: str | None = None  # the expected stdout of a run block

    @property
    def name(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    lines = page.read_text().splitlines()
    found: list[Block] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, lang = m.group(1), m.group(2)
        j = i + 1
        while j < len(lines) and not re.match(rf"^{indent}```\s*$", lines[j]):
            j += 1
        body = "\n".join(ln[len(indent) :] for ln in lines[i + 1 : j]) + "\n"
        k = i - 1
        while k >= 0 and not lines[k].strip():
            k -= 1
        mk = MARKER.match(lines[k]) if k >= 0 else None
        marker, opts = (mk.group(1), mk.group(2)) if mk else (None, "")
        options = dict(o.split("=", 1) for o in opts.split() if "=" in o) if marker == "run" else {}
        found.append(Block(page, i + 1, lang, body, marker, options))
        i = j + 1
    for prev, block in zip(found, found[1:], strict=False):
        if block.marker == "output" and prev.marker == "run":
            prev.output = block.text
    return found


ALL = [b for page in PAGES for b in blocks(page)]
RUNNABLE = [b for b in ALL if b.marker == "run"]


def test_every_command_block_is_run_or_says_why_not() -> None:
    unmarked = [b.name for b in ALL if b.lang in ("sh", "bash", "python") and b.marker is None]
    assert not unmarked, f"mark these <!-- run --> or <!-- not run: why -->: {unmarked}"
    orphans = [b.name for b in ALL if b.marker == "output" and not any(
        r.output is b.text for r in RUNNABLE)]  # fmt: skip
    assert not orphans, f"an <!-- output --> block must follow a run block: {orphans}"
    assert len(RUNNABLE) >= 6


@pytest.mark.timeout(600)
@pytest.mark.parametrize("block", RUNNABLE, ids=lambda b: b.name)
def test_the_block_runs_as_written(block: Block, tmp_path: Path) -> None:
    cwd = REPO
    if block.options.get("cwd") == "tmp":
        cwd = tmp_path / "user"
        cwd.mkdir()
        (cwd / "tools").symlink_to(REPO / "tools")
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}
    env.pop("DISPLAY", None)  # as CI: no screen; the programs go headless
    if block.lang == "python":
        cmd = [sys.executable, "-c", block.text]
    else:
        cmd = ["bash", "-euc", block.text]
    timeout = float(block.options.get("timeout", "60"))
    out_path, err_path = tmp_path / "stdout", tmp_path / "stderr"
    with open(out_path, "w") as out_f, open(err_path, "w") as err_f:
        # files, not pipes: a program the block leaves in the background holds them open
        proc = subprocess.Popen(
            cmd, cwd=cwd, env=env, stdout=out_f, stderr=err_f, stdin=subprocess.DEVNULL,
            text=True, start_new_session=True,
        )  # fmt: skip
    try:
        proc.wait(timeout=timeout)
        timed_out = False
    except subprocess.TimeoutExpired:
        timed_out = True
    finally:
        try:  # what the block left running in the background: the cable, a program
            os.killpg(proc.pid, signal.SIGTERM if not timed_out else signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()
    out, err = out_path.read_text(), err_path.read_text()
    if timed_out:
        pytest.fail(f"{block.name} did not end within {timeout:g} s: {err[-2000:]}")
    want = int(block.options.get("exit", "0"))
    shown = " ".join(shlex.quote(c) for c in cmd[:2])
    assert proc.returncode == want, (
        f"{block.name}: {shown} ... exit {proc.returncode}, expected {want}\n"
        f"stdout: {out[-2000:]}\nstderr: {err[-3000:]}"
    )
    assert "Traceback" not in err, err[-3000:]
    if block.output is not None:
        got = [ln.rstrip() for ln in out.strip("\n").splitlines()]
        assert got == [ln.rstrip() for ln in block.output.strip("\n").splitlines()], out
