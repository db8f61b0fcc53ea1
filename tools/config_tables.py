"""Write docs/configuration.md, the keys of every ``[transfer.*]`` table, from the tables' declarations.

    PYTHONPATH=src python3 tools/config_tables.py           # rewrite docs/configuration.md
    PYTHONPATH=src python3 tools/config_tables.py --check   # exit 1 if it is out of date (tests run this)

The type, unit, bounds, default and meaning of each key come from its one ``setting(...)`` declaration
in src/rpsdt_cosim/scenario/transfer_tables.py or specimen_tables.py, so the page cannot drift.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rpsdt_cosim.scenario.settings import setting_rows
from rpsdt_cosim.scenario.specimen_tables import LinearSpringParams, ProbeDrogueParams, TennisBallParams
from rpsdt_cosim.scenario.transfer_tables import (
    ControllerSettings,
    ErrorBudget,
    FtSensorParams,
    LabOptions,
    RealtimeSettings,
    SslcLimits,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "configuration.md"

TABLES: list[tuple[str, type, str]] = [
    ("[transfer.controller]", ControllerSettings, "The robot controller (KUKA RSI) and the lab PC's compensation "
     "loop. The dead time must be a whole number of cycles."),
    ("[transfer.sslc]", SslcLimits, "The safety and supervisory logic controller's limits. The warn fraction "
     "must not be above the stop fraction; the box needs min < max on every axis."),
    ("[transfer.sensor]", FtSensorParams, "The 6-axis force/torque sensor (iCub IIT FT sensor)."),
    ("[transfer.errors]", ErrorBudget, "The emulated lab's error budget (docs/lab_errors.md). Used by "
     "`transfer.kind = \"emulated\"` with the pseudodynamic method."),
    ("[transfer.realtime]", RealtimeSettings, "The real-time hybrid test, `transfer.method = \"realtime\"` "
     "(docs/realtime.md)."),
    ("[transfer.lab]", LabOptions, "Lab mode, `transfer.kind = \"lab\"` (docs/lab_mode.md). A host that is "
     "not loopback needs `allow_remote = true`."),
    ('[transfer.specimen.params], kind = "tennis_ball"', TennisBallParams, "The tennis ball law. Its creep "
     "chain is switched by `transfer.specimen.creep`; `k_initial_n_per_m` must be >= `k_linear_n_per_m`."),
    ('[transfer.specimen.params], kind = "linear_spring"', LinearSpringParams, "The verification spring."),
    ('[transfer.specimen.params], kind = "probe_drogue"', ProbeDrogueParams, "The probe-drogue contact at lab "
     "scale; the scale itself is `transfer.geometric_scale`."),
]


def _cell(text: str) -> str:
    return text.replace("|", "\\|") or " "


def render() -> str:
    """The whole page."""
    out = ["# Configuration types", "",
           "<!-- Written by tools/config_tables.py from the declarations in src/rpsdt_cosim/scenario/"
           "transfer_tables.py and specimen_tables.py; do not edit by hand. -->", "",
           "Every `[transfer.*]` table of a scenario is read at load into a frozen dataclass of the scenario "
           "layer (`rpsdt_cosim.scenario.transfer_tables`, `.specimen_tables`); each key is declared once with "
           "its type, unit, bounds and default, and that declaration checks the file (`rpsdt-cosim validate` "
           "names the file, the key and the closest valid name or the bound, exit 2, before any FMU is "
           "opened), types the value the transfer system gets, and writes this page. Units are SI; \"1\" is "
           "a ratio; a default \"(see meaning)\" is derived or absent, as the meaning says.", ""]
    for title, cls, note in TABLES:
        out += [f"## {title}", "", f"`{cls.__name__}`. {note}", "",
                "| key | type | unit | bounds | default | meaning |", "|---|---|---|---|---|---|"]
        for key, kind, unit, bounds, default, doc in setting_rows(cls):
            out.append(f"| `{key}` | {kind} | {_cell(unit)} | {_cell(bounds)} | {_cell(default)} | {_cell(doc)} |")
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="only compare with docs/configuration.md")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        if not DOC.is_file() or DOC.read_text() != text:
            print(f"{DOC} is out of date: run PYTHONPATH=src python3 tools/config_tables.py", file=sys.stderr)
            return 1
        return 0
    DOC.write_text(text)
    print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
