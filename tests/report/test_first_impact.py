"""Fig. 7(b): the reference curve it draws is the drop-rig model as filmed, and the peak it marks (and the
largest value it shows) is the summary's ``reference.filmed_first_impact.peak_force_n``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rpsdt_cosim.report._mpl import pyplot
from rpsdt_cosim.report.first_impact import EDGE_FRAMES, draw_reference
from rpsdt_cosim.runner import load_checked
from rpsdt_cosim.validation.scenario_reference import droptest_reference

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("stop_s", [0.32, 2.0])  # a film that ends soon after the first contact, and the full one
def test_the_marked_peak_is_the_summary_key_and_the_largest_drawn(stop_s: float) -> None:
    sc = load_checked(ROOT / "scenarios" / "droptest.toml", [f"run.stop_time_s={stop_s}"])
    ref, metrics = droptest_reference(sc)  # what the run puts in summary.json["reference"]
    key = metrics["filmed_first_impact"]["peak_force_n"]
    first = metrics["contact_shapes"][0]
    t0, margin = first["start_s"], 0.2 * first["duration_s"]
    fig, ax = pyplot().subplots()
    try:
        plot = draw_reference(ax, t0, (t0 - 3 * margin, first["end_s"] + 5 * margin), ref.t_s, ref.z_m, ref.force_n,
                              0.067, "drop-rig model")
        drawn = ax.get_lines()[0].get_ydata()
    finally:
        pyplot().close(fig)
    assert plot.ref_peak_n == pytest.approx(key, abs=1e-9)
    np.testing.assert_array_equal(drawn, plot.ref_force_n)
    # The largest force the figure shows is the marked peak: filming noise outside the contact stays below it,
    # and the running mean's ends (zeros mixed in past the film's end) are not drawn.
    assert float(np.max(drawn)) == pytest.approx(key, abs=1e-9)
    assert float(np.min(drawn)) > -0.5 * key
    assert plot.ref_t_ms[-1] <= (ref.t_s[-1 - EDGE_FRAMES] - t0) * 1e3 + 1e-9
    # The model's own contact force (no filming) peaks within the filming noise of the filmed peak.
    assert abs(first["peak_force_n"] - key) < 0.05 * key
