"""Real-time hybrid testing (RTHT) on the same lab as RPsDT: the sibling of :mod:`rpsdt_cosim.master`.

``transfer.method = "realtime"`` runs a scenario with the FMUs and the lab advancing together at the
robot's 12 ms cycle (:mod:`.loop`, :mod:`.lab`), optionally with delay compensation (:mod:`.compensation`);
:mod:`.stability` gives the closed-form stability boundary of such a loop.
"""

from __future__ import annotations

from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.realtime.lab import EmulatedRealtimeLab, IdealRealtimeLab, RealtimeLab
from rpsdt_cosim.realtime.loop import RealtimeLoop
from rpsdt_cosim.scenario.model import Scenario
from rpsdt_cosim.transfer.emulated import EmulatedTransfer
from rpsdt_cosim.transfer.ideal import IdealTransfer
from rpsdt_cosim.transfer.protocol import TransferSystem


def realtime_lab(sc: Scenario, transfer: TransferSystem) -> RealtimeLab:
    """The scenario's transfer system driven per cycle: the emulated lab, or the ideal one with a delay."""
    rt = sc.transfer.realtime
    if isinstance(transfer, EmulatedTransfer):
        return EmulatedRealtimeLab(transfer)
    if isinstance(transfer, IdealTransfer):
        return IdealRealtimeLab(transfer, rt.cycle_s, rt.delay_cycles)
    raise ScenarioError(f"{sc.path}: transfer.method = \"realtime\" runs on transfer.kind = \"emulated\" or "
                        f"\"ideal\", not \"{sc.transfer.kind}\".")


__all__ = ["RealtimeLoop", "realtime_lab"]
