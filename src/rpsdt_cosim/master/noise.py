"""The scatter of the measured contact wrench, per channel, which the h_c controller must not read as error.

A pseudostep's wrench carries the lab's scatter: the F/T sensor's noise averaged over its window and,
with the emulated lab's error budget, the robots' positioning scatter times the specimen's stiffness.
The second is most of it: in the AAR hit the measured force scatters by ~10-30 N per channel at full
scale, against the sensor's 6 N. Per channel the estimate is the larger of

* the sensor's floor from the scenario: sqrt(noise std^2 + resolution^2 / 12) / sqrt(window samples),
  scaled to the simulation (x force_scale; moments x force_scale / geometric_scale), and
* a robust estimate from the measurements themselves: the third difference of four consecutive
  in-contact measurements, d3 = W_i - 3 W_{i-1} + 3 W_{i-2} - W_{i-3}, has the standard deviation
  sqrt(20) sigma for scatter independent from pseudostep to pseudostep and only O(h^3 W''') for the
  smooth response, so sigma = median |d3| / (0.6745 sqrt(20)) over the last ``WINDOW`` differences of
  the run. The median ignores a violent stretch (where d3 is the response's own) shorter than half the
  window.

With the ideal transfer there is no scatter and the estimate is zero (the indicator is what it was).

The work the scatter explains along a step of relative displacement dq is then
sigma_w = 1/2 g sqrt(sum_j (sigma_j dq_j)^2), with g^2 the sum of the squared weights of the measurements
in the step's energy error: 2 for the hold (W_i - W_{i+1}), 1 + (1 + r)^2 + r^2 for an extrapolation
W_i + r (W_i - W_{i-1}) - W_{i+1} with r = h_i / h_{i-1}.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from rpsdt_cosim.scenario.model import TransferSpec

#: Third differences the robust estimate takes its median over (the run's last ones, across zones).
WINDOW = 256
#: median |x| / MAD_TO_STD is the standard deviation of a normal variable x.
MAD_TO_STD = 0.6745
#: Standard deviation of a third difference of independent unit scatter: sqrt(1 + 9 + 9 + 1).
D3_GAIN = math.sqrt(20.0)


def sensor_floor(tr: TransferSpec) -> np.ndarray:
    """The F/T sensor's noise per pseudostep in the simulation (N x3, N m x3); zero for the ideal transfer."""
    if tr.kind == "ideal":
        return np.zeros(6)
    s = tr.sensor
    n = math.sqrt(s.window_samples)
    force = math.hypot(s.force_noise_std_n, s.force_resolution_n / math.sqrt(12.0)) / n * tr.force_scale
    torque = (math.hypot(s.torque_noise_std_nm, s.torque_resolution_nm / math.sqrt(12.0)) / n
              * tr.force_scale / tr.geometric_scale)
    return np.array([force] * 3 + [torque] * 3)


def noise_gain2(extrapolated: bool, r: float) -> float:
    """g^2 of the module docstring: 2 for a held step, 1 + (1 + r)^2 + r^2 for an extrapolated one."""
    return 1.0 + (1.0 + r) ** 2 + r * r if extrapolated else 2.0


class WrenchScatter:
    """The running per-channel scatter estimate (see the module docstring)."""

    def __init__(self, floor: np.ndarray, robust: bool) -> None:
        self.floor = np.asarray(floor, dtype=float)
        self.robust = robust
        self._recent: deque[np.ndarray] = deque(maxlen=4)
        # a ring of the last WINDOW |d3| (rows 0.._n-1 valid; _next is where the next one goes)
        self._d3 = np.zeros((WINDOW, 6))
        self._n, self._next = 0, 0
        self._sigma: np.ndarray | None = None  # cached until the next difference

    def observe(self, wrench: np.ndarray) -> None:
        """A measured wrench (zero: no contact, which breaks the run of consecutive measurements)."""
        if not self.robust:
            return
        if not np.any(wrench):
            self._recent.clear()
            return
        self._recent.append(np.asarray(wrench, dtype=float).copy())
        if len(self._recent) == 4:
            w0, w1, w2, w3 = self._recent
            self._d3[self._next] = np.abs(w3 - 3.0 * w2 + 3.0 * w1 - w0)
            self._next = (self._next + 1) % WINDOW
            self._n = min(self._n + 1, WINDOW)
            self._sigma = None

    def zone_ended(self) -> None:
        self._recent.clear()

    @property
    def sigma(self) -> np.ndarray:
        """The scatter per channel (N x3, N m x3)."""
        if self._n == 0:
            return self.floor
        if self._sigma is None:
            est = np.median(self._d3[:self._n], axis=0) / (MAD_TO_STD * D3_GAIN)
            self._sigma = np.maximum(self.floor, est)
        return self._sigma

    def work_sigma(self, dq: np.ndarray, gain2: float) -> float:
        """The standard deviation of the step's energy error the scatter explains (J)."""
        return 0.5 * math.sqrt(gain2) * float(np.linalg.norm(self.sigma * dq))

    def snapshot(self) -> dict[str, Any]:
        return {"recent": [w.tolist() for w in self._recent], "d3": self._d3[:self._n].tolist(),
                "next": self._next}

    def restore(self, snap: dict[str, Any]) -> None:
        self._recent = deque((np.array(w) for w in snap["recent"]), maxlen=4)
        d3 = np.array(snap["d3"], dtype=float).reshape(-1, 6)
        self._d3 = np.zeros((WINDOW, 6))
        self._d3[:len(d3)] = d3
        self._n, self._next, self._sigma = len(d3), int(snap["next"]), None
