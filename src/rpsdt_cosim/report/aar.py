"""The AAR probe-drogue hit's metrics and figures (paper Section IV, Figs. 8-10).

Quantities are read through the hose-drogue substructure's output roles, so a user's own hose FMU only
has to map its variables: ``pitch`` (drogue pitch, rad), ``cg_x/y/z`` and ``bj_x/y/z`` (drogue CG and
ball joint, tanker frame, m), ``tension_drum`` and ``tension_end`` (N). The hose shape is taken from
recorded array outputs ``hose_x[i]`` and ``hose_z[i]``.

``drogue_max_pitch_deg`` is the paper's "peak perturbation" of the tipping about the ball joint: the tip
angle (nose down positive, relative to the trimmed attitude) where the first swing after contact turns
back. ``tension_wave_arrival_drum_s`` is when the drum tension first changes by 2 % after first contact
(the axial wave, at sqrt(EA/mu), arrives long before the transverse one at sqrt(T/mu)).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from rpsdt_cosim.master.history import RunHistory
from rpsdt_cosim.report._mpl import pyplot
from rpsdt_cosim.report.summary import contact_phases
from rpsdt_cosim.scenario.model import Scenario

#: Smoothing window for finding where the drogue's first swing turns back (s).
SWING_SMOOTHING_S = 0.05

#: The whip is looked for this long after first contact at the earliest (s): a transverse wave needs
#: about 2 s to run up 27 m of hose and back at the trimmed tension.
WHIP_EARLIEST_S = 1.0

#: A drum-tension change larger than this fraction of the steady tension marks the wave's arrival.
WAVE_THRESHOLD = 0.02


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


def aar_metrics(sc: Scenario, history: RunHistory, probe_in_drogue: np.ndarray | None) -> dict[str, Any]:
    """The summary metrics of the 12 o'clock hit (see the module docstring for the roles used)."""
    s = AarSeries(sc, history)
    phases = contact_phases(history)
    stop = s.t[-1] if s.t.size else 0.0
    out: dict[str, Any] = {
        "contact_losses": sum(1 for p in phases if p.end_s < stop - 1e-12),
        "peak_contact_phase": (max(phases, key=lambda p: p.peak_force_n).index if phases else None),
        "first_contact_time_s": phases[0].start_s if phases else None,
    }
    if s.has("pitch"):
        tip = np.degrees(s.role("pitch"))
        tip = tip[0] - tip  # tipping perturbation, positive nose down (about the drogue's -Y)
        out["drogue_max_pitch_deg"] = _first_swing_peak(s.t, tip, phases[0].start_s if phases else None)
        out["drogue_max_abs_pitch_change_deg"] = float(np.max(np.abs(tip)))
    if s.has("tension_drum"):
        drum = s.role("tension_drum")
        steady = float(drum[0])
        out["hose_tension_drum_steady_n"] = steady
        out["hose_tension_drum_min_n"] = float(drum.min())
        out["tension_wave_arrival_drum_s"] = None
        if phases:
            t0 = phases[0].start_s
            moved = np.flatnonzero((s.t > t0) & (np.abs(drum - steady) > WAVE_THRESHOLD * abs(steady)))
            if moved.size:
                out["tension_wave_arrival_drum_s"] = float(s.t[moved[0]])
                out["tension_wave_delay_s"] = float(s.t[moved[0]] - t0)
            # The whip: the largest drum tension once the first transverse wave could have come back.
            late = s.t > t0 + WHIP_EARLIEST_S
            if np.any(late):
                k = int(np.argmax(np.where(late, drum, -np.inf)))
                out["hose_whip_time_s"] = float(s.t[k])
                out["hose_whip_delay_s"] = float(s.t[k] - t0)
                window = (s.t > t0) & (s.t < s.t[k])
                out["hose_tension_mean_before_whip_n"] = float(drum[window].mean()) if np.any(window) else steady
    if s.has("tension_end"):
        end = s.role("tension_end")
        out["hose_tension_end_steady_n"] = float(end[0])
        out["hose_tension_end_min_n"] = float(end.min())
    out["coupled"] = bool(probe_in_drogue is not None and _in_coupling(probe_in_drogue))
    return out


def _first_swing_peak(t: np.ndarray, tip_deg: np.ndarray, t_contact: float | None) -> float:
    """The tip angle where the first swing after contact turns back (the paper's "peak ~7 deg").

    The first local extremum of the tipping perturbation after first contact that exceeds 0.5 deg; the
    largest perturbation if it never turns.
    """
    if t_contact is None or t.size < 3:
        return 0.0
    # Smooth over 50 ms so the contact's own chatter is not taken for the swing turning back.
    dt = float(np.median(np.diff(t)))
    width = max(1, round(SWING_SMOOTHING_S / dt))
    smooth = np.convolve(tip_deg, np.ones(width) / width, mode="same")
    after = np.flatnonzero(t >= t_contact)
    seg = smooth[after]
    for k in range(1, len(seg) - 1):
        if abs(seg[k]) > 0.5 and (seg[k] - seg[k - 1]) * (seg[k + 1] - seg[k]) < 0:
            return float(seg[k])
    return float(seg[np.argmax(np.abs(seg))]) if seg.size else 0.0


def _in_coupling(tip_in_drogue: np.ndarray) -> bool:
    """The nozzle tip sits at the coupling's aft face, inside its bore radius (full-scale drogue frame)."""
    from rpsdt_cosim.transfer.specimen.geometry import COUPLING_DIAMETER_M

    x, y, z = (float(v) for v in tip_in_drogue)
    return x > -0.05 and math.hypot(y, z) < 0.5 * COUPLING_DIAMETER_M


def aar_figures(sc: Scenario, history: RunHistory, out_dir: Path) -> list[Path]:
    """Figs. 8-10 of the paper and the hose shape through the run."""
    plt = pyplot()
    out_dir.mkdir(parents=True, exist_ok=True)
    s = AarSeries(sc, history)
    written = []
    if all(s.has(r) for r in ("cg_x", "cg_z", "bj_x", "bj_z")):
        fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
        for ax, axis in zip(axes, "xyz", strict=True):
            for name, label in (("cg", "drogue CG"), ("bj", "ball joint")):
                if s.has(f"{name}_{axis}"):
                    v = s.role(f"{name}_{axis}")
                    ax.plot(s.t, v - v[0], label=label)
            ax.set_ylabel(f"{axis} - {axis}(0) (m)")
            ax.grid(alpha=0.3)
        axes[0].legend()
        axes[0].set_title("Fig. 8: drogue CG and ball joint, tanker frame (perturbation)")
        axes[-1].set_xlabel("time (s)")
        written.append(_save(fig, out_dir / "fig8_drogue_trajectory.png"))
    if history.pseudosteps:
        t = np.array([p.t for p in history.pseudosteps])
        w = np.array([p.wrench_b_sim for p in history.pseudosteps])
        fig, (ax_f, ax_m) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for i, name in enumerate(("Fx", "Fy", "Fz")):
            ax_f.plot(t, w[:, i] / 1e3, ".-", ms=2, label=name)
        for i, name in enumerate(("Mx", "My", "Mz")):
            ax_m.plot(t, w[:, 3 + i] / 1e3, ".-", ms=2, label=name)
        ax_f.set_ylabel("force (kN)")
        ax_m.set_ylabel("moment (kN m)")
        ax_m.set_xlabel("time (s)")
        ax_f.set_title("Fig. 9: contact forces and moments, drogue frame")
        for ax in (ax_f, ax_m):
            ax.grid(alpha=0.3)
            ax.legend(ncol=3)
        written.append(_save(fig, out_dir / "fig9_contact_wrench.png"))
    if s.has("tension_drum") or s.has("tension_end"):
        fig, ax = plt.subplots(figsize=(7, 4))
        for role, label in (("tension_drum", "drum exit"), ("tension_end", "hose end")):
            if s.has(role):
                ax.plot(s.t, s.role(role) / 1e3, label=label)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("hose tension (kN)")
        ax.set_title("Fig. 10: hose tension")
        ax.grid(alpha=0.3)
        ax.legend()
        written.append(_save(fig, out_dir / "fig10_hose_tension.png"))
    shape = s.hose_shape()
    if shape is not None:
        xs, zs = shape
        fig, ax = plt.subplots(figsize=(8, 4))
        picks = np.linspace(0, len(s.t) - 1, 9).astype(int)
        cmap = plt.get_cmap("viridis")
        for k, i in enumerate(picks):
            ax.plot(xs[i], zs[i], color=cmap(k / (len(picks) - 1)), lw=1, label=f"t = {s.t[i]:.2f} s")
        ax.invert_yaxis()
        ax.set_xlabel("x, tanker frame (m)")
        ax.set_ylabel("z (m, down)")
        ax.set_title("Hose shape through the run")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3)
        written.append(_save(fig, out_dir / "hose_shape.png"))
    return written


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    pyplot().close(fig)
    return path
