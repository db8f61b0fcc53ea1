"""The ``aar`` scenario kind: the probe-drogue hit of paper Section IV, its summary metrics and figures.

Time base: simulation time from the start of the run (the trimmed hose, the receiver still closing);
``first_contact_time_s`` says when the hit begins, and every ``*_delay_s`` is measured from it. Pitch
angles are the drogue's tip about its y axis relative to its trimmed attitude, positive nose down (the
way a hit at 12 o'clock tips it). Every key is documented in docs/aar.md:

* ``drogue_max_pitch_deg`` -- the largest tip (signed, deg) from first contact to the end of the run.
* ``first_swing_peak_deg``, ``first_swing_peak_time_s`` -- the first swing: the largest tip reached
  before the tip falls back by :data:`SWING_REVERSAL_DEG` (or a fifth of the peak, if larger); its time
  is where the rotation reverses. ``first_swing_reversed`` says whether it did before the end.
* ``receiver_stop_time_s`` -- the end of the receiver's deceleration (first contact + its ``decel_time``
  start value, when the receiver has one).
* ``cg_first_motion_x`` (``"-X"``/``"+X"``) and ``cg_first_motion_x_m`` -- the sign and size of the drogue
  CG's x displacement when it first exceeds :data:`CG_MOTION_THRESHOLD_M` after first contact.
  ``cg_first_motion_joint_x_m`` / ``cg_first_motion_pivot_x_m`` split it into the ball joint's own x
  motion and the CG's x motion about the joint (the pivoting), at that time.
* ``tension_wave_arrival_drum_s`` -- when the drum tension first changes by 2 % after first contact (the
  axial wave, at sqrt(EA/mu), arrives long before the transverse one at sqrt(T/mu)).
* ``pitch_turning_points`` -- ``[t, tip]`` of the first swing's peak and the turning points after it (a
  turn counts once the tip has come back :data:`TURN_DEG`), at most :data:`TURNS_KEPT`;
  ``pitch_half_swing_ratio`` -- the second half swing's height over the first's (peak to the first trough,
  trough to the next crest): below 1 the oscillation about the ball joint decays, and
  ``pitch_oscillation_damped`` says whether each of the next three half swings is lower than the first.
* ``tension_drum_peak_time_s`` -- the largest drum tension once a transverse wave could have reached the
  fixed end (:data:`WAVE_ONE_WAY_S` after first contact): the waves at the fixed end.
* ``hose_whip_time_s`` -- the largest hose-end tension once the reflected wave could be back at the drogue
  (:data:`WHIP_EARLIEST_S` after first contact): the whip at the drogue; ``hose_whip_tension_n`` its value;
  ``pitch_whip_deg`` / ``pitch_whip_time_s`` -- the drogue's largest tip in that window.
* ``tension_drops_at_contacts`` / ``tension_drops_checked`` -- of the contacts that began with a taut
  hose end (> 100 N), how many lowered the hose-end tension while they lasted.
* the docking keys of :mod:`rpsdt_cosim.kinds._aar_docking` (``latch_time_s``, ``latched``, ``coupled``, ...).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rpsdt_cosim.kinds._aar_docking import docking_metrics
from rpsdt_cosim.kinds.base import RunResult, ScenarioKind
from rpsdt_cosim.master.history import RunHistory
from rpsdt_cosim.report.aar import AarSeries
from rpsdt_cosim.report.figures import ReferenceTrace
from rpsdt_cosim.report.phases import ContactPhase, contact_phases
from rpsdt_cosim.scenario.model import Scenario

#: The first swing has reversed once the tip is this far (deg) below its running maximum.
SWING_REVERSAL_DEG = 1.0

#: A transverse wave runs up the 27 m hose at sqrt(T / mu) = sqrt(2.5 kN / 4.09 kg/m) = 24.7 m/s in
#: 1.09 s (measured by an impulse in tests/models/test_hose_drogue.py): the drum's wave peak is looked
#: for from this long after first contact (s), a little less to allow a crest in a taut phase.
WAVE_ONE_WAY_S = 1.0

#: The whip at the drogue is the wave reflected at the drum, back after the round trip (s).
WHIP_EARLIEST_S = 2.0 * WAVE_ONE_WAY_S

#: A turning point of the tip counts once the tip has come back by this much (deg): noise and the
#: hose's high modes wiggle by less.
TURN_DEG = 0.2

#: Turning points kept in ``pitch_turning_points`` (the first swing's peak and the ones after it).
TURNS_KEPT = 6

#: A drum-tension change larger than this fraction of the steady tension marks the wave's arrival.
WAVE_THRESHOLD = 0.02

#: The CG's first motion is its x displacement when it first exceeds this (m).
CG_MOTION_THRESHOLD_M = 1e-3

#: A contact that begins with less hose-end tension than this (N) cannot show a drop.
TAUT_N = 100.0


def aar_metrics(sc: Scenario, history: RunHistory, probe_in_drogue: np.ndarray | None) -> dict[str, Any]:
    """The summary metrics of the 12 o'clock hit (keys: the module docstring)."""
    s = AarSeries(sc, history)
    phases = contact_phases(history)
    stop = s.t[-1] if s.t.size else 0.0
    t0 = phases[0].start_s if phases else None
    out: dict[str, Any] = {
        "contact_losses": sum(1 for p in phases if p.end_s < stop - 1e-12),
        "peak_contact_phase": (max(phases, key=lambda p: p.peak_force_n).index if phases else None),
        "first_contact_time_s": t0,
    }
    decel = sc.substructure(sc.bodies[sc.body_a].substructure).start.get("decel_time") \
        if sc.bodies[sc.body_a].substructure else None
    out["receiver_stop_time_s"] = float(t0 + float(decel)) if t0 is not None and decel is not None else None
    if s.has("pitch"):
        tip = np.degrees(s.role("pitch"))
        tip = tip[0] - tip  # tipping perturbation, positive nose down (about the drogue's -Y)
        out["drogue_max_abs_pitch_change_deg"] = float(np.max(np.abs(tip)))
        out.update(_swing(s.t, tip, t0))
        out.update(_oscillation(s.t, tip, out.get("first_swing_peak_time_s"), t0))
    if s.has("cg_x") and t0 is not None:
        out.update(_cg_first_motion(s.t, s.role("cg_x"), t0, s.role("bj_x") if s.has("bj_x") else None))
    if s.has("tension_drum"):
        out.update(_drum(s.t, s.role("tension_drum"), t0))
    if s.has("tension_end"):
        end = s.role("tension_end")
        out["hose_tension_end_steady_n"] = float(end[0])
        out["hose_tension_end_min_n"] = float(end.min())
        if t0 is not None:
            out.update(_whip_at_drogue(s.t, end, t0))
            out.update(_drops(s.t, end, phases))
    docking = docking_metrics(sc, history)
    if not docking:  # no pose outputs: only where the probe ended, as before the latch existed
        docking = {"coupled": False, "latched": None, "latch_time_s": None}
    out.update(docking)
    return out


def _swing(t: np.ndarray, tip_deg: np.ndarray, t0: float | None) -> dict[str, Any]:
    """The largest tip after first contact and the first swing's peak and reversal."""
    if t0 is None or t.size < 2:
        return {"drogue_max_pitch_deg": 0.0, "first_swing_peak_deg": None, "first_swing_peak_time_s": None,
                "first_swing_reversed": False}
    after = np.flatnonzero(t >= t0)
    seg, ts = tip_deg[after], t[after]
    k_max = int(np.argmax(np.abs(seg)))
    out: dict[str, Any] = {"drogue_max_pitch_deg": float(seg[k_max])}
    sign = 1.0 if seg[k_max] >= 0.0 else -1.0  # the swing's direction is the largest excursion's
    v = sign * seg
    peak, k_peak, reversed_ = v[0], 0, False
    for k in range(1, len(v)):
        if v[k] > peak:
            peak, k_peak = v[k], k
        elif peak - v[k] > max(SWING_REVERSAL_DEG, 0.2 * peak) and peak > SWING_REVERSAL_DEG:
            reversed_ = True
            break
    out.update({"first_swing_peak_deg": float(sign * peak), "first_swing_peak_time_s": float(ts[k_peak]),
                "first_swing_reversed": reversed_})
    return out


def turning_points(x: np.ndarray, k0: int, turn: float) -> list[int]:
    """Indices of the turning points of ``x`` from index ``k0`` (itself one, a maximum if ``x`` falls after
    it): each the extreme before ``x`` comes back from it by more than ``turn``."""
    out = [k0]
    k_ext, rising = k0, False  # after the first swing's peak the tip falls
    for k in range(k0 + 1, len(x)):
        if (x[k] > x[k_ext]) if rising else (x[k] < x[k_ext]):
            k_ext = k
        elif abs(x[k] - x[k_ext]) > turn:
            out.append(k_ext)
            k_ext, rising = k, not rising
    return out


def _oscillation(t: np.ndarray, tip_deg: np.ndarray, t_peak: float | None, t0: float | None) -> dict[str, Any]:
    """The oscillation about the ball joint after the first swing, and the drogue's tip in the whip window."""
    out: dict[str, Any] = {"pitch_turning_points": [], "pitch_half_swing_ratio": None,
                           "pitch_oscillation_damped": None}
    if t_peak is None or t0 is None:
        return out
    k0 = int(np.searchsorted(t, t_peak))
    sign = 1.0 if tip_deg[k0] >= 0.0 else -1.0
    turns = turning_points(sign * tip_deg, k0, TURN_DEG)
    out["pitch_turning_points"] = [[float(t[k]), float(tip_deg[k])] for k in turns[:TURNS_KEPT]]
    heights = np.abs(np.diff(tip_deg[turns]))
    if heights.size >= 2 and heights[0] > 0.0:
        out["pitch_half_swing_ratio"] = float(heights[1] / heights[0])
        out["pitch_oscillation_damped"] = bool(np.all(heights[1:4] < heights[0]))
    late = np.flatnonzero(t > t0 + WHIP_EARLIEST_S)
    if late.size:
        k = int(late[np.argmax(np.abs(tip_deg[late]))])
        out["pitch_whip_deg"], out["pitch_whip_time_s"] = float(tip_deg[k]), float(t[k])
    return out


def _cg_first_motion(t: np.ndarray, cg_x: np.ndarray, t0: float, bj_x: np.ndarray | None) -> dict[str, Any]:
    """The CG's first x motion after first contact and, with the ball joint's track, its two parts: the
    joint's own motion and the CG's about the joint (the pivoting the paper credits with the -X)."""
    i0 = max(int(np.searchsorted(t, t0)) - 1, 0)
    base = float(cg_x[i0])
    moved = np.flatnonzero((t >= t0) & (np.abs(cg_x - base) > CG_MOTION_THRESHOLD_M))
    if not moved.size:
        return {"cg_first_motion_x": None, "cg_first_motion_x_m": 0.0, "cg_first_motion_time_s": None}
    i1 = int(moved[0])
    d = float(cg_x[i1] - base)
    out: dict[str, Any] = {"cg_first_motion_x": "-X" if d < 0.0 else "+X", "cg_first_motion_x_m": d,
                           "cg_first_motion_time_s": float(t[i1]),
                           "cg_min_x_change_m": float(np.min(cg_x[t >= t0] - base))}
    if bj_x is not None:
        out["cg_first_motion_joint_x_m"] = float(bj_x[i1] - bj_x[i0])
        out["cg_first_motion_pivot_x_m"] = float((cg_x[i1] - bj_x[i1]) - (cg_x[i0] - bj_x[i0]))
    return out


def _drum(t: np.ndarray, drum: np.ndarray, t0: float | None) -> dict[str, Any]:
    steady = float(drum[0])
    out: dict[str, Any] = {"hose_tension_drum_steady_n": steady, "hose_tension_drum_min_n": float(drum.min()),
                           "tension_wave_arrival_drum_s": None}
    if t0 is None:
        return out
    moved = np.flatnonzero((t > t0) & (np.abs(drum - steady) > WAVE_THRESHOLD * abs(steady)))
    if moved.size:
        out["tension_wave_arrival_drum_s"] = float(t[moved[0]])
        out["tension_wave_delay_s"] = float(t[moved[0]] - t0)
    late = t > t0 + WAVE_ONE_WAY_S
    if np.any(late):
        k = int(np.argmax(np.where(late, drum, -np.inf)))
        out["tension_drum_peak_time_s"] = float(t[k])
        out["tension_drum_peak_delay_s"] = float(t[k] - t0)
        window = (t > t0) & (t < t[k])
        out["hose_tension_mean_before_drum_peak_n"] = float(drum[window].mean()) if np.any(window) else steady
    return out


def _whip_at_drogue(t: np.ndarray, end: np.ndarray, t0: float) -> dict[str, Any]:
    late = t > t0 + WHIP_EARLIEST_S
    if not np.any(late):
        return {}
    k = int(np.argmax(np.where(late, end, -np.inf)))
    return {"hose_whip_time_s": float(t[k]), "hose_whip_delay_s": float(t[k] - t0),
            "hose_whip_tension_n": float(end[k])}


def _drops(t: np.ndarray, end: np.ndarray, phases: list[ContactPhase]) -> dict[str, Any]:
    checked = dropped = 0
    for phase in phases:
        i = int(np.searchsorted(t, phase.start_s))
        before = end[i - 1] if i > 0 else end[0]
        during = end[(t >= phase.start_s) & (t <= phase.end_s)]
        if before > TAUT_N and during.size:
            checked += 1
            dropped += int(during.min() < before)
    return {"tension_drops_at_contacts": dropped, "tension_drops_checked": checked}


class AarKind(ScenarioKind):
    name = "aar"

    def metrics(self, sc: Scenario, result: RunResult) -> dict[str, Any]:
        return aar_metrics(sc, result.history, result.probe_in_drogue)

    def figures(self, sc: Scenario, history: RunHistory, out_dir: Path,
                reference: ReferenceTrace | None) -> list[Path]:
        from rpsdt_cosim.report.aar import aar_figures

        return aar_figures(sc, history, out_dir, aar_metrics(sc, history, None))


KIND = AarKind()
