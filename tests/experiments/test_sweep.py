"""Tests of experiments.sweep: order, cache, failures, progress, CLI, and a real Dask cluster.

The swept functions live in experiments/_sweep_examples.py: spawned workers
and Dask workers import them by name, which a test module collected with
``--import-mode=importlib`` cannot offer. Every test caches under its own
``tmp_path``, never in the repository.
"""

from __future__ import annotations

import argparse
import logging
import multiprocessing.resource_tracker
import os
import pickle
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from experiments import sweep as sw
from experiments._sweep_examples import demo_point, worker_pid


@pytest.fixture(scope="module", autouse=True)
def _resource_tracker() -> None:
    # Spawned processes need multiprocessing's resource tracker, a helper
    # process that lives as long as this interpreter. Start it before any
    # test so the leftover-process check does not take it for a leak.
    multiprocessing.resource_tracker.ensure_running()


def scenes_out_of_order(n: int = 6) -> list[dict]:
    """Scenes whose points finish in reverse order when run in parallel."""
    return [{"x": i, "delay_s": 0.04 * (n - i)} for i in range(n)]


def expected(scenes: list[dict]) -> list[dict]:
    return [demo_point({"x": s["x"]}) for s in scenes]


def calls(log: Path) -> list[int]:
    return [int(line) for line in log.read_text().split()] if log.exists() else []


def cache_files(root: Path) -> list[Path]:
    return sorted(root.rglob("*.pkl"))


# -- order and backends ----------------------------------------------------------


def test_results_keep_input_order_when_points_finish_out_of_order(tmp_path: Path) -> None:
    scenes = scenes_out_of_order()
    result = sw.sweep(demo_point, scenes, version="1", workers=2, cache_dir=tmp_path)
    assert list(result) == expected(scenes)
    assert result.ok and result.computed == len(scenes) and result.cached == 0


def test_serial_and_process_pool_give_identical_results(tmp_path: Path) -> None:
    scenes = [{"x": x, "w": [1, {"a": 2.5}]} for x in (3, -1, 0, 7, 2)]
    serial = sw.sweep(demo_point, scenes, version="1", workers=1, cache=False)
    pooled = sw.sweep(demo_point, scenes, version="1", workers=2, cache=False, chunksize=2)
    assert serial.values == pooled.values == expected(scenes)


def test_process_pool_runs_points_in_other_processes() -> None:
    pids = sw.sweep(
        worker_pid,
        [{"i": i, "delay_s": 0.05} for i in range(4)],
        version="1",
        workers=2,
        cache=False,
    )
    assert pids.ok and os.getpid() not in pids.values


def test_identical_scenes_are_computed_once(tmp_path: Path) -> None:
    log = tmp_path / "calls"
    scenes = [{"x": 2, "call_log": str(log)}, {"x": 5, "call_log": str(log)}] * 2
    result = sw.sweep(demo_point, scenes, version="1", workers=1, cache=False)
    assert [v["x"] for v in result] == [2, 5, 2, 5]
    assert sorted(calls(log)) == [2, 5] and result.computed == 2


def test_default_workers_is_the_core_count() -> None:
    assert sw.SweepOptions().resolved_workers() == os.cpu_count()
    with pytest.raises(ValueError, match="workers"):
        sw.SweepOptions(workers=0)


# -- the cache --------------------------------------------------------------------


def test_cache_hit_avoids_recomputation(tmp_path: Path) -> None:
    log, root = tmp_path / "calls", tmp_path / "cache"
    scenes = [{"x": x, "call_log": str(log)} for x in range(4)]
    first = sw.sweep(demo_point, scenes, version="1", workers=2, cache_dir=root)
    assert sorted(calls(log)) == [0, 1, 2, 3] and first.computed == 4
    assert len(cache_files(root)) == 4

    more = scenes + [{"x": 9, "call_log": str(log)}]
    second = sw.sweep(demo_point, more, version="1", workers=2, cache_dir=root)
    assert sorted(calls(log)) == [0, 1, 2, 3, 9]  # only the missing point ran
    assert (second.computed, second.cached) == (1, 4)
    assert second.values == [demo_point({"x": s["x"]}) for s in more]
    assert len(cache_files(root)) == 5


def test_changed_version_invalidates_the_cache(tmp_path: Path) -> None:
    log, root = tmp_path / "calls", tmp_path / "cache"
    scenes = [{"x": x, "call_log": str(log)} for x in range(3)]
    sw.sweep(demo_point, scenes, version="1", workers=1, cache_dir=root)
    sw.sweep(demo_point, scenes, version="1", workers=1, cache_dir=root)
    assert len(calls(log)) == 3
    again = sw.sweep(demo_point, scenes, version="2", workers=1, cache_dir=root)
    assert len(calls(log)) == 6 and (again.computed, again.cached) == (3, 0)


def test_no_cache_neither_reads_nor_writes(tmp_path: Path) -> None:
    log, root = tmp_path / "calls", tmp_path / "cache"
    scenes = [{"x": 1, "call_log": str(log)}]
    sw.sweep(demo_point, scenes, version="1", workers=1, cache_dir=root)
    result = sw.sweep(demo_point, scenes, version="1", workers=1, cache_dir=root, cache=False)
    assert len(calls(log)) == 2 and result.cached == 0
    assert len(cache_files(root)) == 1


def test_cache_entry_layout_and_damaged_entries(tmp_path: Path, caplog) -> None:
    scene = {"x": 4}
    sw.sweep(demo_point, [scene], version="v", workers=1, cache_dir=tmp_path)
    name = sw.function_name(demo_point)
    path = tmp_path / name / f"{sw.scene_key(name, 'v', scene)}.pkl"
    assert cache_files(tmp_path) == [path]
    entry = pickle.loads(path.read_bytes())
    assert entry["result"] == demo_point(scene) and entry["version"] == "v"

    path.write_bytes(b"\x80\x05truncated")  # as if a foreign writer died mid-way
    with caplog.at_level(logging.WARNING, logger="experiments.sweep"):
        result = sw.sweep(demo_point, [scene], version="v", workers=1, cache_dir=tmp_path)
    assert result.computed == 1 and "unreadable" in caplog.text
    assert pickle.loads(path.read_bytes())["result"] == demo_point(scene)


def test_cache_write_is_atomic(tmp_path: Path, monkeypatch, caplog) -> None:
    def crash(src, dst):
        raise OSError("simulated crash before the rename")

    monkeypatch.setattr(sw.os, "replace", crash)
    with caplog.at_level(logging.WARNING, logger="experiments.sweep"):
        result = sw.sweep(demo_point, [{"x": 3}], version="1", workers=1, cache_dir=tmp_path)
    assert result.values == [demo_point({"x": 3})]  # the value survives a failed write
    assert "could not write" in caplog.text
    assert [p for p in tmp_path.rglob("*") if p.is_file()] == []  # no partial, no temp


# -- keys -------------------------------------------------------------------------


def test_scene_key_is_canonical() -> None:
    name = "m.f"
    key = sw.scene_key(name, "1", {"a": 1, "b": [0.5, "s"]})
    assert key == sw.scene_key(name, "1", {"b": (0.5, "s"), "a": 1})  # order, tuple
    assert key == sw.scene_key(name, "1", {"a": np.int64(1), "b": [np.float64(0.5), "s"]})
    assert key != sw.scene_key(name, "1", {"a": 1.0, "b": [0.5, "s"]})  # 1 is not 1.0
    assert key != sw.scene_key(name, "2", {"a": 1, "b": [0.5, "s"]})
    assert key != sw.scene_key("m.g", "1", {"a": 1, "b": [0.5, "s"]})
    # pinned: the key must not change between runs, processes or machines
    assert sw.canonical_json({"b": (0.5, None), "a": True}) == '{"a":true,"b":[0.5,null]}'
    assert len(key) == 64 and key == sw.scene_key(name, "1", {"b": [0.5, "s"], "a": 1})


@pytest.mark.parametrize(
    ("scene", "error", "match"),
    [
        ({"x": float("nan")}, ValueError, "finite"),
        ({1: 2}, TypeError, "non-str key"),
        ({"x": {1, 2}}, TypeError, r"scene\['x'\] is a set"),
    ],
)
def test_scenes_must_be_plain_json(scene, error, match) -> None:
    with pytest.raises(error, match=match):
        sw.sweep(demo_point, [scene], version="1", workers=1, cache=False)


def test_only_importable_module_level_functions() -> None:
    def nested(scene):
        return scene

    for fn in (nested, lambda scene: scene):
        with pytest.raises(TypeError, match="module-level"):
            sw.sweep(fn, [{"x": 1}], version="1", workers=1, cache=False)
    assert sw.function_name(demo_point) == "experiments._sweep_examples.demo_point"


# -- failures ---------------------------------------------------------------------


@pytest.mark.parametrize("workers", [1, 2])
def test_failing_point_is_reported_with_its_scene(tmp_path: Path, workers: int, caplog) -> None:
    scenes = [{"x": 1}, {"x": 2, "fail": True}, {"x": 3}]
    with caplog.at_level(logging.ERROR, logger="experiments.sweep"):
        result = sw.sweep(demo_point, scenes, version="1", workers=workers, cache_dir=tmp_path)
    assert result.values == [demo_point({"x": 1}), None, demo_point({"x": 3})]
    (failure,) = result.failures
    assert failure.index == 1 and failure.scene == scenes[1]
    assert failure.error == "ValueError: demo failure at x=2"
    assert "_sweep_examples.py" in failure.traceback and "demo_point" in failure.traceback
    assert '{"fail": true, "x": 2}' in caplog.text and "demo failure at x=2" in caplog.text
    assert len(cache_files(tmp_path)) == 2  # the failure is not cached: a re-run retries it
    with pytest.raises(sw.SweepError) as err:
        result.raise_for_errors()
    assert err.value.failures == result.failures and "1 of 3 points" in str(err.value)


def test_raise_on_error_raises_after_all_other_points(tmp_path: Path) -> None:
    log = tmp_path / "calls"
    scenes = [{"x": x, "fail": x == 0, "call_log": str(log)} for x in range(4)]
    with pytest.raises(sw.SweepError, match=r"scene #0 .*demo failure at x=0"):
        sw.sweep(
            demo_point,
            scenes,
            version="1",
            workers=1,
            cache_dir=tmp_path / "c",
            raise_on_error=True,
        )
    assert sorted(calls(log)) == [0, 1, 2, 3]
    assert len(cache_files(tmp_path / "c")) == 3


def test_a_dead_worker_fails_its_points_and_drops_none(tmp_path: Path) -> None:
    scenes = [{"x": 0, "die": True}] + [{"x": x, "delay_s": 0.3} for x in range(1, 4)]
    result = sw.sweep(demo_point, scenes, version="1", workers=2, cache=False)
    failed = {f.index for f in result.failures}
    assert 0 in failed
    for i, value in enumerate(result):
        assert (value is None) == (i in failed)
        if value is not None:
            assert value == demo_point({"x": i})
    dead = next(f for f in result.failures if f.index == 0)
    assert "BrokenProcessPool" in dead.error and "worker process died" in dead.error


# -- progress ----------------------------------------------------------------------


def test_progress_bar_goes_to_stderr_and_can_be_disabled(tmp_path: Path, capsys) -> None:
    scenes = [{"x": x} for x in range(3)]
    sw.sweep(demo_point, scenes, version="1", workers=1, cache=False, progress=True, desc="demo")
    out, err = capsys.readouterr()
    assert out == "" and "demo" in err and "3/3" in err
    sw.sweep(demo_point, scenes, version="1", workers=1, cache=False, progress=False)
    assert capsys.readouterr() == ("", "")
    # the default: no bar when stderr is not a terminal (as under pytest)
    sw.sweep(demo_point, scenes, version="1", workers=1, cache=False)
    assert capsys.readouterr() == ("", "")


# -- the command line ----------------------------------------------------------------


def test_cli_hook(tmp_path: Path, monkeypatch) -> None:
    parser = sw.add_sweep_arguments(argparse.ArgumentParser())
    defaults = sw.sweep_options_from_args(parser.parse_args([]))
    assert defaults == sw.SweepOptions()
    assert defaults.resolved_cache_dir() == sw.DEFAULT_CACHE_DIR
    assert sw.DEFAULT_CACHE_DIR == Path(__file__).resolve().parents[2] / ".cache" / "sweeps"

    args = parser.parse_args(
        [
            "--workers",
            "3",
            "--no-cache",
            "--cache-dir",
            str(tmp_path),
            "--no-progress",
            "--scheduler",
            "tcp://127.0.0.1:8786",
        ]
    )
    opts = sw.sweep_options_from_args(args)
    assert opts == sw.SweepOptions(
        workers=3, cache=False, cache_dir=tmp_path, progress=False, scheduler="tcp://127.0.0.1:8786"
    )
    with pytest.raises(SystemExit):
        parser.parse_args(["--workers", "0"])

    monkeypatch.setenv(sw.SCHEDULER_ENV, "tcp://127.0.0.1:9999")
    assert sw.SweepOptions().resolved_scheduler() == "tcp://127.0.0.1:9999"
    assert sw.SweepOptions(scheduler="local").resolved_scheduler() is None
    monkeypatch.delenv(sw.SCHEDULER_ENV)
    assert sw.SweepOptions().resolved_scheduler() is None


def test_options_object_and_keywords_combine(tmp_path: Path) -> None:
    log = tmp_path / "calls"
    opts = sw.SweepOptions(workers=1, cache_dir=tmp_path / "c", progress=False)
    scenes = [{"x": 1, "call_log": str(log)}]
    sw.sweep(demo_point, scenes, version="1", options=opts)
    again = sw.sweep(demo_point, scenes, version="1", options=opts, cache=False)
    assert again.computed == 1 and len(calls(log)) == 2


def test_importing_and_local_sweeps_need_no_dask() -> None:
    code = (
        "import sys\n"
        "from experiments import sweep\n"
        "from experiments._sweep_examples import demo_point\n"
        "r = sweep.sweep(demo_point, [{'x': 2}], version='1', workers=1, cache=False)\n"
        "assert r.values == [demo_point({'x': 2})]\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))\n"
    )
    env = {k: v for k, v in os.environ.items() if k != sw.SCHEDULER_ENV}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# -- a real Dask cluster -------------------------------------------------------------


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[str]:
    """A two-process local cluster on loopback; yields its scheduler address."""
    import psutil
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        local_directory=str(tmp_path / "dask"),
    )
    try:
        with Client(cluster, set_as_default=False) as client:
            pids = list(client.run(os.getpid).values())
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        yield cluster.scheduler_address
    finally:
        cluster.close(timeout=20)
        deadline = time.monotonic() + 10
        while any(psutil.pid_exists(p) for p in pids) and time.monotonic() < deadline:
            time.sleep(0.05)


def test_dask_cluster_runs_the_same_sweep(dask_cluster: str, tmp_path: Path, monkeypatch) -> None:
    scenes = scenes_out_of_order(5) + [{"x": 42, "fail": True}]
    serial = sw.sweep(demo_point, scenes, version="1", workers=1, cache=False)

    on_dask = sw.sweep(demo_point, scenes, version="1", scheduler=dask_cluster, cache=False)
    assert on_dask.values == serial.values
    assert on_dask.values[:5] == expected(scenes[:5])
    (failure,) = on_dask.failures
    assert failure.index == 5 and failure.scene == scenes[5]
    assert "demo failure at x=42" in failure.error and "demo_point" in failure.traceback

    pids = sw.sweep(
        worker_pid, [{"i": i} for i in range(4)], version="1", scheduler=dask_cluster, cache=False
    )
    assert pids.ok and os.getpid() not in pids.values

    # the environment variable selects the cluster; the cache works the same
    monkeypatch.setenv(sw.SCHEDULER_ENV, dask_cluster)
    log, root = tmp_path / "calls", tmp_path / "cache"
    cached = [{"x": x, "call_log": str(log)} for x in range(3)]
    first = sw.sweep(demo_point, cached, version="1", cache_dir=root)
    second = sw.sweep(demo_point, cached, version="1", cache_dir=root)
    assert first.computed == 3 and (second.computed, second.cached) == (0, 3)
    assert first.values == second.values == expected(cached)
    assert len(calls(log)) == 3
