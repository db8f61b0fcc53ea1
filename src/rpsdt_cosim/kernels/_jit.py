"""numba's ``njit``, applied on a kernel's first call, or nothing where numba is missing (the callers then
take their numpy path).

numba is imported when the first kernel runs, not when the package is: a command that calls no kernel
(``validate``, ``inspect``) does not pay its ~1 s import and ~60 MB.
"""

from __future__ import annotations

import functools
import importlib.util
import os
from collections.abc import Callable
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_available = importlib.util.find_spec("numba") is not None
_enabled = _available and os.environ.get("RPSDT_COSIM_KERNELS", "1") != "0"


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

            # The kernels this one calls (the globals its code names) must be numba's own dispatchers
            # when numba compiles it.
            module_globals = self._fn.__globals__
            for name in self._fn.__code__.co_names:
                value = module_globals.get(name)
                if isinstance(value, _LazyKernel) and value is not self:
                    module_globals[name] = value.compiled()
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
