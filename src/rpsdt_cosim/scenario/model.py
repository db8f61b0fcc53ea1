"""The validated scenario as value objects (SI units, resolved paths, integer time ticks)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rpsdt_cosim.scenario.specimen_tables import SpecimenParams
from rpsdt_cosim.scenario.transfer_tables import (
    ControllerSettings,
    ErrorBudget,
    FtSensorParams,
    LabOptions,
    RealtimeSettings,
    SslcLimits,
)
from rpsdt_cosim.spatial import Pose

#: The base time resolution: every time in the master is an integer count of these.
TICK_S = 1e-9


def seconds_to_ticks(seconds: float) -> int:
    """Whole ticks for ``seconds`` (rounded to the nearest nanosecond)."""
    return round(seconds / TICK_S)


def ticks_to_seconds(ticks: int) -> float:
    return ticks * TICK_S


@dataclass(frozen=True)
class SubstructureSpec:
    """One numerical substructure: an FMU, its start values, and its role -> variable maps."""

    name: str
    fmu_path: Path
    start: dict[str, Any]  # a number, boolean or string; a list of them for an array
    outputs: dict[str, str]
    inputs: dict[str, str]
    record: tuple[str, ...]
    #: Parameter role -> FMU variable (``PARAMETER_ROLES``): what the model's parameters mean.
    parameters: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class BodySpec:
    """A contacting body: where its pose comes from, and its simulated geometry."""

    name: str
    substructure: str  # "" for a body fixed in the simulation frame
    fixed_pose: Pose
    frame_offset: Pose
    shape: str
    dimensions_m: tuple[float, ...]
    geometry_offset: Pose


@dataclass(frozen=True)
class StepSpec:
    h_s_ticks: int
    h_c_ticks: int
    near_contact_m: float
    t_exc_s: float
    t_s_s: float
    #: Longest adaptive free-phase step (ticks); 0 keeps fixed free steps of h_s.
    free_step_max_ticks: int = 0
    #: How the measured wrench is applied over a pseudostep: zoh, predictor or stiffness.
    coupling: str = "zoh"
    #: Initial interface stiffness (diagonal of K in B's frame) for the stiffness scheme; () for zero.
    coupling_k0: tuple[float, ...] = ()
    #: The energy-driven h_c controller; None keeps h_c fixed.
    adaptive_h_c: AdaptiveHcSpec | None = None


@dataclass(frozen=True)
class AdaptiveHcSpec:
    """Settings of the energy-driven contact-step controller (master/step_control.py), in ticks."""

    tolerance: float
    safety: float
    min_ticks: int
    max_ticks: int
    max_increase: float
    max_decrease: float
    grid_ticks: int


@dataclass(frozen=True)
class RobotSpec:
    name: str
    model: str
    carries: str  # "a" or "b"
    base_pose_lab: Pose
    tool_pose: Pose
    q_start_deg: tuple[float, ...]
    payload_mass_kg: float = 0.0
    payload_cg_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TransferSpec:
    """``[transfer]``: every configuration table typed (scenario/transfer_tables.py, specimen_tables.py)."""

    kind: str
    geometric_scale: float
    force_scale: float
    orientation_profile: str
    split: str
    sim_frame_in_lab: Pose
    standoff_m: float
    robots: tuple[RobotSpec, ...]
    specimen_kind: str
    specimen_params: SpecimenParams
    specimen_creep: bool
    sensor: FtSensorParams
    controller: ControllerSettings
    sslc: SslcLimits
    seed: int
    #: "pseudodynamic" (RPsDT) or "realtime" (rpsdt_cosim.realtime), and the latter's options.
    method: str = "pseudodynamic"
    realtime: RealtimeSettings = field(default_factory=RealtimeSettings)
    errors: ErrorBudget = field(default_factory=ErrorBudget)
    lab: LabOptions = field(default_factory=LabOptions)


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario."""

    path: Path
    name: str
    description: str
    kind: str
    start_ticks: int
    stop_ticks: int
    record_every: int
    max_pseudo_steps: int
    checkpoint_every: int
    steps: StepSpec
    substructures: tuple[SubstructureSpec, ...]
    connections: tuple[tuple[str, str, str, str], ...]  # (to_sub, to_role, from_sub, from_role)
    bodies: dict[str, BodySpec]
    body_a: str
    body_b: str
    reaction_on_a: bool
    transfer: TransferSpec
    figures: bool
    reference_experiment: bool
    overrides: tuple[str, ...] = ()
    reference_file: str = ""  # outputs.reference: a measured trajectory instead of the drop-rig model

    def substructure(self, name: str) -> SubstructureSpec:
        for sub in self.substructures:
            if sub.name == name:
                return sub
        raise KeyError(name)

    def summary_line(self) -> str:
        subs = ", ".join(f"{s.name}={s.fmu_path.name}" for s in self.substructures)
        return (
            f"{self.name}: {len(self.substructures)} substructure(s) [{subs}], contact {self.body_a}/"
            f"{self.body_b}, transfer {self.transfer.kind}, stop {ticks_to_seconds(self.stop_ticks):g} s"
        )
