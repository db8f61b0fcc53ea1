"""One short emulated AAR run (0.3 s: the approach and the first contacts, both robots, the hose), shared by
the Foxglove scene test and the HTML report test; one short emulated drop test (to 0.2 s: free fall, the
approach and the first 30 ms of the first contact) for the lab scene and the animation."""

from __future__ import annotations

from pathlib import Path

import pytest

from rpsdt_cosim.runner import load_checked, run_scenario

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def aar_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sc = load_checked(ROOT / "scenarios" / "aar_12oclock.toml", ["run.stop_time_s=0.3"])
    out = tmp_path_factory.mktemp("view") / "aar"
    outcome = run_scenario(sc, out, figures=True, progress=False)
    assert outcome.status == "completed", outcome.message
    return out


DROP_OVERRIDES = ["run.stop_time_s=0.2", "outputs.reference_experiment=false"]


@pytest.fixture(scope="session")
def drop_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sc = load_checked(ROOT / "scenarios" / "droptest.toml", DROP_OVERRIDES)
    out = tmp_path_factory.mktemp("view") / "drop"
    outcome = run_scenario(sc, out, figures=False, progress=False)
    assert outcome.status == "completed", outcome.message
    return out
