"""Run a pure function over many parameter points, in parallel, with a disk cache.

A *scene* is one parameter point: a plain JSON-able dict (str keys; values
``None``, bool, int, float, str, lists/tuples and dicts of those; numpy
scalars are taken as the Python number they hold). :func:`sweep` calls
``fn(scene)`` for every scene and gives the results back **in the input
order**, whichever backend ran them:

* ``workers=1``: in this process, one after another;
* ``workers=N`` (default ``os.cpu_count()``): a ``ProcessPoolExecutor`` of
  ``N`` freshly *spawned* processes (not forked: the parent may hold threads,
  and it is the same rule the cluster needs, see below);
* a Dask distributed scheduler (``scheduler="tcp://127.0.0.1:8786"`` or the
  environment variable ``DECAFF_DASK_SCHEDULER``): ``Client(address).map``
  and ``as_completed``. ``dask``/``distributed`` are imported only then.

Rules of this module:

* ``fn`` must be a **module-level function importable by name** (worker
  processes and cluster workers import it); this is checked up front for the
  parallel backends. Test modules collected with ``--import-mode=importlib``
  are not importable by name: keep sweep functions in the package (see
  ``experiments/_sweep_examples.py``).
* ``fn`` must be **pure**: the cache assumes the result depends only on the
  scene and on the ``version`` string the caller gives. Change ``version``
  whenever ``fn``'s behaviour changes; that invalidates every cached point.
* The cache key is the SHA-256 of the canonical JSON (sorted keys, no spaces)
  of ``{"function": qualified name, "version": version, "scene": scene}``.
  ``1`` and ``1.0`` are different scenes; a tuple and a list are the same.
  Identical scenes in one sweep are computed once.
* Only this process touches the cache (results travel back from workers), so
  workers need no shared disk. Each result is written as soon as it arrives,
  to a temporary file then ``os.replace``-d into place: an interrupted sweep
  keeps every finished point and never leaves a half-written entry. Cache
  files are pickles (``<cache_dir>/<function>/<key>.pkl``) holding the key's
  inputs beside the result; an entry that does not match, or does not load,
  is recomputed. Only load caches you wrote yourself (pickle runs code).
* A point that raises is **never dropped**: it becomes a :class:`PointFailure`
  (its index, scene, exception and traceback text), is logged, is not cached,
  and its value is ``None``; ``raise_on_error=True`` raises
  :class:`SweepError` with all of them once every other point has finished.
  A worker that dies, or a result that cannot be sent back, fails the points
  it held in the same way.
* The progress bar (tqdm) goes to stderr, counts cached points as done, and
  is shown only when stderr is a terminal unless ``progress`` says otherwise.
* A script that sweeps with ``workers > 1`` needs the
  ``if __name__ == "__main__":`` guard (spawned workers import the main
  module). The first parallel sweep also starts multiprocessing's resource
  tracker, one helper process that lives as long as the interpreter: a test
  that checks for leftover processes should start it first
  (``multiprocessing.resource_tracker.ensure_running()``).

Programs take the settings from the command line with
:func:`add_sweep_arguments` and :func:`sweep_options_from_args`::

    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    result = sweep(classify, scenes, version="3", options=sweep_options_from_args(args))
    result.raise_for_errors()
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import importlib
import json
import logging
import math
import multiprocessing
import numbers
import os
import pickle
import sys
import tempfile
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from tqdm import tqdm

__all__ = [
    "DEFAULT_CACHE_DIR",
    "SCHEDULER_ENV",
    "PointFailure",
    "SweepError",
    "SweepOptions",
    "SweepResult",
    "add_sweep_arguments",
    "canonical_json",
    "function_name",
    "scene_key",
    "sweep",
    "sweep_options_from_args",
]

log = logging.getLogger(__name__)

#: Where results are cached unless told otherwise (``/.cache/`` is gitignored).
DEFAULT_CACHE_DIR = Path(__file__).resolve().parent.parent / ".cache" / "sweeps"

#: Environment variable naming a Dask scheduler address to use by default.
SCHEDULER_ENV = "DECAFF_DASK_SCHEDULER"

#: ``scheduler=LOCAL`` runs on this machine even when ``SCHEDULER_ENV`` is set.
LOCAL = "local"

_CACHE_FORMAT = 1

#: Failures written out in full to the log (all are in SweepResult.failures).
_LOGGED_FAILURES = 5

Scene = Mapping[str, Any]


# -- settings ------------------------------------------------------------------


@dataclass(frozen=True)
class SweepOptions:
    """How a sweep runs; ``None`` fields mean "the default".

    ``workers``: processes on this machine (default ``os.cpu_count()``; 1 runs
    in this process). ``cache``: read and write the disk cache.
    ``cache_dir``: default :data:`DEFAULT_CACHE_DIR`. ``scheduler``: a Dask
    scheduler address such as ``"tcp://127.0.0.1:8786"`` (default: the
    ``DECAFF_DASK_SCHEDULER`` environment variable; ``"local"`` ignores it).
    ``progress``: show the bar (default: only when stderr is a terminal).
    ``chunksize``: scenes per task sent to a worker (raise it for many tiny
    points).
    """

    workers: int | None = None
    cache: bool = True
    cache_dir: Path | None = None
    scheduler: str | None = None
    progress: bool | None = None
    chunksize: int = 1

    def __post_init__(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")
        if self.chunksize < 1:
            raise ValueError(f"chunksize must be at least 1, got {self.chunksize}")

    def resolved_workers(self) -> int:
        return self.workers if self.workers is not None else (os.cpu_count() or 1)

    def resolved_cache_dir(self) -> Path:
        return Path(self.cache_dir) if self.cache_dir is not None else DEFAULT_CACHE_DIR

    def resolved_scheduler(self) -> str | None:
        """The Dask scheduler address to use, or ``None`` for this machine."""
        address = self.scheduler
        if address is None:
            address = os.environ.get(SCHEDULER_ENV, "").strip() or None
        if address is None or address == LOCAL:
            return None
        return address

    def resolved_progress(self) -> bool:
        if self.progress is not None:
            return self.progress
        try:
            return sys.stderr.isatty()
        except (AttributeError, ValueError):
            return False


def add_sweep_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add ``--workers --no-cache --cache-dir --scheduler --no-progress`` to ``parser``.

    The values land on ``args.sweep_*`` (so they cannot clash with a
    program's own options); read them with :func:`sweep_options_from_args`.
    Returns ``parser``.
    """
    group = parser.add_argument_group("sweep")
    group.add_argument(
        "--workers",
        dest="sweep_workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="worker processes on this machine (default: all cores; 1 runs in-process)",
    )
    group.add_argument(
        "--no-cache",
        dest="sweep_no_cache",
        action="store_true",
        help="compute every point again and write nothing to the cache",
    )
    group.add_argument(
        "--cache-dir",
        dest="sweep_cache_dir",
        type=Path,
        default=None,
        metavar="DIR",
        help=f"where results are cached (default: {DEFAULT_CACHE_DIR})",
    )
    group.add_argument(
        "--scheduler",
        dest="sweep_scheduler",
        default=None,
        metavar="ADDRESS",
        help=(
            f"Dask scheduler address, e.g. tcp://127.0.0.1:8786 (default: ${SCHEDULER_ENV}; "
            f"'{LOCAL}' runs on this machine)"
        ),
    )
    group.add_argument(
        "--no-progress",
        dest="sweep_no_progress",
        action="store_true",
        help="no progress bar (it is shown only on a terminal anyway)",
    )
    return parser


def sweep_options_from_args(args: argparse.Namespace) -> SweepOptions:
    """The :class:`SweepOptions` given by :func:`add_sweep_arguments`' options."""
    return SweepOptions(
        workers=args.sweep_workers,
        cache=not args.sweep_no_cache,
        cache_dir=args.sweep_cache_dir,
        scheduler=args.sweep_scheduler,
        progress=False if args.sweep_no_progress else None,
    )


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


# -- results -------------------------------------------------------------------


@dataclass(frozen=True)
class PointFailure:
    """One scene whose computation failed: where, what, and the traceback text."""

    index: int
    scene: Scene
    error: str
    traceback: str

    def describe(self) -> str:
        scene = json.dumps(self.scene, sort_keys=True, default=repr)
        return f"scene #{self.index} {scene}: {self.error}\n{self.traceback.rstrip()}"


class SweepError(RuntimeError):
    """Some points of a sweep failed; ``failures`` has each one with its scene."""

    def __init__(self, function: str, failures: Sequence[PointFailure], total: int):
        self.function = function
        self.failures = tuple(failures)
        self.total = total
        details = "\n\n".join(f.describe() for f in self.failures)
        super().__init__(
            f"{len(self.failures)} of {total} points of {function} failed:\n\n{details}"
        )


@dataclass(frozen=True)
class SweepResult(Sequence):
    """The values of a sweep in input order (``None`` where a point failed).

    Indexing and iterating give the values. ``failures`` lists the points
    that failed; ``computed`` and ``cached`` count the scenes computed in
    this run and those found in the cache.
    """

    function: str
    values: list[Any]
    failures: tuple[PointFailure, ...] = ()
    computed: int = 0
    cached: int = 0

    @property
    def ok(self) -> bool:
        return not self.failures

    def raise_for_errors(self) -> None:
        """Raise :class:`SweepError` if any point failed."""
        if self.failures:
            raise SweepError(self.function, self.failures, len(self.values))

    def __len__(self) -> int:
        return len(self.values)

    def __getitem__(self, index):  # type: ignore[override]
        return self.values[index]

    def __iter__(self) -> Iterator[Any]:
        return iter(self.values)


# -- keys ------------------------------------------------------------------------


def canonical_json(value: Any) -> str:
    """The canonical JSON text of ``value`` (sorted keys, no spaces, ASCII).

    Raises ``TypeError`` naming the offending part if ``value`` is not plain
    JSON data (or has a non-str key), ``ValueError`` for NaN or infinity.
    """
    return json.dumps(
        _plain(value, "scene"),
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=True,
        allow_nan=False,
    )


def _plain(value: Any, where: str) -> Any:
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"{where} is {number}: scenes must hold finite numbers")
        return number
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where} has a non-str key {k!r}: scenes are JSON objects")
            out[k] = _plain(v, f"{where}[{k!r}]")
        return out
    if isinstance(value, list | tuple):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise TypeError(f"{where} is a {type(value).__name__} ({value!r}), not plain JSON data")


def function_name(fn: Callable[..., Any]) -> str:
    """``module.qualname`` of ``fn``: the name its cache entries go under.

    For a function of a program run as ``python -m pkg.mod`` the module is
    ``pkg.mod``, not ``__main__``. Lambdas, nested functions and objects
    without a ``__qualname__`` (``functools.partial``) are refused: their
    names are not unique, so cached results could be mixed up.
    """
    qualname = getattr(fn, "__qualname__", None)
    module = getattr(fn, "__module__", None)
    if not callable(fn) or not qualname or not module:
        raise TypeError(
            f"sweep needs a module-level function, got {fn!r}; put fixed parameters in the scene"
        )
    if "<" in qualname:
        raise TypeError(
            f"sweep needs a module-level function, got {qualname!r} from {module}: "
            "lambdas and nested functions have no unique name and cannot be sent to workers"
        )
    if module == "__main__":
        main = sys.modules.get("__main__")
        spec = getattr(main, "__spec__", None)
        if spec is not None and spec.name:
            module = spec.name
        elif getattr(main, "__file__", None):
            module = f"__main__:{Path(main.__file__).stem}"
    return f"{module}.{qualname}"


def scene_key(function: str, version: str, scene: Scene) -> str:
    """The cache key (hex SHA-256) of ``scene`` for ``function`` at ``version``."""
    text = canonical_json({"function": function, "version": version, "scene": scene})
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _check_importable(fn: Callable[..., Any]) -> None:
    """Fail now, not in a worker, if ``fn`` cannot be imported by its name."""
    module_name = fn.__module__
    if module_name == "__main__":
        return  # spawned workers re-run the main module as __mp_main__
    try:
        target: Any = importlib.import_module(module_name)
        for part in fn.__qualname__.split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError) as exc:
        raise TypeError(
            f"{module_name}.{fn.__qualname__} cannot be imported by name ({exc}); "
            "worker processes need a module-level function of an importable module"
        ) from None
    if target is not fn:
        raise TypeError(
            f"{module_name}.{fn.__qualname__} names a different object than the function given"
        )


# -- running one point (in a worker) ---------------------------------------------

# An outcome is (index, True, value) or (index, False, (error, traceback text)).
Outcome = tuple[int, bool, Any]


def _run_batch(items: list[tuple[int, Scene]], fn: Callable[[Scene], Any]) -> list[Outcome]:
    """Run ``fn`` on each ``(index, scene)``; exceptions become outcomes, not raises."""
    out: list[Outcome] = []
    for index, scene in items:
        try:
            out.append((index, True, fn(scene)))
        except Exception as exc:  # noqa: BLE001 - every failure is reported, none dropped
            out.append((index, False, (_describe(exc), traceback.format_exc())))
    return out


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


# -- the cache -------------------------------------------------------------------


@dataclass
class _Cache:
    root: Path
    function: str
    version: str

    def path(self, key: str) -> Path:
        return self.root / self.function / f"{key}.pkl"

    def load(self, key: str, scene_json: str) -> tuple[bool, Any]:
        path = self.path(key)
        try:
            with open(path, "rb") as f:
                entry = pickle.load(f)
        except FileNotFoundError:
            return False, None
        except Exception as exc:  # noqa: BLE001 - a damaged entry is just a miss
            log.warning("sweep cache: ignoring unreadable %s (%s)", path, _describe(exc))
            return False, None
        if not (
            isinstance(entry, dict)
            and entry.get("format") == _CACHE_FORMAT
            and entry.get("function") == self.function
            and entry.get("version") == self.version
            and entry.get("scene") == scene_json
            and "result" in entry
        ):
            log.warning("sweep cache: ignoring %s, it does not match its key", path)
            return False, None
        return True, entry["result"]

    def store(self, key: str, scene_json: str, value: Any) -> None:
        """Write one entry atomically; a failure is logged, never raised."""
        path = self.path(key)
        entry = {
            "format": _CACHE_FORMAT,
            "function": self.function,
            "version": self.version,
            "scene": scene_json,
            "result": value,
        }
        tmp: str | None = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
            with os.fdopen(fd, "wb") as f:
                pickle.dump(entry, f, protocol=pickle.HIGHEST_PROTOCOL)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
            tmp = None
        except Exception as exc:  # noqa: BLE001 - the value is still returned
            log.warning("sweep cache: could not write %s (%s)", path, _describe(exc))
        finally:
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)


# -- the sweep -------------------------------------------------------------------


@dataclass
class _Run:
    """Book-keeping of one sweep: pending work, results, failures, the bar."""

    function: str
    scenes: list[Scene]
    cache: _Cache | None
    bar: Any
    # key -> indices of the scenes with that key (identical scenes run once)
    holders: dict[str, list[int]] = field(default_factory=dict)
    keys: list[str] = field(default_factory=list)
    scene_json: list[str] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)
    failures: dict[int, PointFailure] = field(default_factory=dict)
    computed: int = 0

    def finish(self, index: int, ok: bool, payload: Any) -> None:
        """Record the outcome of the first scene with a key, for every scene with it."""
        key = self.keys[index]
        indices = self.holders[key]
        if ok:
            self.computed += 1
            for i in indices:
                self.values[i] = payload
            if self.cache is not None:
                self.cache.store(key, self.scene_json[index], payload)
        else:
            error, tb = payload
            for i in indices:
                self.failures[i] = PointFailure(i, self.scenes[i], error, tb)
            log.debug("sweep %s: scene #%d failed: %s", self.function, index, error)
            self.bar.set_postfix(failed=len(self.failures), refresh=False)
        self.bar.update(len(indices))

    def fail_batch(self, items: list[tuple[int, Scene]], exc: BaseException) -> None:
        """A whole task failed outside ``fn`` (dead worker, unpicklable result...)."""
        # No traceback of our own frames: one exception object can be raised
        # for many futures, and each raise would add frames to it.
        tb = "".join(traceback.format_exception(type(exc), exc, None))
        hint = " (in the sweep machinery, not in the function)"
        if isinstance(exc, BrokenProcessPool):
            hint = (
                " (a worker process died or could not start; a script that runs a sweep"
                ' needs the `if __name__ == "__main__":` guard)'
            )
        for index, _ in items:
            self.finish(index, False, (f"{_describe(exc)}{hint}", tb))


def sweep(
    fn: Callable[[Scene], Any],
    scenes: Iterable[Scene],
    *,
    version: str,
    options: SweepOptions | None = None,
    workers: int | None = None,
    cache: bool | None = None,
    cache_dir: str | os.PathLike[str] | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    chunksize: int | None = None,
    raise_on_error: bool = False,
    desc: str | None = None,
) -> SweepResult:
    """``[fn(scene) for scene in scenes]``, in parallel, cached, failures collected.

    ``version`` is the caller's version of ``fn``'s behaviour (part of every
    cache key). The settings come from ``options`` (default
    :class:`SweepOptions()`); each keyword given here that is not ``None``
    overrides the field of the same name. ``raise_on_error`` raises
    :class:`SweepError` after all points have run if any failed; otherwise
    failures are logged and listed in :attr:`SweepResult.failures`. ``desc``
    labels the progress bar (default: the function's name).
    """
    if not isinstance(version, str):
        raise TypeError(f"version must be a str, got {type(version).__name__}")
    overrides = {
        "workers": workers,
        "cache": cache,
        "cache_dir": None if cache_dir is None else Path(cache_dir),
        "scheduler": scheduler,
        "progress": progress,
        "chunksize": chunksize,
    }
    opts = replace(
        options or SweepOptions(), **{k: v for k, v in overrides.items() if v is not None}
    )
    name = function_name(fn)
    scene_list = list(scenes)
    for i, scene in enumerate(scene_list):
        if not isinstance(scene, Mapping):
            raise TypeError(f"scene #{i} is a {type(scene).__name__}, not a dict")

    store = _Cache(opts.resolved_cache_dir(), name, version) if opts.cache else None
    address = opts.resolved_scheduler()
    n = len(scene_list)
    bar = tqdm(
        total=n,
        desc=desc or name.rsplit(".", 1)[-1],
        unit="pt",
        file=sys.stderr,
        disable=not opts.resolved_progress(),
        dynamic_ncols=True,
    )
    run = _Run(name, scene_list, store, bar, values=[None] * n)
    cached = 0
    todo: list[tuple[int, Scene]] = []
    try:
        for i, scene in enumerate(scene_list):
            try:
                scene_json = canonical_json(scene)
            except (TypeError, ValueError) as exc:
                raise type(exc)(f"scene #{i}: {exc}") from None
            key = scene_key(name, version, scene)
            run.keys.append(key)
            run.scene_json.append(scene_json)
            if key in run.holders:  # same scene again: filled in with the first
                run.holders[key].append(i)
                continue
            run.holders[key] = [i]
            if store is not None:
                hit, value = store.load(key, scene_json)
                if hit:
                    run.values[i] = value
                    cached += 1
                    continue
            todo.append((i, scene))
        # duplicates of cached scenes take the cached value
        for indices in run.holders.values():
            for i in indices[1:]:
                run.values[i] = run.values[indices[0]]
        bar.update(n - sum(len(run.holders[run.keys[i]]) for i, _ in todo))

        if todo:
            batches = [todo[j : j + opts.chunksize] for j in range(0, len(todo), opts.chunksize)]
            if address is not None:
                _check_importable(fn)
                _run_on_dask(address, fn, batches, run)
            elif opts.resolved_workers() == 1:
                for batch in batches:
                    for outcome in _run_batch(batch, fn):
                        run.finish(*outcome)
            else:
                _check_importable(fn)
                _run_on_pool(min(opts.resolved_workers(), len(batches)), fn, batches, run)
    finally:
        bar.close()

    failures = tuple(run.failures[i] for i in sorted(run.failures))
    result = SweepResult(name, run.values, failures, computed=run.computed, cached=cached)
    if failures:
        if raise_on_error:
            result.raise_for_errors()
        shown = "\n\n".join(f.describe() for f in failures[:_LOGGED_FAILURES])
        more = len(failures) - _LOGGED_FAILURES
        tail = f"\n\n... and {more} more (SweepResult.failures has them all)" if more > 0 else ""
        log.error("%d of %d points of %s failed:\n\n%s%s", len(failures), n, name, shown, tail)
    return result


def _run_on_pool(
    workers: int, fn: Callable[[Scene], Any], batches: list[list[tuple[int, Scene]]], run: _Run
) -> None:
    # spawn, not fork: the parent may hold threads (tqdm's monitor, a Dask
    # client, the caller's), and it is the rule the cluster path needs anyway.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        pending: dict[Future, list[tuple[int, Scene]]] = {}
        try:
            for batch in batches:
                pending[pool.submit(_run_batch, batch, fn)] = batch
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    batch = pending.pop(future)
                    try:
                        outcomes = future.result()
                    except Exception as exc:  # noqa: BLE001 - reported per scene
                        run.fail_batch(batch, exc)
                    else:
                        for outcome in outcomes:
                            run.finish(*outcome)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _run_on_dask(
    address: str, fn: Callable[[Scene], Any], batches: list[list[tuple[int, Scene]]], run: _Run
) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise RuntimeError(
            f"a Dask scheduler was given ({address}) but distributed is not installed: "
            "pip install dask distributed (the project's 'experiments' extra)"
        ) from exc
    with Client(address, set_as_default=False, timeout="30s") as client:
        futures = client.map(_run_batch, batches, fn=fn, pure=False)
        batch_of = {future.key: batch for future, batch in zip(futures, batches, strict=True)}
        try:
            for future in as_completed(futures, loop=client.loop):
                batch = batch_of[future.key]
                try:
                    outcomes = future.result()
                except Exception as exc:  # noqa: BLE001 - reported per scene
                    run.fail_batch(batch, exc)
                else:
                    for outcome in outcomes:
                        run.finish(*outcome)
        except BaseException:
            client.cancel(futures)
            raise
