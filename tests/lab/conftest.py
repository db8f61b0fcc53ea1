"""Fixtures of the lab-mode tests: the drop test's transfer systems, in lab mode and in process.

Every process and socket a fixture starts is stopped by its finalizer; everything is on 127.0.0.1.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim.lab.client import LabTransfer
from rpsdt_cosim.runner import build_transfer_for as build_transfer
from rpsdt_cosim.scenario import load_scenario
from rpsdt_cosim.spatial import Pose
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.protocol import DaqReading, TrialDemand

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "droptest.toml"
#: Two robots: the KUKA on RSI, the ABB on EGM.
AAR_SCENARIO = ROOT / "scenarios" / "aar_12oclock.toml"
#: Plate heights above the ball's base plate (m): the ball (0.067 m) squeezed by 1, 3 and 5 mm.
HEIGHTS_M = (0.066, 0.064, 0.062)


def demands(heights: tuple[float, ...] = HEIGHTS_M) -> list[TrialDemand]:
    return [TrialDemand(i, 1e-3 * i, Pose(np.array([0.0, 0.0, z]))) for i, z in enumerate(heights)]


def run_trials(transfer: EmulatedTransfer | LabTransfer, heights: tuple[float, ...] = HEIGHTS_M) -> list[DaqReading]:
    out = []
    for d in demands(heights):
        transfer.set_trial(d)
        out.append(transfer.get_daq())
    return out


MakeLab = Callable[..., LabTransfer]


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "wallclock: depends on wall time (a late RSI reply, a watchdog); margins hold on a loaded "
        "2-core machine; deselect with -m 'not wallclock'")


@pytest.fixture
def make_lab() -> Iterator[MakeLab]:
    """``make_lab(*overrides)``: a set-up LabTransfer on the drop test; closed (processes stopped) after."""
    made: list[LabTransfer] = []

    def make(*overrides: str, scenario: Path = SCENARIO, cls: type[LabTransfer] = LabTransfer) -> LabTransfer:
        sc = load_scenario(scenario, ["transfer.kind=lab", *overrides])
        lab = build_transfer(sc) if cls is LabTransfer else cls(sc)
        assert isinstance(lab, LabTransfer)
        made.append(lab)
        lab.setup()
        return lab

    yield make
    for lab in made:
        lab.close()


def emulated(*overrides: str, scenario: Path = SCENARIO) -> EmulatedTransfer:
    """The same scenario's in-process emulation, set up."""
    # The ideal robot: lab mode's robot server does not emulate the error budget (transfer/factory.py).
    tr = build_transfer(load_scenario(scenario, ["transfer.kind=emulated", "transfer.errors.enabled=false",
                                                 *overrides]))
    assert isinstance(tr, EmulatedTransfer)
    tr.setup()
    return tr
