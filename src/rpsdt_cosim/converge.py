"""``rpsdt-cosim converge SCENARIO``: the scenario at a ladder of contact steps h_c, its headline metrics per
step, the Richardson estimate of their limit and a verdict.

The ladder halves h_c (default: the scenario's h_c, /2, /4, /8), runs each rung (ideal transfer unless
``--transfer emulated``) and tabulates: contact phases, peak contact force and its phase, the docked
contact-force scatter (median over 0.25 s windows of contact phases of at least 0.5 s of the force's
standard deviation about a straight line in the window: the 40 Hz limit cycle of the hold shows here),
the first contact phases' peaks, the interface energy error ratio and the lab time. The Richardson
estimate from the three finest rungs f1 (finest), f2, f3 is f1 + (f1 - f2) / (2^p - 1) with the observed
order p = log2((f3 - f2) / (f2 - f1)) (clamped to 0.5..4; p = 1 when the differences do not shrink). The
verdict: the scenario's own h_c is converged when its count metrics equal the finest rung's and its peak
force and docked scatter are within the tolerance of the finest rung's (and scatter within 1.5x).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rpsdt_cosim.errors import RpsdtError, ScenarioError

if TYPE_CHECKING:  # the CLI imports this module to build its parser: no master stack for that
    from rpsdt_cosim.master.history import RunHistory

WINDOW_S = 0.25
DOCKED_MIN_S = 0.5
N_EARLY = 3


def docked_scatter_n(history: RunHistory) -> float | None:
    """Median over 0.25 s windows of long contact phases of the force's scatter about a line (N)."""
    ps = [p for p in history.pseudosteps if p.phase == "contact"]
    if not ps:
        return None
    t = np.array([p.t for p in ps])
    k = np.array([p.contact_index for p in ps])
    f = np.linalg.norm(np.array([p.wrench_b_sim[:3] for p in ps]), axis=1)
    out: list[float] = []
    for idx in np.unique(k):
        sel = k == idx
        tt, ff = t[sel], f[sel]
        if tt[-1] - tt[0] < DOCKED_MIN_S:
            continue
        for j in range(int((tt[-1] - tt[0]) // WINDOW_S)):
            w = (tt >= tt[0] + WINDOW_S * j) & (tt < tt[0] + WINDOW_S * (j + 1))
            if np.count_nonzero(w) < 4:
                continue
            c = np.polyfit(tt[w], ff[w], 1)
            out.append(float(np.std(ff[w] - np.polyval(c, tt[w]))))
    return float(np.median(out)) if out else None


def early_peaks_n(history: RunHistory, n: int = N_EARLY) -> list[float]:
    """Peak contact force of each of the first ``n`` contact phases (N)."""
    peaks: dict[int, float] = {}
    for p in history.pseudosteps:
        if p.phase == "contact":
            f = math.hypot(*p.wrench_b_sim[:3])
            peaks[p.contact_index] = max(peaks.get(p.contact_index, 0.0), f)
    return [peaks[k] for k in sorted(peaks)[:n]]


def headline(summary: dict[str, Any], history: RunHistory | None) -> dict[str, Any]:
    """The metrics the converge table shows, from a run's summary and history."""
    row: dict[str, Any] = {
        "n_contact_phases": summary.get("n_contact_phases"),
        "peak_contact_force_n": summary.get("peak_contact_force_n"),
        "peak_contact_phase": summary.get("peak_contact_phase"),
        "interface_energy_error_rel": summary.get("interface_energy_error_rel"),
        "estimated_lab_time_h": (summary.get("estimated_lab_time_s") or 0.0) / 3600.0,
        "n_pseudo_steps": summary.get("n_pseudo_steps"),
    }
    if history is not None:
        row["docked_scatter_n"] = docked_scatter_n(history)
        row["early_peaks_n"] = early_peaks_n(history)
    return row


def richardson(values: list[float]) -> tuple[float, float] | None:
    """(limit, observed order) from values at h, h/2, h/4, ... (finest last); None with fewer than 3."""
    if len(values) < 3:
        return None
    f3, f2, f1 = values[-3:]
    d_coarse, d_fine = f3 - f2, f2 - f1
    if d_fine == 0.0:
        return f1, math.inf
    ratio = d_coarse / d_fine
    p = math.log2(ratio) if ratio > 1.0 else 1.0
    p = min(4.0, max(0.5, p))
    return f1 - d_fine / (2.0**p - 1.0), p


@dataclass
class Verdict:
    converged: bool
    reasons: list[str] = field(default_factory=list)


def verdict(rows: list[dict[str, Any]], tolerance: float) -> Verdict:
    """Is the first rung (the scenario's h_c) converged against the last (the finest)?"""
    first, ref = rows[0], rows[-1]
    v = Verdict(True)
    for key in ("n_contact_phases", "peak_contact_phase"):
        if first.get(key) != ref.get(key):
            v.converged = False
            v.reasons.append(f"{key} {first.get(key)} against {ref.get(key)} at the finest h_c")
    p0, p1 = first.get("peak_contact_force_n"), ref.get("peak_contact_force_n")
    if p0 and p1 and abs(p0 - p1) > tolerance * abs(p1):
        v.converged = False
        v.reasons.append(f"peak force {p0:.0f} N is {100 * (p0 / p1 - 1):+.1f} % off the finest ({p1:.0f} N)")
    s0, s1 = first.get("docked_scatter_n"), ref.get("docked_scatter_n")
    if s0 is not None and s1 is not None and s0 > 1.5 * s1:
        v.converged = False
        v.reasons.append(f"docked scatter {s0:.0f} N is above 1.5x the finest ({s1:.0f} N): a limit cycle")
    return v


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, list):
        return "/".join(f"{x / 1000:.2f}" for x in value) + " kN"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


COLUMNS = (("h_c_ms", "h_c (ms)"), ("n_contact_phases", "phases"), ("peak_contact_force_n", "peak (N)"),
           ("peak_contact_phase", "peak phase"), ("docked_scatter_n", "docked std (N)"),
           ("early_peaks_n", "early peaks"), ("interface_energy_error_rel", "E_err/E"),
           ("estimated_lab_time_h", "lab (h)"))


def table_text(rows: list[dict[str, Any]]) -> str:
    head = "| " + " | ".join(c[1] for c in COLUMNS) + " |"
    lines = [head, "|" + "---|" * len(COLUMNS)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c[0])) for c in COLUMNS) + " |")
    return "\n".join(lines)


def run_ladder(path: Path, ladder_s: list[float], overrides: list[str], out_dir: Path,
               strict: bool = True) -> list[dict[str, Any]]:
    """One row of headline metrics per rung. A rung that does not complete raises ``RpsdtError`` when
    ``strict``; otherwise its row (of the run so far) carries the status, for a baseline to flag."""
    from rpsdt_cosim.runner import run_scenario
    from rpsdt_cosim.scenario.load import load_scenario

    rows = []
    for h in ladder_s:
        sc = load_scenario(path, [*overrides, f"steps.h_c={h!r}"])
        outcome = run_scenario(sc, out_dir / f"h_c_{h * 1e3:g}ms", figures=False, progress=False)
        if strict and outcome.status != "completed":
            raise RpsdtError(f"{path}: the run at h_c = {h:g} s ended '{outcome.status}': {outcome.message}")
        row = {"status": outcome.status, **headline(outcome.summary, outcome.history)}
        row["h_c_ms"] = h * 1e3
        rows.append(row)
        print(f"converge: h_c = {h * 1e3:g} ms done ({outcome.summary.get('wall_time_s', 0):.1f} s)", file=sys.stderr)
    return rows


def converge_figure(rows: list[dict[str, Any]], path: Path) -> Path:
    from rpsdt_cosim.report._mpl import pyplot

    plt = pyplot()
    h = [r["h_c_ms"] for r in rows]
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4))
    for ax, key, label in zip(axes, ("peak_contact_force_n", "docked_scatter_n", "interface_energy_error_rel"),
                              ("peak contact force (N)", "docked force std (N)", "interface energy error ratio"),
                              strict=True):
        y = [r.get(key) for r in rows]
        pts = [(a, b) for a, b in zip(h, y, strict=True) if b is not None]
        if pts:
            ax.plot(*zip(*pts, strict=True), "o-")
        ax.set_xscale("log")
        ax.set_xlabel("h_c (ms)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def ladder_overrides(overrides: list[str], transfer: str | None) -> list[str]:
    """The overrides every rung runs with: the transfer (ideal unless asked), no figures, no reference."""
    return [*overrides, f"transfer.kind={transfer or 'ideal'}", "outputs.figures=false",
            "outputs.reference_experiment=false"]


def default_ladder(path: Path, overrides: list[str], levels: int) -> list[float]:
    """The scenario's h_c and ``levels - 1`` halvings (s)."""
    from rpsdt_cosim.scenario.load import load_scenario

    h0 = load_scenario(path, overrides).steps.h_c_ticks * 1e-9
    return [h0 / 2**k for k in range(levels)]


def ladder_result(rows: list[dict[str, Any]], tolerance: float) -> dict[str, Any]:
    """The ladder's rows, verdict, reasons and Richardson estimates, JSON-ready (``converge.json``, and what
    a ``regress`` converge baseline compares)."""
    v = verdict(rows, tolerance)
    est: dict[str, Any] = {}
    for key in ("peak_contact_force_n", "docked_scatter_n"):
        vals = [x for r in rows if isinstance(x := r.get(key), float)]
        fit = richardson(vals) if len(vals) == len(rows) else None
        if fit is not None:
            est[key] = {"limit": fit[0], "order": fit[1] if math.isfinite(fit[1]) else None}
    return {"rows": rows, "converged": v.converged, "reasons": v.reasons, "tolerance": tolerance,
            "richardson": est}


def report_text(result: dict[str, Any]) -> str:
    rows = result["rows"]
    text = [table_text(rows), ""]
    for key, fit in result["richardson"].items():
        order = "inf" if fit["order"] is None else f"{fit['order']:.2g}"
        text.append(f"Richardson limit of {key}: {fit['limit']:.4g} (observed order {order})")
    text.append(f"verdict: h_c = {rows[0]['h_c_ms']:g} ms is "
                + ("converged" if result["converged"] else "NOT converged")
                + f" against h_c = {rows[-1]['h_c_ms']:g} ms (tolerance {100 * result['tolerance']:g} %)"
                + ("" if result["converged"] else ": " + "; ".join(result["reasons"])))
    return "\n".join(text)


def check_ladder(ladder: list[float], where: str) -> None:
    if len(ladder) < 2 or any(not (h > 0.0) for h in ladder):
        raise ScenarioError(f"{where}: a ladder needs at least two steps, each > 0 (s), coarse first; got {ladder}.")


def converge_cli(args: argparse.Namespace) -> int:
    from rpsdt_cosim.scenario.load import load_scenario

    path = Path(args.scenario)
    overrides = ladder_overrides(list(args.set or []), args.transfer)
    try:
        sc = load_scenario(path, overrides)
        ladder = [float(x) for x in args.h_c] if args.h_c else default_ladder(path, overrides, args.levels)
        check_ladder(ladder, "converge --h-c")
        out = Path(args.out) if args.out else Path("runs") / f"converge_{sc.name}"
        rows = run_ladder(path, ladder, overrides, out)
    except RpsdtError as exc:
        print(f"rpsdt-cosim: {exc}", file=sys.stderr)
        return exc.exit_code
    result = ladder_result(rows, args.tolerance)
    report = report_text(result)
    print(report)
    (out / "converge.txt").write_text(report + "\n", encoding="utf-8")
    (out / "converge.json").write_text(json.dumps(result, indent=1, default=float), encoding="utf-8")
    converge_figure(rows, out / "converge.png")
    return 0 if result["converged"] else 1


def add_parser(sub: Any) -> None:
    p = sub.add_parser("converge", help="run a scenario at a ladder of contact steps h_c and judge convergence")
    p.add_argument("scenario")
    p.add_argument("--h-c", nargs="+", type=float, metavar="S",
                   help="the ladder of h_c (s), coarse first; default: halvings")
    p.add_argument("--levels", type=int, default=4, help="rungs of the default ladder (h_c, h_c/2, ...)")
    p.add_argument("--transfer", choices=("ideal", "emulated"), help="transfer system (default ideal)")
    p.add_argument("--tolerance", type=float, default=0.03, help="relative tolerance on the peak force")
    p.add_argument("--out", help="output folder (default runs/converge_<scenario>)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a scenario value")
