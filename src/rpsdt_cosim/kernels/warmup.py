"""The first run's kernel compile shared with a second process, so a cold start costs less wall time.

numba compiles a kernel on its first call, in the calling process, one kernel after another: on an empty
cache the AAR spends ~30 s of its first run compiling (``benchmarks/kernel_compile.py``). The kernels an
emulated specimen needs, and the argument types they are called with, are known ahead: ``signatures.json``
beside this module lists them per specimen kind with each one's measured compile time (written by
``tools/kernel_signatures.py``; ``tests/kernels/test_warmup.py`` fails when a run compiles one it does not
list), in the order a run first calls them. :func:`start` hands a share of them (:func:`worker_share`) to a
worker process that compiles them into the shared cache (``numba.Dispatcher.compile`` with the listed
signature, which saves to the cache as a first call does); this process goes on with its run and compiles the
rest lazily, as always. Should it call a kernel the worker holds before the worker is done, it waits for the
worker, then loads that kernel from the cache. A worker that fails changes nothing: the kernel is compiled
lazily here.

The worker holds a lock file for as long as it compiles, so a second run started meanwhile waits on the same
worker instead of starting another; a marker file says the specimen's kernels are in the cache and no worker
is needed. Both live in the cache folder, which is named by the kernels' sources, so an edited kernel starts
afresh.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rpsdt_cosim.kernels import _jit

SIGNATURES = Path(__file__).with_name("signatures.json")


@dataclass(frozen=True)
class KernelPlan:
    """One kernel called from Python: ``module:function``, its argument types (numba reprs), compile s."""

    key: str
    signatures: tuple[str, ...]
    compile_s: float


@contextlib.contextmanager
def recorded_calls() -> Iterator[dict[str, Any]]:
    """While open, note each kernel called from Python: the CPU seconds of its first call (its compile on
    an empty cache) and, on leaving, the signatures it was compiled for, as rows of ``signatures.json``."""
    seen: dict[str, Any] = {}
    call = _jit._LazyKernel.__call__

    def noting(kernel: _jit._LazyKernel, *args: Any) -> Any:
        key = f"{kernel._fn.__module__}:{kernel._fn.__name__}"
        if key in seen:
            return call(kernel, *args)
        started = time.process_time()
        result = call(kernel, *args)
        seen[key] = {"kernel": key, "compile_s": round(time.process_time() - started, 2), "object": kernel}
        return result

    rows: dict[str, Any] = {}
    _jit._LazyKernel.__call__ = noting  # type: ignore[method-assign, assignment]
    try:
        yield rows
    finally:
        _jit._LazyKernel.__call__ = call  # type: ignore[method-assign]
        for key, row in seen.items():
            dispatcher = row.pop("object").compiled()
            rows[key] = {**row, "signatures": sorted(repr(tuple(sig)) for sig in dispatcher.signatures)}


def plans(path: Path = SIGNATURES) -> dict[str, list[KernelPlan]]:
    """The stored kernels per specimen kind, in the order a run first calls them."""
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return {kind: [KernelPlan(k["kernel"], tuple(k["signatures"]), float(k["compile_s"])) for k in rows]
            for kind, rows in stored.items()}


def compile_wall_s(kernels: list[KernelPlan], share: set[str]) -> float:
    """The compile's wall time when the worker takes ``share`` of ``kernels`` (in first-call order): this
    process compiles its kernels as it first calls them, and at the first of the worker's it waits for
    the whole worker (started at the same time), then goes on with its own."""
    before = after = worker = 0.0
    reached = False
    for p in kernels:
        if p.key in share:
            worker += p.compile_s
            reached = True
        elif reached:
            after += p.compile_s
        else:
            before += p.compile_s
    return max(before, worker) + after


def worker_share(kernels: list[KernelPlan]) -> list[KernelPlan]:
    """The kernels the worker compiles: those after a split of the first-call order, this process compiling
    those before it, at the split with the shortest :func:`compile_wall_s` (the earliest on a tie: the
    larger share, as the run also simulates between its first calls). The worker takes the whole rest, as
    any part of it left to this process is compiled only after the wait. A share by compile time alone
    would hand the worker the first-called plan kernel and leave this process idle."""
    def wall(split: int) -> float:
        return compile_wall_s(kernels, {p.key for p in kernels[split:]})

    return kernels[min(range(len(kernels) + 1), key=wall):]


def _paths(kind: str) -> tuple[Path, Path]:
    folder = _jit.cache_dir()
    return folder / f"warm-{kind}.lock", folder / f"warm-{kind}.done"


#: How long a run waits for a worker before it compiles the worker's kernels itself (s): far more than the
#: longest compile measured (the AAR's row solve, ~30 s of CPU on a loaded 2-core machine).
WAIT_LIMIT_S = 600.0


def _wait_on(lock_path: Path, worker: subprocess.Popen[bytes] | None) -> Callable[[], None]:
    """A call that returns once the worker has ended (its lock released) or after ``WAIT_LIMIT_S``."""

    def wait() -> None:
        deadline = time.monotonic() + WAIT_LIMIT_S
        if worker is not None:
            with contextlib.suppress(subprocess.TimeoutExpired):
                worker.wait(timeout=WAIT_LIMIT_S)
        while _lock_state(lock_path) == "held" and time.monotonic() < deadline:  # a worker of another run
            time.sleep(0.2)

    return wait


def start(kind: str, cpus: int | None = None) -> bool:
    """Start a worker compiling ``kind``'s longest kernels unless they are cached; True if one works for us.

    Nothing happens where numba is missing or switched off, on one CPU, for a kind not listed, or with
    ``RPSDT_COSIM_WARMUP=0`` in the environment.
    """
    cpus = os.cpu_count() if cpus is None else cpus
    kernels = plans().get(kind)
    if not _jit.enabled() or not kernels or (cpus or 1) < 2 or os.environ.get("RPSDT_COSIM_WARMUP") == "0":
        return False
    lock_path, done_path = _paths(kind)
    if done_path.exists():
        return False
    share = worker_share(kernels)
    worker: subprocess.Popen[bytes] | None = None
    state = _lock_state(lock_path)
    if state == "unusable":
        return False
    if state == "free":
        try:
            worker = subprocess.Popen([sys.executable, "-m", __name__, kind, *(p.key for p in share)],
                                      stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, start_new_session=True)
        except OSError:
            return False
    _jit.wait_before_compiling({p.key for p in share}, _wait_on(lock_path, worker))
    return True


def _lock_state(lock_path: Path) -> str:
    """``"free"``, ``"held"`` (a worker compiles) or ``"unusable"`` (no flock here, or no lock file)."""
    try:
        import fcntl
    except ImportError:  # no flock (Windows): no worker
        return "unusable"
    try:
        with open(lock_path, "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return "free"
    except BlockingIOError:
        return "held"
    except OSError:
        return "unusable"


def compile_listed(kind: str, keys: list[str]) -> int:
    """The worker: compile ``keys`` of ``kind`` with their stored signatures into the cache; 0 if all went."""
    import fcntl
    import importlib

    from numba import types

    by_key = {p.key: p for p in plans().get(kind, [])}
    names: dict[str, Any] = {name: getattr(types, name) for name in dir(types)}
    lock_path, done_path = _paths(kind)
    failed = 0
    with open(lock_path, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if done_path.exists():
            return 0
        for key in keys:
            module, name = key.split(":")
            try:
                kernel = getattr(importlib.import_module(module), name)
                dispatcher = kernel.compiled()
                for signature in by_key[key].signatures:
                    dispatcher.compile(tuple(eval(signature, {"__builtins__": {}}, names)))
            except Exception:  # the run compiles this kernel itself then
                failed += 1
        if not failed:
            done_path.touch()
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(compile_listed(sys.argv[1], sys.argv[2:]))
