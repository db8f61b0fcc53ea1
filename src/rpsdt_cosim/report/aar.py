"""The AAR probe-drogue hit's figures (paper Section IV, Figs. 8-10, and the drogue's pitch) and the series.

Axes: the tanker frame has x forward, y right, z down; the drogue frame x forward along the drogue's
axis, z down when trimmed, origin on the axis in the coupling's aft face (the contact wrench's moment
reference point). Times are simulation time from the start of the run.

Quantities are read through the hose-drogue substructure's output roles, so a user's own hose FMU only
has to map its variables: ``pitch`` (drogue pitch, rad), ``cg_x/y/z`` and ``bj_x/y/z`` (drogue CG and
ball joint, tanker frame, m), ``tension_drum`` and ``tension_end`` (N). The hose shape is taken from
recorded array outputs ``hose_x[i]`` and ``hose_z[i]``. The metrics are in :mod:`rpsdt_cosim.kinds.aar`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from rpsdt_cosim.master.history import RunHistory
from rpsdt_cosim.report._mpl import finish, pyplot, save
from rpsdt_cosim.report.phases import contact_phases
from rpsdt_cosim.scenario.model import Scenario


class AarSeries:
    """The hose substructure's role series over the run."""

    def __init__(self, sc: Scenario, history: RunHistory) -> None:
        self.sub = sc.bodies[sc.body_b].substructure
        self.roles = sc.substructure(self.sub).outputs
        self.history = history
        self.t = history.time_array()

    def has(self, role: str) -> bool:
        return role in self.roles

    def role(self, role: str) -> np.ndarray:
        return self.history.series(self.sub, self.roles[role])

    def hose_shape(self) -> tuple[np.ndarray, np.ndarray] | None:
        names = self.history.output_names[self.sub]
        xs = sorted((int(m.group(1)), i) for i, n in enumerate(names) if (m := re.fullmatch(r"hose_x\[(\d+)\]", n)))
        zs = sorted((int(m.group(1)), i) for i, n in enumerate(names) if (m := re.fullmatch(r"hose_z\[(\d+)\]", n)))
        if not xs or len(xs) != len(zs):
            return None
        data = np.asarray(self.history.outputs[self.sub])
        return data[:, [i for _, i in xs]], data[:, [i for _, i in zs]]


def aar_figures(sc: Scenario, history: RunHistory, out_dir: Path, events: Mapping[str, Any] | None = None
                ) -> list[Path]:
    """The drogue's pitch, Figs. 8-10 of the paper and the hose shape through the run.

    ``events`` may hold ``first_contact_time_s``, ``latch_time_s`` and ``receiver_stop_time_s`` (the AAR
    summary's keys) to mark on the time axes.
    """
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    s = AarSeries(sc, history)
    ev = dict(events or {})
    phases = [(p.start_s, p.end_s) for p in contact_phases(history)]
    written: list[Path] = []
    if s.has("pitch"):
        tip = np.degrees(s.role("pitch"))
        fig, ax = plt.subplots(figsize=(7, 4))
        _shade(ax, phases)
        ax.plot(s.t, tip[0] - tip, lw=1, color="k", label="tip from trim (nose down +)")
        _mark(ax, ev)
        finish(ax, "time from start of run (s)", "drogue pitch perturbation (deg)",
               "Drogue tip about its y axis (grey: contact phases)", fontsize=8)
        save(fig, out_dir / "drogue_pitch.png", written=written)
    if all(s.has(r) for r in ("cg_x", "cg_z", "bj_x", "bj_z")):
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for ax, axis, what in zip(axes, "xyz", ("forward", "right", "down"), strict=True):
            _shade(ax, phases)
            for name, label in (("cg", "drogue CG"), ("bj", "ball joint")):
                if s.has(f"{name}_{axis}"):
                    v = s.role(f"{name}_{axis}")
                    ax.plot(s.t, v - v[0], label=label)
            ax.set_ylabel(f"{axis} - {axis}(0) (m, +{what})")
            ax.grid(alpha=0.3)
        _mark(axes[0], ev)
        axes[0].legend(fontsize=8)
        axes[0].set_title("Fig. 8: drogue CG and ball joint, tanker frame (x fwd, y right, z down)")
        axes[-1].set_xlabel("time from start of run (s)")
        save(fig, out_dir / "fig8_drogue_trajectory.png", written=written)
    if history.pseudosteps:
        written.append(_fig9(history, phases, ev, out_dir))
    if s.has("tension_drum") or s.has("tension_end"):
        fig, ax = plt.subplots(figsize=(7, 4))
        _shade(ax, phases)
        for role, label in (("tension_drum", "drum exit (fixed end)"), ("tension_end", "hose end (drogue)")):
            if s.has(role):
                ax.plot(s.t, s.role(role) / 1e3, label=label, lw=1)
        _mark(ax, ev)
        finish(ax, "time from start of run (s)", "hose tension (kN)", "Fig. 10: hose tension", fontsize=8)
        save(fig, out_dir / "fig10_hose_tension.png", written=written)
    shape = s.hose_shape()
    if shape is not None:
        xs, zs = shape
        fig, ax = plt.subplots(figsize=(8, 4))
        picks = np.linspace(0, len(s.t) - 1, 9).astype(int)
        cmap = plt.get_cmap("viridis")
        for k, i in enumerate(picks):
            ax.plot(xs[i], zs[i], color=cmap(k / (len(picks) - 1)), lw=1, label=f"t = {s.t[i]:.2f} s")
        ax.invert_yaxis()
        finish(ax, "x, tanker frame (m, forward)", "z (m, down)", "Hose shape through the run", fontsize=7, ncol=3)
        save(fig, out_dir / "hose_shape.png", written=written)
    return written


def _fig9(history: RunHistory, phases: list[tuple[float, float]], ev: Mapping[str, Any], out_dir: Path) -> Path:
    """Contact wrench of every pseudostep: the whole run, and a zoom on the first contacts.

    Lines join consecutive pseudosteps of one contact phase only (NaN breaks them across free phases).
    """
    plt = pyplot()
    t = np.array([p.t for p in history.pseudosteps])
    w = np.array([p.wrench_b_sim for p in history.pseudosteps]) / 1e3
    in_phase = np.zeros(len(t), dtype=int) - 1
    for k, (a, b) in enumerate(phases):
        in_phase[(t >= a) & (t <= b + 1e-9)] = k
    # A break wherever the phase index changes or a pseudostep is outside every contact phase.
    brk = np.r_[True, in_phase[1:] != in_phase[:-1]] | (in_phase < 0)
    order = np.argsort(t, kind="stable")
    rows_t: list[float] = []
    rows_w: list[np.ndarray] = []
    for k in order:
        if brk[k] and rows_t:
            rows_t.append(np.nan)
            rows_w.append(np.full(6, np.nan))
        rows_t.append(t[k])
        rows_w.append(w[k] if in_phase[k] >= 0 else np.full(6, np.nan))
    tt, ww = np.array(rows_t), np.array(rows_w)
    t0 = phases[0][0] if phases else float(t[0])
    stop = ev.get("receiver_stop_time_s") or (t0 + 0.5)
    zoom = (t0 - 0.01, float(stop) + 0.05)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex="col",
                             gridspec_kw={"width_ratios": (2, 3)})
    for col, window in enumerate((None, zoom)):
        ax_f, ax_m = axes[0, col], axes[1, col]
        for ax in (ax_f, ax_m):
            _shade(ax, phases)
            ax.grid(alpha=0.3)
        for i, name in enumerate(("Fx", "Fy", "Fz")):
            ax_f.plot(tt, ww[:, i], lw=1, label=name)
        for i, name in enumerate(("Mx", "My", "Mz")):
            ax_m.plot(tt, ww[:, 3 + i], lw=1, label=name)
        if window is not None:
            ax_f.set_xlim(*window)
            _mark(ax_f, ev)
        ax_m.set_xlabel("time from start of run (s)")
    axes[0, 0].set_ylabel("force on the drogue (kN)")
    axes[1, 0].set_ylabel("moment (kN m)")
    axes[0, 0].set_title("whole run")
    axes[0, 1].set_title("first contacts (zoom)")
    axes[0, 1].legend(ncol=3, fontsize=8)
    axes[1, 1].legend(ncol=3, fontsize=8)
    fig.suptitle("Fig. 9: contact wrench on the drogue, drogue frame (x fwd along the axis, z down); "
                 "moments about the frame origin,\non the drogue axis in the coupling's aft face. "
                 "Grey: contact phases; no lines across free phases", fontsize=9)
    return save(fig, out_dir / "fig9_contact_wrench.png")


def _shade(ax: Any, phases: list[tuple[float, float]]) -> None:
    for a, b in phases:
        ax.axvspan(a, b, color="0.85", lw=0, zorder=0)


def _mark(ax: Any, ev: Mapping[str, Any]) -> None:
    for key, label, style in (("first_contact_time_s", "first contact", "--"), ("latch_time_s", "latched", "-"),
                              ("receiver_stop_time_s", "receiver stopped", ":")):
        value = ev.get(key)
        if value is not None:
            ax.axvline(float(value), color="C3", ls=style, lw=1, label=label)
