"""Figures like the paper's: Fig. 7(a)-(c) for the drop test. Only this package imports matplotlib."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rpsdt_cosim.master.history import RunHistory
from rpsdt_cosim.report._mpl import finish, pyplot, save
from rpsdt_cosim.report.droplabels import labels_for, spring_contact, spring_stiffness
from rpsdt_cosim.report.phases import contact_phases
from rpsdt_cosim.scenario.model import Scenario


@dataclass(frozen=True)
class ReferenceTrace:
    """The reference (the drop-rig model as filmed, or a measured trajectory): plate height and derived force."""

    t_s: np.ndarray
    z_m: np.ndarray
    force_n: np.ndarray
    label: str = "drop-rig model (filmed at 1500 frames/s)"


def _pseudo_arrays(history: RunHistory) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    ps = history.pseudosteps
    t = np.array([p.t for p in ps])
    gap = np.array([p.gap_m for p in ps])
    fz = np.array([p.wrench_b_sim[2] for p in ps])
    idx = np.array([p.contact_index for p in ps])
    return t, gap, fz, idx


def droptest_figures(history: RunHistory, z_series: np.ndarray, out_dir: Path,
                     reference: ReferenceTrace | None = None, sc: Scenario | None = None) -> list[Path]:
    """Write fig7a_trajectory.png, fig7b_first_impact_force.png, fig7c_force_deformation.png.

    With the scenario the curves are named for its transfer system and specimen, and a linear-spring
    specimen gets its closed-form answer drawn beside the run.
    """
    plt = pyplot()
    names = labels_for(sc)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = history.time_array()
    written: list[Path] = []

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, z_series, label=names.run, lw=1.2)
    if reference is not None:
        ax.plot(reference.t_s, reference.z_m, ".", ms=1.5, label=reference.label, alpha=0.6)
    finish(ax, "pseudo time (s)", "plate height z (m)", "(a) plate trajectory")
    save(fig, out_dir / "fig7a_trajectory.png", 130, written)

    phases = contact_phases(history)
    pt, gap, fz, idx = _pseudo_arrays(history)
    fig, ax = plt.subplots(figsize=(7, 4))
    if phases:
        first = phases[0]
        margin = 0.2 * (first.end_s - first.start_s)
        sel = (pt >= first.start_s - margin) & (pt <= first.end_s + margin)
        ax.plot((pt[sel] - first.start_s) * 1e3, fz[sel], "-o", ms=2, label=names.force)
        spring = spring_contact(sc, history, first.start_s)
        if spring is not None:
            tc = np.linspace(0.0, first.end_s - first.start_s + margin, 400)
            ax.plot(tc * 1e3, spring.force(tc), "k--", lw=1.0,
                    label=f"closed form (k = {spring.k:g} N/m, impact {abs(spring.v_impact):.3f} m/s)")
        if reference is not None and sc is not None:  # the filmed force, its peak = the summary's key
            from rpsdt_cosim.report.first_impact import draw_reference

            draw_reference(ax, first.start_s, (first.start_s - 3 * margin, first.end_s + 5 * margin),
                           reference.t_s, reference.z_m, reference.force_n,
                           float(sc.bodies[sc.body_a].dimensions_m[0]), reference.label.split(" (")[0])
    finish(ax, "time from first touch (ms)", "contact force (N)", "(b) contact force on first impact")
    save(fig, out_dir / "fig7b_first_impact_force.png", 130, written)

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for k in range(1, min(4, len(phases)) + 1):
        sel = (idx == k) & (gap <= 0.0)
        ax.plot(-gap[sel] * 1e3, fz[sel], "-", lw=1.2, label=f"contact {k}")
    k_spring = spring_stiffness(sc)
    if k_spring is not None and np.any(gap <= 0.0):
        d = np.linspace(0.0, float(-gap.min()), 50)
        ax.plot(d * 1e3, float(k_spring) * d, "k--", lw=1.0, label=f"closed form F = k d (k = {k_spring:g} N/m)")
    finish(ax, names.deformation, "contact force (N)", "(c) force against deformation, first four contacts")
    save(fig, out_dir / "fig7c_force_deformation.png", 130, written)
    return written


def generic_figures(history: RunHistory, out_dir: Path) -> list[Path]:
    """Every recorded output of every substructure against time, and the contact wrench."""
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    t = history.time_array()
    written: list[Path] = []
    for sub, names in history.output_names.items():
        fig, ax = plt.subplots(figsize=(7, 4))
        data = np.asarray(history.outputs[sub])
        for i, name in enumerate(names[:12]):
            ax.plot(t, data[:, i], label=name)
        finish(ax, "pseudo time (s)", title=f"substructure {sub}", fontsize=7)
        save(fig, out_dir / f"substructure_{sub}.png", 110, written)
    fig, ax = plt.subplots(figsize=(7, 4))
    wrench = np.asarray(history.force_b)
    for i, name in enumerate(("fx", "fy", "fz")):
        ax.plot(t, wrench[:, i], label=name)
    finish(ax, "pseudo time (s)", "contact force on body B (N)")
    save(fig, out_dir / "contact_force.png", 110, written)
    return written
