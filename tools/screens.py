"""``./run screens``: screenshots for a reader, into out/screens/.

* ``demo_window_<controller>.png``: the vr_pc window of a ``./run demo --compare``
  run under a private Xvfb server (a real X window, real GL), the last frame it
  saved (it saves one every 2 s), and ``plot_<controller>.png``, the run's beta /
  drum / force figure;
* ``vr_hand_grasp5.png``: vr-pc's hand view (headless EGL) of five fingers
  closing on a cylinder (``--object cylinder:25``) over a socat pair, the
  fingers scripted by a framed haptic stand-in (each starts 0.3 s after the
  previous one, bends at 40 deg/s and stops 2 deg inside its surface; 29 frames/s),
  every report frame answered by vr-pc;
* ``report_top.png``, ``report_chapter4.png``, ``report_statistics.png``: a
  reduced report (chapter 2, chapter 4 with 4 subjects, the statistics; built
  into ``out/screens/report/``) as headless Chromium draws it, at the top and at
  two sections;
* ``mechanism_<prismatic|revolute|3p|rrr>.png``: the mechanism view of each
  multi-DOF mechanism in its default scene (``python -m vr_pc.mechanism_view``,
  headless EGL).

Exit codes: 0 written; 1 a step failed (its message says which); 2 bad arguments.
Takes about a minute on 2 cores (the demo runs 3 controllers x ``--seconds``).
"""

from __future__ import annotations

import argparse
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from experiments.report_browser import BrowserUnavailable, screenshot  # noqa: E402


def _xvfb() -> tuple[subprocess.Popen, str]:
    exe = shutil.which("Xvfb")
    if exe is None:
        raise RuntimeError("Xvfb is not installed (./run setup installs xvfb)")
    rfd, wfd = os.pipe()
    proc = subprocess.Popen(
        [exe, "-displayfd", str(wfd), "-screen", "0", "1280x800x24", "-nolisten", "tcp"],
        pass_fds=(wfd,), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    os.close(wfd)
    buf, deadline = b"", time.monotonic() + 10
    try:
        while not buf.endswith(b"\n"):
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([rfd], [], [], left)[0]:
                raise RuntimeError("Xvfb did not report its display number in 10 s")
            chunk = os.read(rfd, 64)
            if not chunk:
                raise RuntimeError("Xvfb exited before reporting its display")
            buf += chunk
    except BaseException:
        _stop(proc)
        raise
    finally:
        os.close(rfd)
    return proc, f":{buf.decode().strip()}"


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


def demo_window(out: Path, seconds: float) -> list[Path]:
    xvfb, display = _xvfb()
    runs = out / "demo"
    try:
        res = subprocess.run(
            [sys.executable, "-m", "demo", "--compare", "--display", "window", "--quiet",
             "--seconds", f"{seconds:g}", "--out", str(runs)],
            env={**os.environ, "DISPLAY": display}, cwd=REPO, capture_output=True, text=True,
            timeout=120 + 6 * seconds,
        )  # fmt: skip
    finally:
        _stop(xvfb)
    if res.returncode != 0:
        raise RuntimeError(f"the demo exited {res.returncode}: {res.stderr.strip()[-400:]}")
    latest = (runs / "latest").resolve()
    written = []
    for ctl in ("decaff-a", "decaff-b", "traditional"):
        for src, dst in ((f"vr_{ctl}.png", f"demo_window_{ctl}.png"), (f"plot_{ctl}.png", None)):
            if (latest / src).exists():
                written.append(Path(shutil.copyfile(latest / src, out / (dst or src))))
    if not written:
        raise RuntimeError(f"the demo saved no window frame or plot in {latest}")
    return written


def mechanism_views(out: Path) -> list[Path]:
    written = []
    for mech in ("prismatic", "revolute", "3p", "rrr"):
        path = out / f"mechanism_{mech}.png"
        res = subprocess.run(
            [sys.executable, "-m", "vr_pc.mechanism_view", "--mechanism", mech, "--quiet",
             "--screenshot", str(path)],
            cwd=REPO, capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        if res.returncode != 0:
            raise RuntimeError(f"the {mech} mechanism view exited {res.returncode}: "
                               f"{res.stderr.strip()[-400:]}")  # fmt: skip
        written.append(path)
    return written


def hand_window(out: Path) -> list[Path]:
    import protocol
    from shared.link import open_link
    from vr_pc.grasp import parse_object, surface_angles_deg

    tmp = out / ".hand"
    tmp.mkdir(parents=True, exist_ok=True)
    a, b = str(tmp / "ttyA"), str(tmp / "ttyB")
    shot = out / "vr_hand_grasp5.png"
    socat = subprocess.Popen(
        ["bash", str(REPO / "tools" / "socat_pair.sh"), a, b], stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL, text=True, start_new_session=True,
    )  # fmt: skip
    vr = None
    try:
        if not (socat.stdout and socat.stdout.readline().startswith("PAIR ")):
            raise RuntimeError("socat_pair.sh did not start")
        vr = subprocess.Popen(
            [sys.executable, "-m", "vr_pc", "--port", a, "--object", "cylinder:25", "--headless",
             "--screenshot", str(shot), "--screenshot-every", "0.5"],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
            start_new_session=True,
        )  # fmt: skip
        if not (vr.stdout and vr.stdout.readline().startswith("READY")):
            raise RuntimeError("vr-pc did not start")
        surfaces = surface_angles_deg(parse_object("cylinder:25"), 5)
        link = open_link(b)
        conn = protocol.HapticConnection(fingers=5, coding="decaff-a")
        try:
            deadline = time.monotonic() + 10
            while not conn.fingers_settled:
                if time.monotonic() > deadline:
                    raise RuntimeError("vr-pc did not answer the finger offer")
                if conn.state is not protocol.ConnectionState.OPEN:
                    link.send_bytes(conn.hello(time.monotonic()))
                conn.receive_data(link.receive(0.1), time.monotonic())
            t0 = time.monotonic()
            while (t := time.monotonic() - t0) < 5.0:
                betas = [
                    min(max(0, round(40 * (t - 0.3 * i))), round(s) + 2)
                    for i, s in enumerate(surfaces)
                ]
                link.send_bytes(conn.send_frame(betas, time.monotonic()))
                tick = t0 + (int(t * 29) + 1) / 29  # 29 frames/s, the demo's exchange rate
                while (left := tick - time.monotonic()) > 0:
                    conn.receive_data(link.receive(left), time.monotonic())
            time.sleep(0.8)  # one more screenshot of the held grasp
        finally:
            link.close()
    finally:
        for proc in (vr, socat):
            if proc is not None:
                _stop(proc)
        shutil.rmtree(tmp, ignore_errors=True)
    if not shot.exists():
        raise RuntimeError("vr-pc saved no hand screenshot")
    return [shot]


def report_pages(out: Path) -> list[Path]:
    rep = out / "report"
    res = subprocess.run(
        [sys.executable, "-m", "experiments", "report", "--out", str(rep), "--quick",
         "--only", "chapter2", "chapter4", "statistics", "--no-progress"],
        cwd=REPO, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    if res.returncode != 0:
        raise RuntimeError(f"the report exited {res.returncode}: {res.stderr.strip()[-400:]}")
    page = rep / "index.html"
    shots = [screenshot(page, out / "report_top.png", height=2000)]
    for anchor, name in (
        ("chapter-4-the-factorial-study-with-simulated-subjects", "report_chapter4.png"),
        ("statistics-the-source-s-published-effects-recomputed", "report_statistics.png"),
    ):
        frag = rep / f".{name}.html"
        # open the page scrolled to the section: a copy whose body starts there
        html = page.read_text()
        head, body = html.split("<body>", 1)
        start = body.find(f'<h2 id="{anchor}"')
        if start < 0:
            raise RuntimeError(f"the report has no section #{anchor}")
        frag.write_text(head + "<body>" + body[start:])
        try:
            shots.append(screenshot(frag, out / name, height=2400))
        finally:
            frag.unlink(missing_ok=True)
    return shots


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=REPO / "out" / "screens", help="(out/screens/)")
    p.add_argument("--seconds", type=float, default=4.0, help="demo seconds per controller (4)")
    p.add_argument("--skip-demo", action="store_true", help="only the report's screenshots")
    p.add_argument("--skip-report", action="store_true", help="no report screenshots")
    p.add_argument("--skip-mechanisms", action="store_true", help="no mechanism views")
    args = p.parse_args(argv)
    if not 1 <= args.seconds <= 600:
        print("screens: --seconds must be in 1..600", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    try:
        if not args.skip_demo:
            written += demo_window(args.out, args.seconds)
            written += hand_window(args.out)
        if not args.skip_mechanisms:
            written += mechanism_views(args.out)
        if not args.skip_report:
            written += report_pages(args.out)
    except (RuntimeError, BrowserUnavailable, subprocess.TimeoutExpired) as exc:
        print(f"screens: {exc}", file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
