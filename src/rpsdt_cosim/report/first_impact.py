"""Fig. 7(b): the contact force on first impact, RPsDT against the reference, with the reference's peak marked.

The reference curve is the drop-rig model *as filmed*: the plate height tracked at the film's frame rate,
smoothed by a running mean and differentiated twice, ``m (z'' + g) + c z'`` (the paper's way to get a force
from its video). Its tracking noise is differentiated too, so it is the noisy curve; the peak marked on it
is its largest value inside the reference's own first contact (the frames where the plate is below the ball's
diameter), which is ``reference.filmed_first_impact.peak_force_n`` in ``summary.json``. The model's own
contact force (without filming) is ``reference.contact_shapes[0].peak_force_n``.

Frames whose running mean reaches past either end of the film are not drawn: they mix in zeros.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Frames cut at each end of the film (at least the running mean's half-width, see the module docstring).
EDGE_FRAMES = 10


@dataclass(frozen=True)
class FirstImpactPlot:
    """What the figure drew: the reference's frames (ms from RPsDT's first touch, N) and its marked peak."""

    ref_t_ms: np.ndarray
    ref_force_n: np.ndarray
    ref_peak_n: float | None
    ref_peak_t_ms: float | None


def filmed_peak(t_s: np.ndarray, z_m: np.ndarray, force_n: np.ndarray, diameter_m: float) -> tuple[float, float] | None:
    """Largest filmed force in the first contact (s, N): the run of frames with the plate below the ball's
    top around the deepest frame (the first impact squeezes the ball most; later ones bounce lower)."""
    inside = z_m < diameter_m
    if not np.any(inside):
        return None
    deepest = int(np.argmin(z_m))
    i, j = deepest, deepest + 1
    while i > 0 and inside[i - 1]:
        i -= 1
    while j < len(inside) and inside[j]:
        j += 1
    k = i + int(np.argmax(force_n[i:j]))
    return float(t_s[k]), float(force_n[k])


def draw_reference(ax: Any, t0_s: float, window_s: tuple[float, float], t_s: np.ndarray, z_m: np.ndarray,
                   force_n: np.ndarray, diameter_m: float, label: str) -> FirstImpactPlot:
    """The filmed force around the first touch on ``ax`` (times from ``t0_s``), its peak marked."""
    keep = np.zeros(len(t_s), dtype=bool)
    keep[EDGE_FRAMES:len(t_s) - EDGE_FRAMES] = True
    keep &= (t_s >= window_s[0]) & (t_s <= window_s[1])
    t_ms, f = (t_s[keep] - t0_s) * 1e3, force_n[keep]
    ax.plot(t_ms, f, lw=0.9, alpha=0.8, label=f"{label} as filmed: m(z'' + g) + c z' from the tracked height")
    peak = filmed_peak(t_s, z_m, force_n, diameter_m)
    if peak is None:
        return FirstImpactPlot(t_ms, f, None, None)
    tp_ms = (peak[0] - t0_s) * 1e3
    ax.plot([tp_ms], [peak[1]], "v", color="k", ms=6,
            label=f"its peak in its own first contact: {peak[1]:.1f} N")
    return FirstImpactPlot(t_ms, f, peak[1], tp_ms)

