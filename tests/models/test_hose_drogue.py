"""The hose_drogue FMU through fmpy: validity, trim against hand physics, catenary, hose waves, states.

The model (models/hose_drogue/): a lumped-mass hose of n_seg tension-only segments pinned at the tow
point p = [-21.14, 0, 0.5] m of a tanker at 200 m/s and 8000 m (rho = 0.525 kg/m^3), the drogue a rigid
body on a damped ball joint at the hose end. Hand physics used below:

* drogue drag D = 1/2 rho V^2 C_D pi D^2/4 = 2455 N (Ro & Kamman 2010 parameter set: ~2.45 kN);
* in the trim the whole hose and drogue are in static balance, so the drum tension is the vector sum of
  every load on them: drogue drag, weights and the hose's aero, recomputed here from the output node
  positions with an independent implementation of the drag laws (normal: smooth-cylinder curve in Re;
  tangential: Choo & Casarella 1971);
* with no air, a hose pinned at both ends hangs as the elastic catenary (Irvine, Cable Structures, 1981);
* transverse waves travel at sqrt(T/mu) (about 25 m/s, so about 1.07 s along the 27 m hose) and reflect
  inverted at the fixed drum end.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import ModelDescription
from fmpy.simulation import instantiate_fmu
from fmpy.validation import validate_fmu
from scipy.optimize import fsolve

from rpsdt_cosim.fmu import build
from rpsdt_cosim.fmu.build import build_models

ROOT = Path(__file__).resolve().parents[2]
V, RHO, T_AIR, G = 200.0, 0.525, 236.2, 9.81  # m/s, kg/m^3, K, m/s^2 (model.toml defaults)
TOW = np.array([-21.14, 0.0, 0.5])  # m
LENGTH, MU, RADIUS, EA = 27.0, 4.09, 0.0336, 1.0e6  # m, kg/m, m, N
M_DROGUE, D_DROGUE, CD_DROGUE = 29.5, 0.61, 0.8  # kg, m, -
N_DEFAULT = 20
DRAG = 0.5 * RHO * V**2 * CD_DROGUE * math.pi * D_DROGUE**2 / 4.0  # N, 2455
CN_ALPHA = 0.3  # canopy normal-force slope per rad (model.toml default)
# Trim: the canopy's drag and normal force (slope C_D + C_N_alpha together) at the CP, 0.45 m aft of the
# joint, against the drogue's weight at its CG, 0.20 m aft: tan(pitch) = 0.20 m g / (0.45 D (1 + C_Na / C_D)).
TRIM_PITCH = math.atan2(0.20 * M_DROGUE * G, 0.45 * DRAG * (1.0 + CN_ALPHA / CD_DROGUE))
# The normal force at that incidence, tanker frame: q A C_Na sin(pitch), normal to the axis, toward -z (lift).
NORMAL = DRAG * CN_ALPHA / CD_DROGUE * math.sin(TRIM_PITCH) * np.array(
    [-math.sin(TRIM_PITCH), 0.0, -math.cos(TRIM_PITCH)])


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, ModelDescription, Path]:
    (result,) = build_models(ROOT, ["hose_drogue"])
    folder = tmp_path_factory.mktemp("hose_drogue")
    extract(str(result.fmu_path), str(folder))
    return folder, read_model_description(str(result.fmu_path)), result.fmu_path


class HoseDrogue:
    """One instance through FMU2Slave, initialized with the given parameters, stepped at ``dt``."""

    def __init__(self, unzipped: tuple[Path, ModelDescription, Path], dt: float = 1e-3, **start: float | bool) -> None:
        folder, md, _ = unzipped
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        types = {v.name: v.type for v in md.modelVariables}
        self.fmu: FMU2Slave = instantiate_fmu(str(folder), md)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in start.items():
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean}
            setter[types[name]]([self.vr[name]], [value])
        self.fmu.exitInitializationMode()
        self.n = int(self.fmu.getInteger([self.vr["n_seg"]])[0])
        self.dt, self.t = dt, 0.0
        self.ticks = 0

    def reals(self, *names: str) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def nodes(self) -> np.ndarray:
        """(n_seg + 1, 3) node positions in the tanker frame, m (row 0 = tow point, last = ball joint)."""
        k = range(1, self.n + 2)
        xyz = self.reals(*[f"hose_{a}[{i}]" for a in "xyz" for i in k])
        return xyz.reshape(3, self.n + 1).T

    def tensions(self) -> np.ndarray:
        return self.reals(*[f"hose_tension[{j}]" for j in range(1, self.n + 1)])

    def step(self, **inputs: float) -> None:
        for name, value in inputs.items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.doStep(self.t, self.dt)
        self.ticks += 1
        self.t = self.ticks * self.dt

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


Factory = Callable[..., HoseDrogue]


@pytest.fixture
def make(unzipped: tuple[Path, ModelDescription, Path]) -> Iterator[Factory]:
    """make(**start values) -> an initialized HoseDrogue, freed after the test."""
    made: list[HoseDrogue] = []

    def factory(**start: float | bool) -> HoseDrogue:
        made.append(HoseDrogue(unzipped, **start))
        return made[-1]

    yield factory
    for instance in made:
        instance.close()


# ---- the drag laws, written again from their sources (hd_aero.c documents them) ----------------------

CN_TABLE = np.array([[0.0, 10.0], [1.0, 2.8], [2.0, 1.45], [3.0, 1.0], [4.0, 1.15], [4.5, 1.2], [5.0, 1.2],
                     [5.3, 1.1], [5.5, 0.5], [5.7, 0.3], [6.0, 0.35], [6.5, 0.55], [7.0, 0.7]])


def air_viscosity(temperature: float) -> float:
    """Sutherland's law, Pa s."""
    return 1.716e-5 * (temperature / 273.15) ** 1.5 * (273.15 + 110.4) / (temperature + 110.4)


def segment_aero(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Aero force (N, tanker frame) on a resting hose segment from node a to node b in the 200 m/s air."""
    d, nu = 2 * RADIUS, air_viscosity(T_AIR) / RHO
    length = float(np.linalg.norm(b - a))
    e = (b - a) / length
    v_air = np.array([-V, 0.0, 0.0])
    v_t = (v_air @ e) * e
    v_n = v_air - v_t
    re_n, re_t = max(np.linalg.norm(v_n) * d / nu, 1.0), max(np.linalg.norm(v_t) * d / nu, 1.0)
    c_n = np.interp(math.log10(re_n), CN_TABLE[:, 0], CN_TABLE[:, 1])
    c_f = 0.55 / math.sqrt(re_t) + 0.084 / re_t ** (1 / 3)
    return 0.5 * RHO * length * d * (c_n * np.linalg.norm(v_n) * v_n + c_f * math.pi * np.linalg.norm(v_t) * v_t)


# ---- tests ---------------------------------------------------------------------------------------------

def test_fmu_validates_and_runs_in_simulate_fmu(unzipped: tuple[Path, ModelDescription, Path]) -> None:
    _, md, fmu_path = unzipped
    assert validate_fmu(str(fmu_path)) == []
    assert md.coSimulation is not None and md.coSimulation.canGetAndSetFMUstate
    result = simulate_fmu(str(fmu_path), stop_time=0.2, output_interval=1e-2,
                          output=["drogue_x", "drogue_z", "drogue_pitch", "tension_drum", "tension_end"])
    assert len(result) == 21
    assert np.ptp(result["drogue_x"]) < 1e-6 and np.ptp(result["drogue_z"]) < 1e-6
    assert 2400.0 < result["tension_end"][-1] < result["tension_drum"][-1] < 4000.0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="links with GNU ld's --no-undefined")
def test_the_fmus_sources_rebuild_elsewhere_with_every_model_file(
        unzipped: tuple[Path, ModelDescription, Path], tmp_path: Path) -> None:
    """sources/ holds all of models/hose_drogue's C files: a library linked from them has no undefined symbol."""
    with zipfile.ZipFile(unzipped[2]) as zf:
        zf.extractall(tmp_path, [n for n in zf.namelist() if n.startswith("sources/")])
    sources = tmp_path / "sources"
    c_files = re.findall(r'<SourceFile name="([^"]+)"', (sources / "buildDescription.xml").read_text())
    assert {"model.c", "hd_aero.c", "hd_dynamics.c", "hd_trim.c"} <= set(c_files)
    done = subprocess.run(["cc", *build.CFLAGS, "-fPIC", "-shared", "-Wl,--no-undefined", "-o",
                           str(tmp_path / "rebuilt.so"), *c_files, "-lm"],
                          cwd=sources, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr


def test_trim_against_hand_physics(make: Factory) -> None:
    hd = make()
    n = hd.n
    p = hd.nodes()
    body_mass = M_DROGUE + MU * LENGTH / n / 2  # the last half segment rides on the drogue (model.c)
    drag, t_drum, t_end, pitch, trim_pitch = hd.reals("drogue_drag", "tension_drum", "tension_end",
                                                      "drogue_pitch", "trim_pitch")
    # drogue drag: 1/2 rho V^2 C_D A
    assert drag == pytest.approx(DRAG, rel=1e-9) and 2440.0 < DRAG < 2470.0
    # hose end: carries drogue drag and drogue weight (plus half the last segment's weight and aero)
    assert t_end == pytest.approx(math.hypot(DRAG - NORMAL[0], M_DROGUE * G + NORMAL[2]), rel=0.01)
    # drum: the vector sum of every load on hose and drogue (half of segment 1's aero goes to the drum)
    aero = [segment_aero(p[j - 1], p[j]) for j in range(1, n + 1)]
    loads = (np.array([-DRAG, 0.0, (MU * LENGTH - MU * LENGTH / n / 2 + M_DROGUE) * G]) + NORMAL + sum(aero)
             - aero[0] / 2)
    assert t_drum == pytest.approx(float(np.linalg.norm(loads)), rel=0.005)
    # ... which lies between the drogue drag and drag + hose weight + the hose's largest possible aero load
    hose_weight = MU * LENGTH * G
    assert DRAG < t_drum < DRAG + hose_weight + M_DROGUE * G + sum(float(np.linalg.norm(a)) for a in aero)
    assert 2600.0 < t_drum < 3200.0  # a few kN (measured 2777 N)
    # the drum-end segment points along the total load; the node-0 end of the hose is pinned at the tow point
    seg1 = (p[0] - p[1]) / np.linalg.norm(p[0] - p[1])
    assert np.degrees(np.arccos(np.clip(seg1 @ (-loads / np.linalg.norm(loads)), -1, 1))) < 0.05
    assert np.allclose(p[0], TOW, atol=1e-12)
    # trail: below and behind the tow point, hose 3..20 deg below horizontal (measured 7.1 at the drogue to
    # 12.2 at the drum, the chord 10.8); at the drogue end the angle is atan(weight / drag) of the drogue body
    angles = np.degrees(np.arctan2(np.diff(p[:, 2]), -np.diff(p[:, 0])))
    assert np.all((angles > 3.0) & (angles < 20.0)) and np.all(np.abs(p[:, 1]) < 1e-12)
    assert angles[-1] == pytest.approx(math.degrees(math.atan2(body_mass * G + NORMAL[2], DRAG - NORMAL[0])),
                                       abs=0.5)
    chord = np.degrees(math.atan2(p[-1, 2] - TOW[2], TOW[0] - p[-1, 0]))
    assert 5.0 < chord < 15.0 and 25.0 < TOW[0] - p[-1, 0] < 27.2
    # the drogue weathervanes: its axis is tilted up by TRIM_PITCH = 2.2 deg (3.0 deg with drag alone)
    assert pitch == pytest.approx(trim_pitch, abs=1e-12)
    assert trim_pitch == pytest.approx(TRIM_PITCH, abs=1e-9)
    # frame D: the joint 0.25 m ahead of the reference point along x_D, the CG 0.05 m ahead
    x_d = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    ref, cg, bj = hd.reals("drogue_x", "drogue_y", "drogue_z"), hd.reals("cg_x", "cg_y", "cg_z"), p[-1]
    assert np.allclose(bj - ref, 0.25 * x_d, atol=1e-9) and np.allclose(cg - ref, 0.05 * x_d, atol=1e-9)
    quat = hd.reals("drogue_qw", "drogue_qx", "drogue_qy", "drogue_qz")
    assert np.allclose(quat, [math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0], atol=1e-12)


@pytest.mark.parametrize("start", [{}, {"n_seg": 60}, {"fuel_filled": True}, {"integrator": 1},
                                   {"airflow_on": False}])
def test_zero_input_keeps_the_trim(make: Factory, start: dict[str, float | bool]) -> None:
    hd = make(**start)
    names = ("drogue_x", "drogue_y", "drogue_z", "drogue_qw", "drogue_qx", "drogue_qy", "drogue_qz")
    pose0, nodes0, tension0 = hd.reals(*names), hd.nodes(), hd.reals("tension_drum", "tension_end")
    worst_m = worst_rad = 0.0
    for _ in range(2000):  # 2 s
        hd.step()
        pose = hd.reals(*names)
        worst_m = max(worst_m, float(np.abs(pose[:3] - pose0[:3]).max()))
        # rotation angle between the attitudes (quaternions: Euler angles lock at the still-air pitch of 90 deg)
        worst_rad = max(worst_rad, 2.0 * math.acos(min(1.0, abs(float(pose[3:] @ pose0[3:])))))
    assert worst_m < 1e-3 and math.degrees(worst_rad) < 0.01  # brief; measured ~1e-13 m, ~1e-14 rad
    assert np.abs(hd.nodes() - nodes0).max() < 1e-6
    assert hd.reals("tension_drum", "tension_end") == pytest.approx(tension0, rel=1e-6)


def elastic_catenary(span: float, n: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Nodes (x aft of the left end, z down, m) of an elastic catenary of LENGTH, MU, EA between two points at
    equal height ``span`` apart, at unstretched arc lengths s = k LENGTH/n; and H, V of the left support (N)."""
    w = MU * G

    def shape(h: float, v: float, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = h * s / EA + h / w * (np.arcsinh(v / h) - np.arcsinh((v - w * s) / h))
        z = (v * s - w * s**2 / 2) / EA + h / w * (np.sqrt(1 + (v / h) ** 2) - np.sqrt(1 + ((v - w * s) / h) ** 2))
        return x, z

    def closure(hv: np.ndarray) -> list[float]:
        x, z = shape(hv[0], hv[1], np.array([LENGTH]))
        return [float(x[0]) - span, float(z[0])]

    h, v = fsolve(closure, [500.0, w * LENGTH / 2], xtol=1e-13)
    x, z = shape(h, v, np.linspace(0.0, LENGTH, n + 1))
    return x, z, h, v


@pytest.mark.parametrize(("n_seg", "tolerance_m"), [(20, 0.01), (60, 0.0015)])
def test_still_air_hose_pinned_at_both_ends_hangs_as_the_elastic_catenary(
        make: Factory, n_seg: int, tolerance_m: float) -> None:
    span = 24.0  # m, between the tow point and the pinned end at the same height; 27 m of hose sags 5.4 m
    hd = make(n_seg=n_seg, airflow_on=False, end_pinned=True, pin_x=TOW[0] - span, pin_y=TOW[1], pin_z=TOW[2])
    x, z, h, v = elastic_catenary(span, n_seg)
    expected = np.column_stack([TOW[0] - x, np.zeros_like(x), TOW[2] + z])
    nodes = hd.nodes()
    # lumping the weight on the nodes costs O(L0^2): measured 6.8 mm at 20 segments, 0.75 mm at 60 (sag 5.44 m)
    assert np.abs(nodes - expected).max() < tolerance_m
    s_mid = LENGTH / n_seg / 2  # segment 1's tension is the catenary's at its midpoint
    assert hd.reals("tension_drum")[0] == pytest.approx(math.hypot(h, v - MU * G * s_mid), rel=0.002)
    # it is an equilibrium of the dynamics, not only of the start-up solver: it holds for 2 s
    for _ in range(2000):
        hd.step()
    assert np.abs(hd.nodes() - nodes).max() < 1e-6


def test_a_pin_far_beyond_the_hose_length_warns_of_the_strain(unzipped: tuple[Path, ModelDescription, Path]) -> None:
    folder, md, _ = unzipped
    messages: list[tuple[int, str]] = []
    fmu = instantiate_fmu(str(folder), md, debug_logging=True,  # warnings are logged when logging is on
                          logger=lambda env, name, status, cat, msg: messages.append((status, msg.decode())))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setBoolean([vr["end_pinned"], vr["airflow_on"]], [True, False])
        fmu.setReal([vr["pin_x"]], [TOW[0] - 40.0])  # 27 m of hose must stretch ~48 % to reach
        fmu.exitInitializationMode()  # an elastic solution exists, but it is no hose
    finally:
        fmu.freeInstance()
    fmi2_warning = 1
    assert any(status == fmi2_warning and "stretched by" in m and "pin position" in m for status, m in messages)


def test_a_step_beyond_the_stability_limit_warns(unzipped: tuple[Path, ModelDescription, Path]) -> None:
    folder, md, _ = unzipped
    messages: list[tuple[int, str]] = []
    fmu = instantiate_fmu(str(folder), md, debug_logging=True,
                          logger=lambda env, name, status, cat, msg: messages.append((status, msg.decode())))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal([vr["h"]], [4e-3])  # RK4 limit for the 733 rad/s axial mode: 3.8 ms
        fmu.exitInitializationMode()
    finally:
        fmu.freeInstance()
    assert any(status == 1 and "stability limit" in m and "733 rad/s" in m for status, m in messages), messages


def test_an_impulse_on_the_drogue_sends_a_wave_up_the_hose_that_reflects_at_the_drum(
        make: Factory) -> None:
    hd = make()
    n = hd.n
    p0 = hd.nodes()
    tension = hd.tensions()
    # predicted travel times from the ball joint (node n) to each node, at sqrt(T/mu) segment by segment
    seg_time = np.linalg.norm(np.diff(p0, axis=0), axis=1) / np.sqrt(tension / MU)
    to_node = np.concatenate([np.cumsum(seg_time[::-1])[::-1], [0.0]])  # to_node[k]: joint -> node k
    t_hose = to_node[0]
    assert 1.0 < t_hose < 1.15  # ~25 m/s along 27 m
    # unit normals of the trimmed hose in its vertical plane, pointing down-aft (the push direction)
    tangent = np.gradient(p0, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.column_stack([tangent[:, 2], np.zeros(n + 1), -tangent[:, 0]])
    assert normal[-1, 2] > 0.9
    displacement, times = [], []
    while hd.t < 2.6 - 1e-9:
        hd.step(contact_fz=1000.0 if hd.t < 0.02 - 1e-9 else 0.0)  # 20 N s downward on the drogue
        displacement.append(np.einsum("ij,ij->i", hd.nodes() - p0, normal))
        times.append(hd.t)
    u, t = np.array(displacement), np.array(times)
    # incident wave: arrival where the displacement first exceeds 1 mm (the drogue moves ~0.1 m)
    arrival = np.array([t[np.argmax(u[:, k] > 1e-3)] for k in range(1, n)])
    assert np.all(np.abs(arrival / to_node[1:n] - 1.0) < 0.15)  # measured within 8 % (early near the joint)
    assert arrival[0] == pytest.approx(to_node[1], rel=0.15)  # the node next to the drum: 1.015 s for 1.018 s
    arc_from_joint = np.concatenate([np.cumsum(np.linalg.norm(np.diff(p0, axis=0), axis=1)[::-1])[::-1], [0.0]])
    speed = np.polyfit(arrival, arc_from_joint[1:n], 1)[0]  # m/s, fitted over nodes 1..n-1
    assert speed == pytest.approx(float(np.mean(np.sqrt(tension / MU))), rel=0.15)  # measured 25.26 vs 25.31 m/s
    # reflection: the joint, recovering from the push, slows down smoothly until the wave reflected (inverted)
    # at the fixed drum end arrives, 2 t_hose after the push, and speeds it up again
    v_joint = np.gradient(u[:, -1], t)
    recovering = (t > 0.5) & (t < 1.6)
    i_peak = int(np.argmin(np.where(recovering, v_joint, np.inf)))  # fastest recovery (toward -normal)
    searched = t < 2.45  # fixed window: up to 15 % past 2 t_hose
    i_turn = i_peak + int(np.argmax(np.where(searched, v_joint, -np.inf)[i_peak:]))
    assert t[i_turn] == pytest.approx(2 * t_hose, rel=0.15)  # measured 2.06 s for 2.14 s
    rise = v_joint[i_turn] - v_joint[i_turn:].min()  # the reflected wave speeds the joint up again
    assert rise > 0.3 * (v_joint[i_turn] - v_joint[i_peak])


def pitch_overshoot(hd: HoseDrogue) -> float:
    """The drogue's pitch response to a 50 ms, 400 N m nose-down moment pulse: the first overshoot past
    the trim over the first excursion (a second-order mode's exp(-pi zeta / sqrt(1 - zeta^2)))."""
    trim = float(hd.reals("drogue_pitch")[0])
    tip = []
    while hd.t < 0.8 - 1e-9:
        hd.step(contact_my=-400.0 if hd.t < 0.05 - 1e-9 else 0.0)
        tip.append(trim - float(hd.reals("drogue_pitch")[0]))
    x = np.array(tip)
    k_peak = int(np.argmax(np.abs(x)))
    return float(-np.min(np.sign(x[k_peak]) * x[k_peak:]) / abs(x[k_peak]))


def test_the_ball_joint_damper_damps_the_drogue_pitch_mode_at_half_critical(make: Factory) -> None:
    # model.toml sets the damper to a damping ratio of 0.5 (the paper: oscillations "die down quickly"):
    # overshoot exp(-pi 0.5 / sqrt(0.75)) = 16.3 %; the air alone damps the mode far less.
    def zeta(overshoot: float) -> float:
        return -math.log(overshoot) / math.hypot(math.pi, math.log(overshoot))

    assert zeta(pitch_overshoot(make())) == pytest.approx(0.5, abs=0.03)
    assert zeta(pitch_overshoot(make(joint_damping=0.0))) < 0.3


def test_fmu_state_round_trip_is_bit_identical(make: Factory) -> None:
    hd = make()
    names = ("drogue_x", "drogue_z", "drogue_pitch", "tension_drum", "tension_end", "bj_z")
    for _ in range(100):
        hd.step(contact_fz=800.0, contact_my=150.0)
    saved, t_saved, ticks_saved = hd.fmu.getFMUstate(), hd.t, hd.ticks
    blob = hd.fmu.serializeFMUstate(saved)

    def run_on() -> np.ndarray:
        for _ in range(300):
            hd.step(contact_fz=-400.0, contact_my=0.0)
        return np.concatenate([hd.reals(*names), hd.nodes().ravel()])

    first = run_on()
    hd.fmu.setFMUstate(saved)
    hd.t, hd.ticks = t_saved, ticks_saved
    hd.fmu.setReal([hd.vr["contact_fz"], hd.vr["contact_my"]], [800.0, 150.0])
    assert np.array_equal(run_on(), first)
    restored = hd.fmu.deSerializeFMUstate(blob)
    hd.fmu.setFMUstate(restored)
    hd.t, hd.ticks = t_saved, ticks_saved
    assert np.array_equal(run_on(), first)
    hd.fmu.freeFMUstate(saved)
    hd.fmu.freeFMUstate(restored)
