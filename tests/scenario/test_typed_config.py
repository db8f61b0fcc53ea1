"""The ``[transfer.*]`` tables are typed at load: a typo or a value out of bounds in any of them is refused
by ``validate`` with exit 2, the file, the key and the closest name or the bound, before any FMU is opened;
the typed values are what the transfer system is built from."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path
from typing import Any

import pytest

from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.scenario.model import TransferSpec
from rpsdt_cosim.scenario.specimen_tables import LinearSpringParams, ProbeDrogueParams, TennisBallParams
from rpsdt_cosim.scenario.transfer_tables import CONTROLLER_DEFAULTS, ControllerSettings, SslcLimits
from rpsdt_cosim.transfer.controller import ControllerConfig

ROOT = Path(__file__).resolve().parents[2]
SPRING = ROOT / "scenarios" / "droptest_ideal_spring.toml"  # linear_spring, ideal transfer
BALL = ROOT / "scenarios" / "droptest.toml"  # tennis_ball, emulated transfer
AAR = ROOT / "scenarios" / "aar_12oclock.toml"  # probe_drogue

# (case id, scenario, --set override, parts the one-line message must hold)
CASES: list[tuple[str, Path, str, list[str]]] = [
    ("controller-typo", SPRING, "transfer.controller.settle_gain=1.0",
     ["transfer.controller.settle_gain", "unknown key", "Did you mean 'settle_gain_k'"]),
    ("controller-bound", SPRING, "transfer.controller.settle_gain_k=-1.0",
     ["transfer.controller.settle_gain_k", "must be >= 0", "Set a value >= 0"]),
    ("controller-refused", SPRING, "transfer.controller.v_max_rad_s=[1.0]",
     ["transfer.controller.v_max_rad_s", "comes from the robot models"]),
    ("sslc-typo", SPRING, "transfer.sslc.max_torque_n=5.0",
     ["transfer.sslc.max_torque_n", "Did you mean 'max_torque_nm'"]),
    ("sslc-bound", SPRING, "transfer.sslc.joint_torque_stop_fraction=1.5",
     ["transfer.sslc.joint_torque_stop_fraction", "must be <= 1", "fraction of a joint's torque rating"]),
    ("sslc-cross-key", SPRING, "transfer.sslc.workspace_max_lab_m=[1.0, -2.0, 1.5]",
     ["transfer.sslc.workspace_min_lab_m", "min < max"]),
    ("sensor-typo", SPRING, "transfer.sensor.window_sample=10",
     ["transfer.sensor.window_sample", "Did you mean 'window_samples'"]),
    ("sensor-bound", SPRING, "transfer.sensor.force_noise_std_n=-0.1",
     ["transfer.sensor.force_noise_std_n", "must be >= 0 N, got -0.1 N", "(N)"]),
    ("errors-typo", SPRING, "transfer.errors.backlash_scal=2.0",
     ["transfer.errors.backlash_scal", "Did you mean 'backlash_scale'"]),
    ("errors-bound", SPRING, "transfer.errors.stiffness_scale=0.0", ["transfer.errors.stiffness_scale", "must be > 0"]),
    ("lab-typo", SPRING, "transfer.lab.clok=paced", ["transfer.lab.clok", "Did you mean 'clock'"]),
    ("lab-bound", SPRING, "transfer.lab.supervisor_port=70000",
     ["transfer.lab.supervisor_port", "must be <= 65535", "Set a value 0 .. 65535"]),
    ("lab-choice", SPRING, "transfer.lab.clock=fast", ["transfer.lab.clock", "not one of stepped, paced"]),
    ("lab-address", SPRING, "transfer.lab.sensor_addr=nowhere", ["transfer.lab.sensor_addr", "expected 'host:port'"]),
    ("realtime-typo", SPRING, "transfer.realtime.ordr=2", ["transfer.realtime.ordr", "Did you mean 'order'"]),
    ("realtime-bound", SPRING, "transfer.realtime.order=7", ["transfer.realtime.order", "must be <= 5"]),
    ("spring-typo", SPRING, "transfer.specimen.params.stiffness=1.0",
     ["transfer.specimen.params.stiffness", "Did you mean 'stiffness_n_per_m'"]),
    ("spring-bound", SPRING, "transfer.specimen.params.stiffness_n_per_m=0.0",
     ["transfer.specimen.params.stiffness_n_per_m", "must be > 0 N/m"]),
    ("ball-typo", BALL, "transfer.specimen.params.knee=0.004",
     ["transfer.specimen.params.knee", "Did you mean 'knee_m'"]),
    ("ball-bound", BALL, "transfer.specimen.params.unloading_exponent=0.9",
     ["transfer.specimen.params.unloading_exponent", "must be > 1"]),
    ("ball-creep-refused", BALL, "transfer.specimen.params.creep=false",
     ["transfer.specimen.params.creep", "transfer.specimen.creep = true/false"]),
    ("drogue-typo", AAR, "transfer.specimen.params.friction_coeficient=0.2",
     ["transfer.specimen.params.friction_coeficient", "Did you mean 'friction_coefficient'"]),
    ("drogue-bound", AAR, "transfer.specimen.params.latch_force_n=0.0",
     ["transfer.specimen.params.latch_force_n", "must be > 0 N"]),
    ("drogue-scale-refused", AAR, "transfer.specimen.params.scale=1.0",
     ["transfer.specimen.params.scale", "transfer.geometric_scale"]),
]


@pytest.mark.parametrize(("base", "override", "expected"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_validate_refuses_each_table_before_any_fmu(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], refused: Any, base: Path, override: str,
    expected: list[str],
) -> None:
    def no_fmu(*_: object) -> None:
        raise AssertionError("an FMU was opened before the scenario's tables were checked")

    monkeypatch.setattr("rpsdt_cosim.runner.check_fmu_variables", no_fmu)
    refused(capsys, ["validate", str(base), "--set", override], base, expected, "key '")


def test_the_tables_arrive_typed_and_the_controller_keeps_one_set_of_defaults() -> None:
    sc = load_scenario(BALL, ["transfer.controller.dead_time_s=0.096", "transfer.sslc.max_force_n=120"])
    tr = sc.transfer
    assert isinstance(tr.controller, ControllerSettings) and tr.controller.dead_time_s == 0.096
    assert isinstance(tr.sslc, SslcLimits) and tr.sslc.max_force_n == 120.0 and tr.sslc.max_torque_nm == 25.0
    assert isinstance(tr.specimen_params, TennisBallParams)
    assert isinstance(load_scenario(SPRING).transfer.specimen_params, LinearSpringParams)
    drogue = load_scenario(AAR).transfer.specimen_params
    assert isinstance(drogue, ProbeDrogueParams) and drogue.scale == load_scenario(AAR).transfer.geometric_scale
    # no table travels as a dict past the scenario layer
    hints = typing.get_type_hints(TransferSpec)
    assert not [f.name for f in dataclasses.fields(TransferSpec) if "dict" in str(hints[f.name])]
    # the runtime controller config: defaults from the scenario layer, joints from the robots
    cfg = ControllerConfig.from_settings(tr.controller, (1.0,) * 12, encoder_resolution_rad=1e-5)
    assert (cfg.dead_time_cycles, cfg.n_joints, cfg.encoder_resolution_rad) == (8, 12, 1e-5)
    assert cfg.velocity_gain_error[6:] == cfg.velocity_gain_error[:6] == ControllerConfig().velocity_gain_error
    assert (ControllerConfig().cycle_s, ControllerConfig().dead_time_s) == (CONTROLLER_DEFAULTS.cycle_s, 0.120)


def test_objects_built_in_code_obey_the_declared_bounds() -> None:
    from rpsdt_cosim.errors import TransferError

    with pytest.raises(TransferError, match=r"controller settle_gain_k .* must be >= 0, got -1"):
        ControllerConfig(settle_gain_k=-1.0)
    with pytest.raises(TransferError, match="warn <= stop"):
        SslcLimits(joint_torque_warn_fraction=0.95, joint_torque_stop_fraction=0.9)


def test_the_configuration_page_is_written_from_the_declarations() -> None:
    """docs/configuration.md is tools/config_tables.py's output for the declarations as they are now."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("config_tables", ROOT / "tools" / "config_tables.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    text = module.render()
    assert (ROOT / "docs" / "configuration.md").read_text() == text, "run PYTHONPATH=src python3 tools/config_tables.py"
    for key in ("dead_time_s", "max_force_n", "window_samples", "stiffness_scale", "clock", "knee_m", "latch_force_n"):
        assert f"| `{key}` |" in text
    assert "| `cycle_s` | float | s | > 0 | 0.012 |" in text  # the paper's 12 ms, from the one declaration
