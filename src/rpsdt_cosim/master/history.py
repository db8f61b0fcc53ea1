"""What a run produced, kept in memory for the summary and the figures (and rebuilt from MCAP on resume)."""

from __future__ import annotations

from array import array
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class PseudostepRecord:
    """One pseudostep handshake, as logged on ``/pseudostep``."""

    index: int
    t: float
    phase: str
    contact_index: int
    gap_m: float
    demand: list[float]
    achieved: list[float]
    tracking_error_m: float
    tracking_error_deg: float
    wrench_b_sim: list[float]
    wrench_sensor_lab: list[float]
    sslc_state: str
    lab_time_s: float
    lab_time_total_s: float
    penetration_lab_m: float
    #: The step that starts here (s), and the interface energy of the step that ended here
    #: (master/energy.py): applied and measured-path work (J), the run's error so far and its ratio.
    h_c_s: float = 0.0
    work_applied_j: float = 0.0
    work_measured_j: float = 0.0
    interface_energy_error_j: float = 0.0
    interface_energy_error_rel: float = 0.0

    def to_message(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class RunHistory:
    """Time series of the run: substructure outputs, gap and phase, and the pseudostep records."""

    output_names: dict[str, tuple[str, ...]] = field(default_factory=dict)
    times: list[float] = field(default_factory=list)
    #: Each sample's outputs as a packed row of doubles (8 bytes a value; a list of floats takes 32, and
    #: the AAR's 265 hose outputs a sample were most of the run's memory growth).
    outputs: dict[str, list[Sequence[float]]] = field(default_factory=dict)
    gap_m: list[float] = field(default_factory=list)
    force_b: list[list[float]] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    pseudosteps: list[PseudostepRecord] = field(default_factory=list)

    def add_sample(self, t: float, values: dict[str, list[float]], gap_m: float, wrench: list[float],
                   phase: str) -> None:
        """Append one sample: each substructure's values packed into a row of doubles; the wrench list is
        kept as given (hand over one nobody mutates)."""
        self.times.append(t)
        outputs = self.outputs
        for name, vals in values.items():
            rows = outputs.get(name)
            if rows is None:
                rows = outputs[name] = []
            rows.append(array("d", vals))
        self.gap_m.append(gap_m)
        self.force_b.append(wrench)
        self.phase.append(phase)

    def series(self, substructure: str, variable: str) -> np.ndarray:
        """One recorded output over ``times``."""
        idx = self.output_names[substructure].index(variable)
        return np.asarray([row[idx] for row in self.outputs[substructure]])

    def time_array(self) -> np.ndarray:
        return np.asarray(self.times)
