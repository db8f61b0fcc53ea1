"""Build the scenario's transfer system: the lab setup, the specimens, and ideal or emulated transfer."""

from __future__ import annotations

import numpy as np

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.geometry.phase import BodyGeometry
from rpsdt_cosim.scenario.model import BodySpec, Scenario
from rpsdt_cosim.scenario.schema import Where
from rpsdt_cosim.scenario.specimen_tables import LinearSpringParams, ProbeDrogueParams
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.emulated import EmulatedTransfer, EmulationTiming, RobotStation, stacked_controller_config
from rpsdt_cosim.transfer.ideal import IdealTransfer
from rpsdt_cosim.transfer.imperfections import IDEAL, ErrorBudget, Payload
from rpsdt_cosim.transfer.protocol import TransferSystem
from rpsdt_cosim.transfer.robot import RobotModel
from rpsdt_cosim.transfer.sensor import FtSensor
from rpsdt_cosim.transfer.setup import LabSetup
from rpsdt_cosim.transfer.specimen.lab_specimen import LabSpecimen, LinearSpringLaw, NormalContactSpecimen
from rpsdt_cosim.transfer.sslc import Sslc


def lab_geometry(body: BodySpec, scale: float) -> BodyGeometry:
    """The body's specimen at lab scale (lengths times ``scale``)."""
    offset = Pose(body.geometry_offset.position_m * scale, body.geometry_offset.quat_wxyz)
    dims = [d * scale for d in body.dimensions_m]
    return BodyGeometry(body.shape, dims, offset)


def build_lab_setup(sc: Scenario) -> LabSetup:
    tr = sc.transfer
    return LabSetup(tr.geometric_scale, tr.force_scale, tr.sim_frame_in_lab, tr.split)


def build_specimen(sc: Scenario) -> LabSpecimen:
    """The lab specimen of ``[transfer.specimen]``; its ``params`` were read into their dataclass at load."""
    tr = sc.transfer
    params = tr.specimen_params
    if isinstance(params, ProbeDrogueParams):
        from rpsdt_cosim.transfer.specimen.laws import ProbeDrogueSpecimen
        from rpsdt_cosim.transfer.specimen.probe_drogue import ProbeDrogueContact

        return ProbeDrogueSpecimen(ProbeDrogueContact(params))
    a = lab_geometry(sc.bodies[sc.body_a], tr.geometric_scale)
    b = lab_geometry(sc.bodies[sc.body_b], tr.geometric_scale)
    if isinstance(params, LinearSpringParams):
        return NormalContactSpecimen(a, b, LinearSpringLaw(params.stiffness_n_per_m))
    from rpsdt_cosim.transfer.specimen.laws import TennisBallNormalLaw

    return NormalContactSpecimen(a, b, TennisBallNormalLaw(params if tr.specimen_creep else params.without_creep()))


def build_transfer(sc: Scenario) -> TransferSystem:
    """The scenario's in-process transfer system (``ideal`` or ``emulated``), ready for ``setup()``.

    Lab mode builds itself from these parts on the other side of the network (:mod:`.lab.parts`), so this
    factory does not know it: :func:`rpsdt_cosim.runner.build_transfer_for` picks it.
    """
    setup = build_lab_setup(sc)
    specimen = build_specimen(sc)
    if sc.transfer.kind == "ideal":
        return IdealTransfer(setup, specimen, sc.steps.t_exc_s, sc.steps.t_s_s)
    if sc.transfer.kind == "emulated":
        return build_emulated_transfer(sc, setup, specimen)
    raise ScenarioError(f"{sc.path}: transfer.kind '{sc.transfer.kind}' is not built in process; "
                        "use rpsdt_cosim.runner.build_transfer_for.")


def _robot_stations(sc: Scenario) -> tuple[list[RobotStation], np.ndarray]:
    stations, q_start, offset = [], [], 0
    for spec in sc.transfer.robots:
        model = RobotModel.load(spec.model, tool=spec.tool_pose)
        where = Where(sc.path, ["transfer", "robots", spec.name, "q_start_deg"])
        if spec.q_start_deg:
            if len(spec.q_start_deg) != model.n_joints:
                raise where.error(f"{spec.model} has {model.n_joints} joints, got {len(spec.q_start_deg)} angles.")
            q = np.radians(spec.q_start_deg)
            if not model.within_limits(q):
                raise where.error(f"{list(spec.q_start_deg)} deg is outside the joint limits of {spec.model}.")
        else:
            q = np.array(model.q_home, dtype=float)
        stations.append(RobotStation(spec.name, model, spec.base_pose_lab, spec.carries,
                                     slice(offset, offset + model.n_joints)))
        q_start.append(q)
        offset += model.n_joints
    return stations, np.concatenate(q_start)


def build_emulated_transfer(sc: Scenario, setup: LabSetup, specimen: LabSpecimen) -> EmulatedTransfer:
    tr = sc.transfer
    stations, q_start = _robot_stations(sc)
    carried = {s.carries for s in stations}
    needed = {"a", "b"} if tr.split == "both" else {"b"} if tr.split == "b_moves" else {"a"}
    if not needed <= carried:
        raise ScenarioError(f"{sc.path}: transfer.split = '{tr.split}' needs a robot carrying body "
                            f"{', '.join(sorted(needed - carried)).upper()}; set 'carries' in [transfer.robots.*].")
    controller = stacked_controller_config(stations, tr.controller)
    timing = EmulationTiming(sc.steps.t_exc_s, sc.steps.t_s_s, tr.orientation_profile, tr.standoff_m)
    budget = error_budget(sc)
    transfer = EmulatedTransfer(setup, specimen, stations, controller, FtSensor(tr.sensor, tr.seed),
                                Sslc(tr.sslc), timing, q_start, budget, _payloads(sc))
    if budget.on("encoder") and tr.controller.encoder_resolution_rad is None:
        transfer.set_encoder_resolution(transfer.imperfections.encoder_resolution_rad)
    return transfer


def error_budget(sc: Scenario) -> ErrorBudget:
    """``[transfer.errors]`` (read at load) as the budget the transfer system models.

    Lab mode's robot-server emulation and the real-time loop (rpsdt_cosim.realtime, which runs its own
    cycles on the lab's parts) do not model the error budget yet: they get the ideal robot.
    """
    if sc.transfer.kind == "lab" or sc.transfer.method == "realtime":
        return IDEAL
    return sc.transfer.errors


def _payloads(sc: Scenario) -> dict[str, Payload]:
    return {r.name: Payload(r.payload_mass_kg, (r.payload_cg_m[0], r.payload_cg_m[1], r.payload_cg_m[2]))
            for r in sc.transfer.robots if r.payload_mass_kg > 0.0}
