"""The error budget's switches and magnitudes (``[transfer.errors]`` of a scenario), with their defaults.

Declared, with units and bounds, in :mod:`rpsdt_cosim.scenario.transfer_tables` (the scenario reads the
table into an :class:`ErrorBudget` at load); re-exported here for the error models.
"""

from __future__ import annotations

from rpsdt_cosim.scenario.transfer_tables import IDEAL as IDEAL
from rpsdt_cosim.scenario.transfer_tables import SOURCES as SOURCES
from rpsdt_cosim.scenario.transfer_tables import ErrorBudget as ErrorBudget
