"""``[transfer.specimen.params]`` for each specimen kind, as frozen dataclasses (one declaration per key).

The laws that use them are in :mod:`rpsdt_cosim.transfer.specimen` (which re-exports these classes where
they always were); the tennis ball's calibration on the ITF figures is told in the module docstring of
:mod:`rpsdt_cosim.transfer.specimen.tennis_ball`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

from rpsdt_cosim.scenario.settings import SettingError, check_bounds, setting

#: Geometric scale of the 1/5 AAR lab (lab / full), the probe-drogue specimens' default.
AAR_LAB_SCALE = 0.2


@dataclass(frozen=True)
class CreepUnit:
    """One Kelvin unit of the creep chain: final creep coefficient and its two time constants (s)."""

    phi_inf: float
    tau_s: float
    tau_recovery_s: float


@dataclass(frozen=True)
class TennisBallParams:
    """Parameters of the tennis ball law (``transfer.specimen.tennis_ball.TennisBallLaw``, SI units).

    ``k_initial``, ``k_linear`` and ``knee`` are the initial flattening tangent ``k0``, the linear-stage
    tangent ``k1`` and the knee length ``d_b``; ``linear_limit`` and ``k_stiffening`` end the linear stage
    at ``d_lin`` and add the cubic ``k3``; ``unloading_exponent`` is ``q`` of the unloading curve.  The
    creep chain (not a key: ``transfer.specimen.creep`` switches it) goes half as far as under a large
    load at ``creep_reference_force_n``.
    """

    diameter_m: float = setting(0.067, "m", positive=True, doc="ITF ball: 6.54-6.86 cm")
    mass_kg: float = setting(0.0577, "kg", positive=True, doc="ITF ball: 56.0-59.4 g")
    k_initial_n_per_m: float = setting(22_200.0, "N/m", positive=True, doc="initial flattening tangent k0 (>= k1)")
    k_linear_n_per_m: float = setting(3_500.0, "N/m", positive=True, doc="linear-stage tangent k1")
    knee_m: float = setting(0.0037, "m", positive=True, doc="knee length d_b")
    linear_limit_m: float = setting(0.035, "m", positive=True, doc="end of the linear stage d_lin")
    k_stiffening_n_per_m3: float = setting(2.4e7, "N/m^3", min=0.0, doc="cubic stiffening coefficient k3")
    unloading_exponent: float = setting(1.40, "1", above=1.0, doc="q of the unloading curve")
    creep: tuple[CreepUnit, ...] = (CreepUnit(0.08, 60.0, 600.0), CreepUnit(0.30, 900.0, 9_000.0))
    creep_reference_force_n: float = setting(100.0, "N", positive=True,
                                             doc="F_ref: the load at which creep goes half as far as under a large one")
    viscous_chi_s_per_m: float = setting(0.0577, "s/m", min=0.0, doc="Hunt-Crossley chi (never used quasi-statically)")

    REFUSED: ClassVar[dict[str, str]] = {"creep": "the creep chain is set with transfer.specimen.creep = true/false."}

    def __post_init__(self) -> None:
        check_bounds(self, "tennis ball parameter")
        if not self.k_initial_n_per_m >= self.k_linear_n_per_m:
            raise SettingError("k_initial_n_per_m", f"tennis ball k_initial_n_per_m ({self.k_initial_n_per_m}) "
                               f"must be >= k_linear_n_per_m ({self.k_linear_n_per_m})")
        for unit in self.creep:
            if unit.phi_inf < 0.0 or unit.tau_s <= 0.0 or unit.tau_recovery_s <= 0.0:
                raise SettingError("creep", f"creep unit {unit} needs phi_inf >= 0 and positive time constants")

    def without_creep(self) -> TennisBallParams:
        """The same ball with the creep chain removed."""
        return replace(self, creep=())


@dataclass(frozen=True)
class ProbeDrogueParams:
    """Parameters of the probe-drogue contact (``transfer.specimen.probe_drogue``, lab scale, SI units)."""

    normal_stiffness_n_per_m: float = setting(1.0e5, "N/m", positive=True, doc="k_n: normal force per penetration")
    tangential_stiffness_n_per_m: float = setting(0.8e5, "N/m", positive=True,
                                                  doc="k_t: stiffness of the sticking tangential spring")
    friction_coefficient: float = setting(0.3, "1", min=0.0,
                                          doc="friction coefficient mu of Coulomb's law (static = kinetic)")
    latch_force_n: float = setting(4.0, "N", positive=True,
                                   doc="largest axial force of the latch rollers on a nozzle pushed in along the axis")
    #: Geometric scale of the specimens (lab / full); a scenario's is transfer.geometric_scale.
    scale: float = AAR_LAB_SCALE

    REFUSED: ClassVar[dict[str, str]] = {"scale": "the specimens' scale is transfer.geometric_scale."}

    def __post_init__(self) -> None:
        check_bounds(self, "probe-drogue")


@dataclass(frozen=True)
class LinearSpringParams:
    """Parameters of the linear spring, F = k delta (``transfer.specimen.lab_specimen.LinearSpringLaw``)."""

    stiffness_n_per_m: float = setting(12_000.0, "N/m", positive=True, doc="spring constant k of F = k delta")

    def __post_init__(self) -> None:
        check_bounds(self, "linear spring")


SpecimenParams = TennisBallParams | ProbeDrogueParams | LinearSpringParams
#: ``transfer.specimen.kind`` -> the class of its ``params`` table.
SPECIMEN_PARAMS: dict[str, type[SpecimenParams]] = {
    "tennis_ball": TennisBallParams, "linear_spring": LinearSpringParams, "probe_drogue": ProbeDrogueParams}
