"""The one-pair closed forms of ``kernels.contact_forms`` (the fused AAR solve's geometry) against the
vectorised numpy forms of ``geometry.closed_forms`` they port: the same bits, since each number is formed
with numpy's operations in numpy's order (numba without fastmath keeps IEEE semantics).

The sphere-polytope form (``overlap.sphere_convex_one``) and the cylinder-polytope proof
(``overlap.cylinder_apart_one``) are held to their references in test_kernels.py, through the batched
kernels that now loop over them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from rpsdt_cosim import kernels
from rpsdt_cosim.geometry.closed_forms import cylinder_sphere, sphere_cylinder, sphere_sphere
from rpsdt_cosim.kernels.contact_forms import cylinder_sphere_one, sphere_cylinder_one, sphere_sphere_one

pytestmark = pytest.mark.skipif(not kernels.enabled(), reason="numba is not importable or RPSDT_COSIM_KERNELS=0")

N = 6000


def _rows(fn: Callable[..., None], *args: np.ndarray) -> tuple[np.ndarray, ...]:
    """``fn`` pair by pair, its ``out`` rows split as the numpy forms return them."""
    out = np.empty((len(args[0]), 10))
    row = np.empty(10)
    for k in range(len(args[0])):
        fn(*(a[k] for a in args), row)
        out[k] = row
    return out[:, 0], out[:, 1:4], out[:, 4:7], out[:, 7:10]


def _assert_same(fast: tuple[np.ndarray, ...], ref: tuple[np.ndarray, ...]) -> None:
    for a, b in zip(fast, ref, strict=True):
        assert np.array_equal(a, b)


def _cylinders(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Spheres inside (through the side and through a cap), beside, beyond a cap and past a rim of unit-axis
    cylinders; a few exactly on the axis (the perpendicular's fallback, both of its branches)."""
    axis = rng.normal(size=(N, 3))
    axis[:20] = [1.0, 0.0, 0.0]  # |axis_x| >= 0.9: the perpendicular from y
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    ac = rng.normal(0.0, 0.1, (N, 3))
    cyl_r, half = rng.uniform(0.005, 0.03, N), rng.uniform(0.005, 0.05, N)
    perp = np.cross(axis, rng.normal(size=(N, 3)))
    perp /= np.linalg.norm(perp, axis=1)[:, None]
    z = rng.uniform(-1.6, 1.6, N) * half
    rho = rng.uniform(0.0, 1.6, N) * cyl_r
    rho[:40] = 0.0  # on the axis
    centre = ac + z[:, None] * axis + rho[:, None] * perp
    centre[20:40] = ac[20:40]  # exactly at the centre: the radial part is exactly zero
    radius = rng.uniform(0.001, 0.02, N)
    return centre, radius, ac, axis, cyl_r, half


def test_sphere_cylinder_kernel_gives_the_reference_bits() -> None:
    centre, radius, ac, axis, cyl_r, half = _cylinders(np.random.default_rng(21))
    ref = sphere_cylinder(centre, radius, ac, axis, cyl_r, half)
    _assert_same(_rows(sphere_cylinder_one, centre, radius, ac, axis, cyl_r, half), ref)
    # On the axis (rows 0-40) the normal is still a unit vector across it (the perpendicular's fallback).
    on = slice(0, 40)
    np.testing.assert_allclose(np.linalg.norm(ref[1][on], axis=1), 1.0, rtol=0.0, atol=1e-15)
    assert 0.1 * N < int(np.count_nonzero(ref[0] < 0.0)) < 0.9 * N


def test_cylinder_sphere_kernel_gives_the_reference_bits() -> None:
    centre, radius, ac, axis, cyl_r, half = _cylinders(np.random.default_rng(22))
    ref = cylinder_sphere(ac, axis, cyl_r, half, centre, radius)
    _assert_same(_rows(cylinder_sphere_one, ac, axis, cyl_r, half, centre, radius), ref)
    assert 0.1 * N < int(np.count_nonzero(ref[0] < 0.0)) < 0.9 * N


def test_sphere_sphere_kernel_gives_the_reference_bits() -> None:
    rng = np.random.default_rng(23)
    c, cb = rng.normal(0.0, 0.02, (N, 3)), rng.normal(0.0, 0.02, (N, 3))
    cb[:10] = c[:10]  # concentric: the +x normal
    r, rb = rng.uniform(0.001, 0.02, N), rng.uniform(0.001, 0.02, N)
    ref = sphere_sphere(c, r, cb, rb)
    _assert_same(_rows(sphere_sphere_one, c, r, cb, rb), ref)
    assert np.array_equal(ref[1][:10], np.tile([1.0, 0.0, 0.0], (10, 1)))
    assert 0.1 * N < int(np.count_nonzero(ref[0] < 0.0)) < 0.9 * N
