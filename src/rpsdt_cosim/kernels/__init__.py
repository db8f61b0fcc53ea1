"""Compiled kernels for the emulated pseudostep's inner loops (numba, ``cache=True``).

Each kernel has a numpy reference next to its caller; the kernels are used when :func:`enabled` says so
(numba importable and ``RPSDT_COSIM_KERNELS`` not ``0``), and the tests hold the two paths together.
Why numba: the loops stay Python-readable beside their numpy references, need no ABI glue or second build
step, and compile once per machine into ``__pycache__`` (the first run pays a few seconds; see README "Speed").
"""

from rpsdt_cosim.kernels._jit import enabled, njit, set_enabled

__all__ = ["enabled", "njit", "set_enabled"]
