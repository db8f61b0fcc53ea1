"""Compiled kernels for the emulated pseudostep's inner loops (numba, ``cache=True``).

Each kernel has a numpy reference next to its caller; the kernels are used when :func:`enabled` says so
(numba importable and ``RPSDT_COSIM_KERNELS`` not ``0``), and the tests hold the two paths together.
Why numba: the loops stay Python-readable beside their numpy references, need no ABI glue or second build
step, and compile once per machine into ``__pycache__/numba-<digest of every kernel source>`` (a compiled
kernel holds the kernels it calls, which numba's own cache check does not see). The first run on a machine
pays the compile, tens of seconds of CPU; README "Speed" has the measured cost.
"""

from rpsdt_cosim.kernels._jit import enabled, njit, set_enabled

__all__ = ["enabled", "njit", "set_enabled"]
