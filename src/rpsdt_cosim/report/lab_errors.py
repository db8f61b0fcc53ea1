"""What a lab-day planner checks of the error budget: tracking error (true against what the robot's own
encoders report), joint torques against their ratings, and the payload compensation error at full scale.
Also the per-pseudostep log behind them (``lab_errors.csv``, ``joint_loads.csv``)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from rpsdt_cosim.report._mpl import pyplot, save
from rpsdt_cosim.transfer.imperfections import JointLoadLog


def write_lab_error_log(out_dir: Path, rows: list[dict[str, Any]], loads: JointLoadLog) -> None:
    """``lab_errors.csv`` (one row per trial) and ``joint_loads.csv`` (one row per motion: peak and settled)."""
    if rows:
        with (out_dir / "lab_errors.csv").open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    if loads.rows:
        with (out_dir / "joint_loads.csv").open("w", newline="") as fh:
            writer2 = csv.writer(fh)
            writer2.writerow(["t_lab_s", *(f"peak {lab} N m" for lab in loads.labels),
                              *(f"settled {lab} N m" for lab in loads.labels)])
            for r in loads.rows:
                writer2.writerow([r["t_lab_s"], *r["peak_nm"], *r["settled_nm"]])


def lab_error_figures(rows: list[dict[str, Any]], loads: JointLoadLog, out_dir: Path) -> list[Path]:
    """``tracking_error.png``, ``joint_torques.png`` and ``compensation_error.png``."""
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    t = np.array([r["sim_time_s"] for r in rows])
    paths: list[Path] = []
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax1.plot(t, 1e6 * np.array([r["tracking_error_m"] for r in rows]), ".", ms=2, label="true (external reference)")
    ax1.plot(t, 1e6 * np.array([r["apparent_error_m"] for r in rows]), ".", ms=2, label="apparent (robot encoders)")
    ax1.set_ylabel("position error (µm)")
    ax1.legend(fontsize=8)
    ax2.plot(t, [r["tracking_error_deg"] for r in rows], ".", ms=2)
    ax2.plot(t, [r["apparent_error_deg"] for r in rows], ".", ms=2)
    ax2.set_ylabel("rotation error (°)")
    ax2.set_xlabel("simulation time (s)")
    save(fig, out_dir / "tracking_error.png", written=paths)
    if loads.rows:
        fig, ax = plt.subplots(figsize=(7, 4))
        peaks = np.array([r["peak_nm"] for r in loads.rows]) / loads.ratings_nm[None, :]
        lab_t = np.array([r["t_lab_s"] for r in loads.rows]) / 3600.0
        for j, label in enumerate(loads.labels):
            ax.plot(lab_t, 100.0 * peaks[:, j], lw=0.8, label=label)
        ax.axhline(100.0 * loads.warn_fraction, color="orange", ls="--", lw=0.8, label="warning")
        ax.axhline(100.0 * loads.stop_fraction, color="red", ls="--", lw=0.8, label="safe stop")
        ax.set_xlabel("lab time (h)")
        ax.set_ylabel("peak joint torque (% of rating)")
        ax.legend(fontsize=7, ncol=3)
        save(fig, out_dir / "joint_torques.png", written=paths)
    comp = np.array([r["compensation_error_sim_n"] for r in rows])
    if np.any(comp):
        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(t, comp, ".", ms=2)
        ax.set_xlabel("simulation time (s)")
        ax.set_ylabel("gravity compensation error,\nfull scale (N)")
        save(fig, out_dir / "compensation_error.png", written=paths)
    return paths
