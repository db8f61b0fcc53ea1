"""What the drop-test figures call their curves, from the scenario (not always "emulated lab" and "ball"),
and the closed-form contact of the linear-spring verification case to draw beside the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rpsdt_cosim.master.history import RunHistory
from rpsdt_cosim.scenario.model import Scenario
from rpsdt_cosim.scenario.specimen_tables import LinearSpringParams

G = 9.81  # m/s^2, as the drop-test FMU uses

_TRANSFER = {"ideal": "ideal transfer", "emulated": "emulated lab", "lab": "robot lab"}


@dataclass(frozen=True)
class DropLabels:
    run: str = "RPsDT (emulated lab)"
    force: str = "RPsDT (measured F/T)"
    deformation: str = "ball deformation (mm)"


@dataclass(frozen=True)
class SpringContact:
    """The plate (mass m, linear damping c to the air) landing at ``v_impact`` (< 0) on a spring k.

    With x the spring's deflection: m x'' + c x' + k x = m g, x(0) = 0, x'(0) = -v_impact; the spring
    pushes with k x while x > 0.
    """

    k: float
    m: float
    c: float
    v_impact: float

    def force(self, t: np.ndarray) -> np.ndarray:
        """Contact force (N) at times ``t`` (s) from touch; zero once the plate has left the spring."""
        omega = math.sqrt(self.k / self.m)
        zeta = self.c / (2.0 * math.sqrt(self.k * self.m))
        wd = omega * math.sqrt(1.0 - zeta**2)
        x_static = self.m * G / self.k
        a = -x_static
        b = (-self.v_impact + zeta * omega * a) / wd
        x = x_static + np.exp(-zeta * omega * t) * (a * np.cos(wd * t) + b * np.sin(wd * t))
        half = math.pi / wd  # the first return to x = 0 lies near half a damped period
        x = np.where(t <= 1.5 * half, x, 0.0)
        left = np.nonzero((x <= 0.0) & (t > 0.25 * half))[0]
        if left.size:
            x[left[0]:] = 0.0
        return self.k * np.maximum(x, 0.0)


def labels_for(sc: Scenario | None) -> DropLabels:
    if sc is None:
        return DropLabels()
    transfer = _TRANSFER.get(sc.transfer.kind, sc.transfer.kind)
    measured = "measured F/T" if sc.transfer.kind != "ideal" else "specimen law"
    specimen = sc.transfer.specimen_kind
    deformation = "spring deflection (mm)" if specimen == "linear_spring" else "ball deformation (mm)"
    return DropLabels(f"RPsDT ({transfer})", f"RPsDT ({measured})", deformation)


def spring_stiffness(sc: Scenario | None) -> float | None:
    """The linear-spring specimen's k (N/m), or None for any other specimen."""
    params = sc.transfer.specimen_params if sc is not None else None
    return params.stiffness_n_per_m if isinstance(params, LinearSpringParams) else None


def spring_contact(sc: Scenario | None, history: RunHistory, touch_s: float) -> SpringContact | None:
    """The closed form for a linear-spring specimen, from the plate's start values and its logged speed at
    touch; None for any other specimen (or without the plate's mass, damping or speed)."""
    k = spring_stiffness(sc)
    sub = sc.bodies[sc.body_b].substructure if sc is not None else ""
    if sc is None or not sub or k is None:
        return None
    start = sc.substructure(sub).start
    m, c = start.get("m"), start.get("c", 0.0)
    if not isinstance(m, int | float) or not isinstance(c, int | float) or "v" not in history.output_names[sub]:
        return None
    t = history.time_array()
    if not t.size or not t[0] <= touch_s <= t[-1]:
        return None
    return SpringContact(float(k), float(m), float(c), float(np.interp(touch_s, t, history.series(sub, "v"))))
