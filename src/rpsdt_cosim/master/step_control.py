"""The contact step h_c chosen from the interface energy error, as an energy-conserving co-simulation
controller does (ECCO, Sadjina et al. 2017), but without rejecting steps: a pseudostep is never measured
again, so the error of the step just taken sets only the next one.

Per closed step the error indicator is e = max(0, |A - M| - NOISE_SIGMAS * sigma_w) / (|M| + floor), the
energy the coupling added relative to the energy exchanged in the step, less what the measurements'
scatter explains (sigma_w, master/noise.py: zero with the ideal transfer; with the emulated lab the F/T
noise and the robots' scatter, which would otherwise read every quiet step as inaccurate and pin h_c at
its minimum). The floor, 1 % of the zone's mean |M| per step, keeps turning points, where M passes
through zero, from reading as violent. The next step is

    h_next = h * clamp(safety * (tolerance / e) ** (1 / p), max_decrease, max_increase)

with p the order of e in h (1 for the hold, whose relative error per step ~ dq / q; 2 for the predictor and
stiffness schemes), rounded down to the tick grid and kept within [h_c_min, h_c_max].

Steps that end out of contact (the near-contact approach, a bounce's flight inside the zone) exchange no
energy, so e = 0 there says nothing. They are sized from the gap instead: with the closing speed v from
the last two gaps, h = APPROACH_FRACTION * gap / v, within [h_c_min, the scenario's h_c] (h_c when the gap
opens), so the approach halves the time to the touch with every step and the touch is taken near h_c_min
(a stiff specimen's first peak is set by the penetration of the step that touches). The first step after
a touch starts again from h_c_min (the onset is where the contact is most violent).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rpsdt_cosim.master.energy import StepEnergy
from rpsdt_cosim.scenario.model import AdaptiveHcSpec

FLOOR_FRACTION = 0.01
#: How many standard deviations of scattered work a step's error may be before it counts (a 3-sigma band:
#: quiet steps read as exact ~99.7 % of the time, an error well above the scatter is cut by the band only).
NOISE_SIGMAS = 3.0
#: Fraction of the predicted time to the touch that an approach step may take.
APPROACH_FRACTION = 0.5


@dataclass
class ContactStepController:
    spec: AdaptiveHcSpec
    h_c_ticks: int
    order: int = 1
    _h: int = 0
    _sum_abs: float = 0.0
    _n: int = 0
    _touching: bool = False
    #: (time s, gap m) of the last force-free pseudostep in the zone, for the closing speed.
    _last_gap: tuple[float, float] | None = None
    history: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.zone_ended()

    def zone_ended(self) -> None:
        self._h = self.spec.min_ticks
        self._sum_abs, self._n = 0.0, 0
        self._touching = True  # the zone's first step is already at h_c_min
        self._last_gap = None

    def next_ticks(self) -> int:
        """The step (ticks) of the pseudostep about to start."""
        self.history.append(self._h)
        return self._h

    def indicator(self, closed: StepEnergy) -> float:
        """The error indicator e of one closed step."""
        err = max(0.0, abs(closed.applied_j - closed.measured_j) - NOISE_SIGMAS * closed.noise_j)
        m = abs(closed.measured_j)
        self._sum_abs += m
        self._n += 1
        floor = FLOOR_FRACTION * self._sum_abs / self._n
        if m + floor <= 0.0:
            return 0.0
        return err / (m + floor)

    def _approach_ticks(self, gap: tuple[float, float] | None) -> int:
        """A force-free step: from the gap's closing speed, or the scenario's h_c without a gap."""
        sp = self.spec
        base = min(sp.max_ticks, max(sp.min_ticks, self.h_c_ticks // sp.grid_ticks * sp.grid_ticks))
        last, self._last_gap = self._last_gap, gap
        if gap is None:
            return base
        if last is None or gap[0] <= last[0]:
            return sp.min_ticks  # no closing speed yet
        speed = (last[1] - gap[1]) / (gap[0] - last[0])
        if speed <= 0.0:
            return base  # opening (or standing): the touch is not near
        h = int(APPROACH_FRACTION * max(gap[1], 0.0) / speed * 1e9) // sp.grid_ticks * sp.grid_ticks
        return min(base, max(sp.min_ticks, h))

    def observe(self, closed: StepEnergy | None, touching: bool = True,
                gap: tuple[float, float] | None = None) -> None:
        """The step that just ended (None: the zone's first), whether the bodies touch at its end (the
        simulated geometry's contact phase), and (time s, gap m) there: choose the next step."""
        sp = self.spec
        was, self._touching = self._touching, touching
        if not touching:
            self._h = self._approach_ticks(gap)
            return
        self._last_gap = None
        if not was or closed is None:
            self._h = sp.min_ticks
            return
        e = self.indicator(closed)
        factor = sp.max_increase if e <= 0.0 else sp.safety * (sp.tolerance / e) ** (1.0 / self.order)
        factor = min(sp.max_increase, max(sp.max_decrease, factor))
        h = int(self._h * factor) // sp.grid_ticks * sp.grid_ticks
        self._h = min(sp.max_ticks, max(sp.min_ticks, h))

    def snapshot(self) -> dict[str, float]:
        last = self._last_gap
        return {"h": self._h, "sum_abs": self._sum_abs, "n": self._n, "touching": float(self._touching),
                "gap_t": -1.0 if last is None else last[0], "gap_m": 0.0 if last is None else last[1]}

    def restore(self, snap: dict[str, float]) -> None:
        self._h, self._sum_abs, self._n = int(snap["h"]), float(snap["sum_abs"]), int(snap["n"])
        self._touching = bool(snap.get("touching", 1.0))
        t = float(snap.get("gap_t", -1.0))
        self._last_gap = None if t < 0.0 else (t, float(snap["gap_m"]))
