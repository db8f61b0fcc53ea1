"""Closed forms of :mod:`rpsdt_cosim.geometry.closed_forms` for one element pair, as compiled kernels.

The fused probe-drogue solve (:mod:`.deflected_probe`) meets its element pairs one at a time; these are
the vectorised numpy forms written out for one pair, each number formed with numpy's operations in
numpy's order: ``einsum("ki,ki->k")`` sums a 3-vector dot as ``(p0 + p2) + p1`` (:func:`.overlap.dot3`),
``np.linalg.norm(..., axis=1)`` as ``(s0 + s1) + s2``. tests/kernels/test_contact_forms.py holds them to
the reference's bits. Each writes ``out`` = (signed distance, unit normal a -> b (3), witness point on a
(3), on b (3)); the sphere-polytope form is :func:`.overlap.sphere_convex_one`.
"""

from __future__ import annotations

import math

import numpy as np

from rpsdt_cosim.kernels._jit import njit
from rpsdt_cosim.kernels.overlap import dot3


@njit
def norm3(x0: float, x1: float, x2: float) -> float:
    """``np.linalg.norm`` of a 3-vector row, in its order."""
    return math.sqrt((x0 * x0 + x1 * x1) + x2 * x2)


@njit
def sphere_cylinder_one(c: np.ndarray, r: float, ac: np.ndarray, ax: np.ndarray, cyl_r: float, half: float,
                        out: np.ndarray) -> None:
    """:func:`rpsdt_cosim.geometry.closed_forms.sphere_cylinder` of one sphere (centre ``c``, radius ``r``) and
    one solid cylinder (centre ``ac``, unit axis ``ax``, radius, half-length)."""
    d0, d1, d2 = c[0] - ac[0], c[1] - ac[1], c[2] - ac[2]
    z = dot3(d0, d1, d2, ax[0], ax[1], ax[2])
    w0, w1, w2 = d0 - z * ax[0], d1 - z * ax[1], d2 - z * ax[2]
    rho = norm3(w0, w1, w2)
    if rho > 0.0:
        h0, h1, h2 = w0 / rho, w1 / rho, w2 / rho
    else:  # on the axis: the cylinder's own perpendicular, ax x (x or y), as np.cross forms it
        b0, b1 = (1.0, 0.0) if abs(ax[0]) < 0.9 else (0.0, 1.0)
        p0, p1, p2 = ax[1] * 0.0 - ax[2] * b1, ax[2] * b0 - ax[0] * 0.0, ax[0] * b1 - ax[1] * b0
        pn = norm3(p0, p1, p2)
        h0, h1, h2 = p0 / pn, p1 / pn, p2 / pn
    inside = rho <= cyl_r and abs(z) <= half
    side_gap, cap_gap = cyl_r - rho, half - abs(z)
    if side_gap < cap_gap:
        o0, o1, o2 = h0, h1, h2
    elif z >= 0.0:
        o0, o1, o2 = ax[0], ax[1], ax[2]
    else:
        o0, o1, o2 = -ax[0], -ax[1], -ax[2]
    s_in = -min(side_gap, cap_gap)
    if rho <= cyl_r:
        q0, q1, q2 = w0, w1, w2
    else:
        q0, q1, q2 = cyl_r * h0, cyl_r * h1, cyl_r * h2
    zc = min(max(z, -half), half)
    q0, q1, q2 = (ac[0] + zc * ax[0]) + q0, (ac[1] + zc * ax[1]) + q1, (ac[2] + zc * ax[2]) + q2
    g0, g1, g2 = q0 - c[0], q1 - c[1], q2 - c[2]
    dist = norm3(g0, g1, g2)
    if inside:
        n0, n1, n2 = -o0, -o1, -o2
        q0, q1, q2 = c[0] - s_in * o0, c[1] - s_in * o1, c[2] - s_in * o2
        out[0] = s_in - r
    else:
        n0, n1, n2 = g0 / dist, g1 / dist, g2 / dist
        out[0] = dist - r
    out[1], out[2], out[3] = n0, n1, n2
    out[4], out[5], out[6] = c[0] + r * n0, c[1] + r * n1, c[2] + r * n2
    out[7], out[8], out[9] = q0, q1, q2


@njit
def sphere_sphere_one(c: np.ndarray, r: float, cb: np.ndarray, rb: float, out: np.ndarray) -> None:
    """:func:`rpsdt_cosim.geometry.closed_forms.sphere_sphere` of one pair (concentric: the normal is +x)."""
    d0, d1, d2 = cb[0] - c[0], cb[1] - c[1], cb[2] - c[2]
    dist = norm3(d0, d1, d2)
    if dist > 0.0:
        n0, n1, n2 = d0 / dist, d1 / dist, d2 / dist
    else:
        n0, n1, n2 = 1.0, 0.0, 0.0
    out[0] = (dist - r) - rb
    out[1], out[2], out[3] = n0, n1, n2
    out[4], out[5], out[6] = c[0] + r * n0, c[1] + r * n1, c[2] + r * n2
    out[7], out[8], out[9] = cb[0] - rb * n0, cb[1] - rb * n1, cb[2] - rb * n2


@njit
def cylinder_sphere_one(ac: np.ndarray, ax: np.ndarray, cyl_r: float, half: float, c: np.ndarray, r: float,
                        out: np.ndarray) -> None:
    """:func:`rpsdt_cosim.geometry.closed_forms.cylinder_sphere`: :func:`sphere_cylinder_one` seen from the
    cylinder (a shaft against a latch roller); normal cylinder -> sphere, witnesses (cylinder's, sphere's)."""
    sphere_cylinder_one(c, r, ac, ax, cyl_r, half, out)
    for i in range(3):
        out[1 + i] = -out[1 + i]
        out[4 + i], out[7 + i] = out[7 + i], out[4 + i]
