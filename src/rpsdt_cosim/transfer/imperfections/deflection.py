"""Fewer passes for the deflection's fixed point ``w = G(w)`` over a motion's wrench history.

Each cycle of a motion is deflected by the wrench of the cycle before; ``G`` loads the specimens along the
motion deflected by the trial wrenches ``w`` (m, 6) and returns the wrenches that result, shifted by one
row (row 0 is the wrench before the motion). ``G`` is causal: row ``k + 1`` of ``G(w)`` depends on rows
``<= k`` of ``w``, mostly on row ``k``, through a gain ``M`` (6, 6): the specimen's stiffness times the
robot's compliance (~2e-3 on the drop test, nearly rank one: the ball's axis). Plain (Jacobi) passes
``w <- G(w)`` cut the error by ``|M|`` each; the error of a pass is the previous one a row later, times ``M``.

:class:`CausalSecant` steps instead by Newton on the model ``G(w + d) = G(w) + S M d`` (``S``: one row
later), solving ``d = r + S M d`` for the residual ``r = G(w) - w`` row after row (:func:`causal_solve`).
``M`` is the secant of the first two passes of a motion (the change of ``G`` at row ``k + 1`` against the
trial's at row ``k``, least squares over the rows), carried to the next motion for its first step. The
rest of ``G`` -- the specimens' memory (creep, friction, hysteresis anchors), two robots -- is left to
Anderson mixing (type II) of the last ``depth`` Newton steps. None of it changes the test that ends the
passes (``max |G(w) - w| <= tol``, in the caller): the answer is the same fixed point to the same
tolerance. The laws behind ``G`` are only piecewise smooth (branches, contact onset, stick-slip): a step
after which the residual grew drops the gain and the history, and plain passes go on.
"""

from __future__ import annotations

import numpy as np

from rpsdt_cosim import kernels
from rpsdt_cosim.kernels.deflection import causal_rows

Vector = np.ndarray

#: A gain at least this large (spectral norm) is not trusted: the series of the Newton step would not shrink.
_GAIN_LIMIT = 0.5
#: Singular values of the secant's trial differences below this fraction of the largest are not fitted:
#: the directions the trials hardly differ in carry only rounding.
_SECANT_RCOND = 1e-4


def causal_solve(residual: Vector, gain: Vector) -> Vector:
    """``d`` (m, 6) with ``d[0] = r[0]``, ``d[k + 1] = r[k + 1] + gain @ d[k]``: row by row in a kernel, or
    (numpy) the series ``sum (S M)^j r``, exact after m terms, summed until a term is below 1e-16 of ``r``."""
    if kernels.enabled():
        out: Vector = causal_rows(np.ascontiguousarray(residual, dtype=float), np.ascontiguousarray(gain))
        return out
    d: Vector = residual.copy()
    term: Vector = residual
    scale = float(np.max(np.abs(residual), initial=0.0))
    for _ in range(residual.shape[0] - 1):
        shifted = np.zeros_like(term)
        shifted[1:] = term[:-1] @ gain.T
        term = shifted
        d += term
        if float(np.max(np.abs(term), initial=0.0)) <= 1e-16 * scale:
            break
    return d


class CausalSecant:
    """The next trial of ``w = G(w)`` after each pass of a motion (see the module docstring)."""

    def __init__(self, gain: Vector | None = None, depth: int = 2) -> None:
        self.gain = np.zeros((6, 6)) if gain is None else np.array(gain, dtype=float)
        self.depth = depth
        self._prev: tuple[Vector, Vector, float] | None = None
        self._fitted = False
        self._w: list[Vector] = []
        self._f: list[Vector] = []

    def next(self, w: Vector, g: Vector, residual_norm: float) -> Vector:
        """The trial after ``g = G(w)`` (``residual_norm = max |g - w|``)."""
        prev, self._prev = self._prev, (w, g, residual_norm)
        if prev is not None:
            w0, g0, r0 = prev
            if residual_norm >= r0:  # the model went astray (a branch of a law switched): plain passes
                self.gain = np.zeros((6, 6))
                self._w, self._f = [], []
                return g
            if not self._fitted:  # the first two passes differ most: the best-conditioned secant
                self._fit(w - w0, g - g0)
                self._fitted = True
        h: Vector = w + causal_solve(g - w, self.gain)
        if self.depth <= 0:
            return h
        # Anderson (type II) over the Newton steps w -> h: the combination whose steps cancel best.
        self._w.append(w.ravel())
        self._f.append((h - w).ravel())
        if len(self._f) > self.depth + 1:
            del self._w[0], self._f[0]
        if len(self._f) == 1:
            return h
        F, W = np.array(self._f), np.array(self._w)
        dF, dW = np.diff(F, axis=0).T, np.diff(W, axis=0).T
        gamma = np.linalg.lstsq(dF, F[-1], rcond=1e-10)[0]
        out: Vector = (W[-1] + F[-1] - (dW + dF) @ gamma).reshape(w.shape)
        return out

    def _fit(self, dw: Vector, dg: Vector) -> None:
        """The gain from rows ``k + 1`` of ``dg`` against rows ``k`` of ``dw`` (least squares, minimum norm
        over the directions the trials differ in)."""
        X, Y = dw[:-1], dg[1:]
        if not float(np.max(np.abs(X), initial=0.0)) > 0.0:
            return
        gain = np.linalg.lstsq(X, Y, rcond=_SECANT_RCOND)[0].T
        if np.all(np.isfinite(gain)) and float(np.linalg.norm(gain, 2)) < _GAIN_LIMIT:
            self.gain = gain
