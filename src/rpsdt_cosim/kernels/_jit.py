"""numba's ``njit``, applied on a kernel's first call, or nothing where numba is missing (the callers then
take their numpy path).

numba is imported when the first kernel runs, not when the package is: a command that calls no kernel
(``validate``, ``inspect``) does not pay its ~1 s import and ~60 MB.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_available = importlib.util.find_spec("numba") is not None
_enabled = _available and os.environ.get("RPSDT_COSIM_KERNELS", "1") != "0"
_cache_ready = False
# Kernels another process is compiling into the cache (kernels/warmup.py), and how to wait for it.
_compiled_elsewhere: set[str] = set()
_wait_for_elsewhere: Callable[[], None] | None = None


def sources_digest(folder: Path = Path(__file__).parent) -> str:
    """A digest of every kernel module's source. A compiled kernel holds the kernels it calls from other
    files, and numba's cache checks only the kernel's own file: edit ``overlap.py`` alone and a cached
    ``deflected_probe`` would keep the old code. The cache lives in a folder named by this digest instead."""
    digest = hashlib.sha256()
    for path in sorted(folder.glob("*.py")):
        if path.name == "warmup.py":  # no kernel in it: editing it keeps the cache
            continue
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the compiled kernels are cached: ``numba-<digest>`` under ``NUMBA_CACHE_DIR`` if set, else under
    this package's ``__pycache__``, else (not writable) under ``~/.cache/rpsdt-cosim``."""
    name = f"numba-{sources_digest()}"
    given = os.environ.get("NUMBA_CACHE_DIR")
    bases = [Path(given)] if given else [Path(__file__).parent / "__pycache__", Path.home() / ".cache" / "rpsdt-cosim"]
    for base in bases:
        folder = base / name
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            return folder
    return Path(given) if given else Path.home() / ".cache" / "rpsdt-cosim" / name


def wait_before_compiling(keys: set[str], wait: Callable[[], None]) -> None:
    """Before compiling any of ``keys`` (``module:function``), call ``wait`` once: another process is
    compiling them into the cache, and loading them from there afterwards costs almost nothing."""
    global _wait_for_elsewhere
    _compiled_elsewhere.clear()
    _compiled_elsewhere.update(keys)
    _wait_for_elsewhere = wait


def _await_elsewhere(key: str) -> None:
    global _wait_for_elsewhere
    if key in _compiled_elsewhere and _wait_for_elsewhere is not None:
        wait, _wait_for_elsewhere = _wait_for_elsewhere, None
        _compiled_elsewhere.clear()
        wait()


def _use_cache_dir(numba: Any) -> None:
    global _cache_ready
    if not _cache_ready:
        numba.config.CACHE_DIR = str(cache_dir())
        _cache_ready = True


class _LazyKernel:
    """A function compiled with ``numba.njit(cache=True, nogil=True)`` on its first call (no fastmath:
    IEEE order kept, so results match numpy's elementwise ops)."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self._fn = fn
        self._compiled: Callable[..., Any] | None = None
        functools.update_wrapper(self, fn)

    def compiled(self) -> Callable[..., Any]:
        if self._compiled is None:
            import numba

            _use_cache_dir(numba)
            # The kernels this one calls (the globals its code names) must be numba's own dispatchers
            # when numba compiles it.
            module_globals = self._fn.__globals__
            for name in self._fn.__code__.co_names:
                value = module_globals.get(name)
                if isinstance(value, _LazyKernel) and value is not self:
                    module_globals[name] = value.compiled()
            _await_elsewhere(f"{self._fn.__module__}:{self._fn.__name__}")
            self._compiled = numba.njit(cache=True, nogil=True)(self._fn)
        return self._compiled

    def __call__(self, *args: Any) -> Any:
        return self.compiled()(*args)


def njit(fn: F) -> F:
    """The kernel ``fn``, compiled by numba on its first call; ``fn`` itself where numba is missing."""
    if not _available:
        return fn
    return cast(F, _LazyKernel(fn))


def enabled() -> bool:
    """Whether the callers use the compiled kernels (else their numpy reference paths)."""
    return _enabled


def set_enabled(on: bool) -> bool:
    """Switch the kernels on or off (tests compare both paths); returns the previous setting."""
    global _enabled
    previous = _enabled
    _enabled = bool(on) and _available
    return previous
