"""Read a scenario TOML file, apply ``--set`` overrides, validate it, and build a ``Scenario``.

Everything here runs before any FMU is opened; :mod:`rpsdt_cosim.fmu.check` then reads the FMUs' model
descriptions (not run) to check that every mapped variable exists.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.scenario.model import (
    AdaptiveHcSpec,
    BodySpec,
    RobotSpec,
    Scenario,
    StepSpec,
    SubstructureSpec,
    TransferSpec,
    seconds_to_ticks,
)
from rpsdt_cosim.scenario.schema import Where, close_match_hint, validate_table
from rpsdt_cosim.scenario.settings import read_settings
from rpsdt_cosim.scenario.spec import POSE_ROLES, SCENARIO, WRENCH_ROLES
from rpsdt_cosim.scenario.specimen_tables import SPECIMEN_PARAMS, ProbeDrogueParams, SpecimenParams
from rpsdt_cosim.spatial import Pose

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

SHAPE_DIMENSIONS = {
    "sphere": (1, "[radius]"),
    "box": (3, "[size_x, size_y, size_z]"),
    "cylinder": (2, "[radius, length]"),
    "tennis_ball": (1, "[diameter]"),
    "plate": (3, "[size_x, size_y, thickness]"),
    "probe": (0, "[] (full-scale nozzle)"),
    "drogue": (0, "[] (full-scale drogue)"),
}


def _parse_override_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(raw: dict[str, Any], overrides: Sequence[str], path: Path) -> dict[str, Any]:
    """Apply ``key.sub=value`` overrides (TOML syntax for the value; bare words are strings)."""
    data = copy.deepcopy(raw)
    for item in overrides:
        if "=" not in item:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, for example --set steps.h_c=1e-4.")
        key, text = item.split("=", 1)
        parts = [p for p in key.strip().split(".") if p]
        if not parts:
            raise ScenarioError(f"--set {item!r}: the key is empty.")
        node = data
        for depth, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                where = ".".join(parts[: depth + 1])
                raise ScenarioError(f"{path}: --set {key}: '{where}' is a value, not a table.")
            node = child
        node[parts[-1]] = _parse_override_value(text.strip())
    return data


def read_toml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ScenarioError(f"scenario file {path} does not exist.")
    try:
        with path.open("rb") as handle:
            data: dict[str, Any] = tomllib.load(handle)
            return data
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}.") from exc
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not UTF-8 text (byte {exc.start}); TOML files are UTF-8.") from None
    except RecursionError:
        raise ScenarioError(f"{path}: arrays or tables nested too deep to be a scenario.") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot be read: {exc.strerror}.") from exc


def _pose(values: list[float], where: Where, key: str) -> Pose:
    try:
        return Pose.from_list(values)
    except ValueError as exc:
        raise where.error(f"not a pose [x, y, z, qw, qx, qy, qz]: {exc}.", key) from exc


def load_scenario(path: Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read, override and validate a scenario; raise ``ScenarioError`` naming the file and key.

    The FMUs are not opened here: :func:`rpsdt_cosim.fmu.check.check_fmu_variables` does that.
    """
    path = Path(path)
    raw = apply_overrides(read_toml(path), overrides, path)
    where = Where(path)
    data = validate_table(SCENARIO, raw, where)
    try:
        built = _build(path, data, where)
    except OverflowError as exc:  # a time so large its nanosecond count is infinite
        raise ScenarioError(f"{path}: a time in [run] or [steps] is out of range ({exc}).") from None
    except RuntimeError as exc:  # pathlib: a symlink loop in an FMU or file path
        raise ScenarioError(f"{path}: a path cannot be resolved: {exc}.") from None
    if max(built.stop_ticks, built.start_ticks) >= 1 << 63:
        raise where.error("more than 292 years of simulated time; a scenario's times are nanosecond counts.",
                          "run.stop_time_s")
    scenario = dataclasses.replace(built, overrides=tuple(overrides))
    _cross_check(scenario, where)
    return scenario


def _build(path: Path, data: dict[str, Any], where: Where) -> Scenario:
    base = path.parent
    subs = []
    for name, sub in data["substructures"].items():
        subs.append(
            SubstructureSpec(
                name=name,
                fmu_path=(base / sub["fmu"]).resolve(),
                start=dict(sub["start"]),
                outputs=dict(sub["outputs"]),
                inputs=dict(sub["inputs"]),
                record=tuple(sub["record"]),
                parameters=dict(sub["parameters"]),
            )
        )
    bodies = {}
    for name, body in data["bodies"].items():
        bw = where.child("bodies").child(name)
        bodies[name] = BodySpec(
            name=name,
            substructure=body["substructure"],
            fixed_pose=_pose(body["fixed_pose"], bw, "fixed_pose"),
            frame_offset=_pose(body["frame_offset"], bw, "frame_offset"),
            shape=body["shape"],
            dimensions_m=tuple(body["dimensions_m"]),
            geometry_offset=_pose(body["geometry_offset"], bw, "geometry_offset"),
        )
    tr = data["transfer"]
    tw = where.child("transfer")
    robots = tuple(
        RobotSpec(
            name=name,
            model=r["model"],
            carries=r["carries"],
            base_pose_lab=_pose(r["base_pose_lab"], tw.child("robots").child(name), "base_pose_lab"),
            tool_pose=_pose(r["tool_pose"], tw.child("robots").child(name), "tool_pose"),
            q_start_deg=tuple(r["q_start_deg"]),
            payload_mass_kg=r["payload_mass_kg"],
            payload_cg_m=tuple(r["payload_cg_m"]),
        )
        for name, r in tr["robots"].items()
    )
    transfer = TransferSpec(
        kind=tr["kind"],
        geometric_scale=tr["geometric_scale"],
        force_scale=tr["force_scale"],
        orientation_profile=tr["orientation_profile"],
        split=tr["split"],
        sim_frame_in_lab=_pose(tr["sim_frame_in_lab"], tw, "sim_frame_in_lab"),
        standoff_m=tr["standoff_m"],
        robots=robots,
        specimen_kind=tr["specimen"]["kind"],
        specimen_params=_specimen_params(tr, tw),
        specimen_creep=tr["specimen"]["creep"],
        sensor=tr["sensor"],
        controller=tr["controller"],
        sslc=tr["sslc"],
        seed=tr["seed"],
        method=tr["method"],
        realtime=tr["realtime"],
        errors=tr["errors"],
        lab=tr["lab"],
    )
    connections = []
    for target, source in data["connections"].items():
        cw = where.child("connections")
        if target.count(".") != 1 or source.count(".") != 1:
            raise cw.error(f"expected \"<substructure>.<input role>\" = \"<substructure>.<output role>\", "
                           f"got \"{target}\" = \"{source}\".", target)
        to_sub, to_role = target.split(".")
        from_sub, from_role = source.split(".")
        connections.append((to_sub, to_role, from_sub, from_role))
    run, steps, outputs = data["run"], data["steps"], data["outputs"]
    return Scenario(
        path=path,
        name=data["scenario"]["name"],
        description=data["scenario"]["description"],
        kind=data["scenario"]["kind"],
        start_ticks=seconds_to_ticks(run["start_time_s"]),
        stop_ticks=seconds_to_ticks(run["stop_time_s"]),
        record_every=run["record_every"],
        max_pseudo_steps=run["max_pseudo_steps"],
        checkpoint_every=run["checkpoint_every"],
        steps=StepSpec(
            h_s_ticks=seconds_to_ticks(steps["h_s"]),
            h_c_ticks=seconds_to_ticks(steps["h_c"]),
            near_contact_m=steps["near_contact_m"],
            t_exc_s=steps["t_exc_s"],
            t_s_s=steps["t_s_s"],
            free_step_max_ticks=seconds_to_ticks(steps["free_step_max_s"]),
            coupling=steps["coupling"],
            coupling_k0=tuple(steps["coupling_k0"]),
            adaptive_h_c=_adaptive_h_c(steps),
        ),
        substructures=tuple(subs),
        connections=tuple(connections),
        bodies=bodies,
        body_a=data["contact"]["body_a"],
        body_b=data["contact"]["body_b"],
        reaction_on_a=data["contact"]["reaction_on_a"],
        transfer=transfer,
        figures=outputs["figures"],
        reference_experiment=outputs["reference_experiment"],
        reference_file=outputs["reference"],
    )


def _specimen_params(tr: dict[str, Any], tw: Where) -> SpecimenParams:
    """``[transfer.specimen.params]`` as the class of its kind (the probe-drogue's scale is the lab's)."""
    kind = tr["specimen"]["kind"]
    cls = SPECIMEN_PARAMS[kind]
    fixed = {"scale": tr["geometric_scale"]} if cls is ProbeDrogueParams else None
    return read_settings(cls, tr["specimen"]["params"], tw.child("specimen").child("params"), fixed)


def _adaptive_h_c(steps: dict[str, Any]) -> AdaptiveHcSpec | None:
    a = steps["adaptive_h_c"]
    if not a["enabled"]:
        return None
    h_c = seconds_to_ticks(steps["h_c"])
    lo = seconds_to_ticks(a["h_c_min"]) or max(1, h_c // 8)
    hi = seconds_to_ticks(a["h_c_max"]) or h_c
    return AdaptiveHcSpec(tolerance=a["tolerance"], safety=a["safety"], min_ticks=lo, max_ticks=hi,
                          max_increase=a["max_increase"], max_decrease=a["max_decrease"],
                          grid_ticks=seconds_to_ticks(a["grid_s"]) or lo)


def _cross_check(sc: Scenario, where: Where) -> None:
    sub_names = [s.name for s in sc.substructures]
    if sc.stop_ticks <= sc.start_ticks:
        raise where.error("must be later than run.start_time_s.", "run", "stop_time_s")
    for key, ticks in (("h_s", sc.steps.h_s_ticks), ("h_c", sc.steps.h_c_ticks)):
        if ticks < 1:
            raise where.error("is below the 1 ns time resolution.", "steps", key)
    if sc.steps.coupling_k0 and len(sc.steps.coupling_k0) != 6:
        raise where.error(f"expected 6 values (the diagonal of K), got {len(sc.steps.coupling_k0)}.",
                          "steps", "coupling_k0")
    ad = sc.steps.adaptive_h_c
    if ad is not None:
        aw = where.child("steps")
        if ad.min_ticks > ad.max_ticks:
            raise aw.error(f"h_c_min ({ad.min_ticks} ns) is above h_c_max ({ad.max_ticks} ns).", "adaptive_h_c",
                           "h_c_min")
        if ad.min_ticks % ad.grid_ticks or ad.max_ticks % ad.grid_ticks:
            raise aw.error(f"h_c_min and h_c_max must be whole multiples of grid_s ({ad.grid_ticks} ns).",
                           "adaptive_h_c", "grid_s")
    for name, body in sc.bodies.items():
        bw = where.child("bodies").child(name)
        if body.substructure:
            if body.substructure not in sub_names:
                raise bw.error(f"no substructure '{body.substructure}'." + close_match_hint(body.substructure,
                                                                                          sub_names),
                               "substructure")
            outputs = sc.substructure(body.substructure).outputs
            if not any(role in POSE_ROLES for role in outputs):
                raise where.error(
                    f"maps no pose role, so body '{name}' cannot move; map some of {', '.join(POSE_ROLES)}.",
                    "substructures", body.substructure, "outputs")
        count, form = SHAPE_DIMENSIONS[body.shape]
        if len(body.dimensions_m) != count:
            raise bw.error(f"shape '{body.shape}' takes {form}, got {list(body.dimensions_m)}.", "dimensions_m")
    for key in ("body_a", "body_b"):
        name = getattr(sc, key)
        if name not in sc.bodies:
            raise where.error(f"no body '{name}'." + close_match_hint(name, list(sc.bodies)), "contact", key)
    if sc.body_a == sc.body_b:
        raise where.error("must differ from contact.body_a.", "contact", "body_b")
    b_sub = sc.bodies[sc.body_b].substructure
    if not b_sub:
        raise where.error(f"body '{sc.body_b}' must be driven by a substructure to take the measured wrench.",
                          "bodies", sc.body_b, "substructure")
    if not any(role in WRENCH_ROLES for role in sc.substructure(b_sub).inputs):
        raise where.error(f"maps no wrench role; map some of {', '.join(WRENCH_ROLES)} to the FMU's inputs.",
                          "substructures", b_sub, "inputs")
    for to_sub, to_role, from_sub, from_role in sc.connections:
        cw = where.child("connections")
        key = f"{to_sub}.{to_role}"
        for sub, role, side in ((to_sub, to_role, "inputs"), (from_sub, from_role, "outputs")):
            if sub not in sub_names:
                raise cw.error(f"no substructure '{sub}'." + close_match_hint(sub, sub_names), key)
            roles = list(getattr(sc.substructure(sub), side))
            if role not in roles:
                raise cw.error(f"'{role}' is not a role in substructures.{sub}.{side}."
                               + close_match_hint(role, roles), key)
    tw = where.child("transfer")
    if sc.transfer.kind == "emulated" and not sc.transfer.robots:
        raise tw.error("an emulated transfer system needs at least one robot: add [transfer.robots.<name>].",
                       "robots")
    carried = [r.carries for r in sc.transfer.robots]
    if len(carried) != len(set(carried)):
        raise tw.error("two robots carry the same body; give each robot a different 'carries'.", "robots")
