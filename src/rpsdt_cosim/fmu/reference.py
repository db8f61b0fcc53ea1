"""``<name>_ref.csv``: a stored reference result per own model, as the FMI Reference-FMUs keep one.

The reference is what ``fmpy.simulate_fmu`` gives for the FMU with its own default experiment (start
and stop time from model.toml), the start values of ``[model.reference] start`` in model.toml (so that
something happens: a push on the drogue, the receiver's trigger), in ``REF_INTERVALS`` communication steps, for
every scalar output (the hose-shape arrays of hose_drogue are left out to keep the file small). It is
written with FMPy's ``write_csv`` (shortest round-trip decimals, so reading it back is exact) into
``models/<name>/<name>_ref.csv`` by ``tools/build_fmu.py --update-ref``, and the tests check that a
rebuilt FMU, FMI 2.0 or FMI 3.0, reproduces it within :data:`REL_TOL` of each column's scale.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

#: Communication steps over the default experiment (fmpy steps at its output interval).
REF_INTERVALS = 200
#: How close a rebuilt FMU must come, relative to max(1, max |column|): well above the round-off a
#: different compiler or optimisation level could bring (FMA contraction, libm), far below physics.
REL_TOL = 1e-9


def ref_csv_path(model_dir: Path) -> Path:
    return model_dir / f"{model_dir.name}_ref.csv"


def simulate_reference(fmu: Path, model_dir: Path) -> Any:
    """The reference result of ``fmu``: a structured array with ``time`` and every scalar output."""
    from fmpy import read_model_description, simulate_fmu

    from rpsdt_cosim.fmu.codegen import load_model_spec

    md = read_model_description(str(fmu))
    start = float(md.defaultExperiment.startTime or 0.0)
    stop = float(md.defaultExperiment.stopTime)
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and "[" not in v.name]
    return simulate_fmu(str(fmu), start_time=start, stop_time=stop, output_interval=(stop - start) / REF_INTERVALS,
                        output=outputs, start_values=dict(load_model_spec(model_dir).reference_start), validate=False)


def write_reference(fmu: Path, model_dir: Path) -> Path:
    """Simulate ``fmu`` and store the result as ``model_dir/<name>_ref.csv``."""
    from fmpy.util import write_csv

    path = ref_csv_path(model_dir)
    write_csv(str(path), simulate_reference(fmu, model_dir))
    return path


def compare_with_reference(result: Any, ref: Any) -> list[str]:
    """What differs between a result and the stored reference beyond :data:`REL_TOL` (empty: it matches)."""
    problems = []
    if result.dtype.names != ref.dtype.names or len(result) != len(ref):
        return [f"columns {result.dtype.names} x {len(result)} rows, reference {ref.dtype.names} x {len(ref)}"]
    for name in ref.dtype.names:
        want, got = np.asarray(ref[name], dtype=float), np.asarray(result[name], dtype=float)
        scale = max(1.0, float(np.max(np.abs(want))))
        worst = float(np.max(np.abs(got - want)))
        if not worst <= REL_TOL * scale:
            problems.append(f"{name}: off by up to {worst:.3g} (allowed {REL_TOL * scale:.3g})")
    return problems
