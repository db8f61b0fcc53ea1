"""numba's ``njit`` when it can be used, else a no-op decorator (the callers then take their numpy path)."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_numba: Any
try:
    import numba as _numba
except ImportError:  # pragma: no cover - numba is a dependency; this keeps a broken install usable
    _numba = None

_enabled = _numba is not None and os.environ.get("RPSDT_COSIM_KERNELS", "1") != "0"


def njit(fn: F) -> F:
    """``numba.njit(cache=True)`` (no fastmath: IEEE order kept, so results match numpy's elementwise ops)."""
    if _numba is None:
        return fn
    compiled: F = _numba.njit(cache=True, nogil=True)(fn)  # a Dispatcher, called as fn is
    return compiled


def enabled() -> bool:
    """Whether the callers use the compiled kernels (else their numpy reference paths)."""
    return _enabled


def set_enabled(on: bool) -> bool:
    """Switch the kernels on or off (tests compare both paths); returns the previous setting."""
    global _enabled
    previous = _enabled
    _enabled = bool(on) and _numba is not None
    return previous
