"""Sweeps: expansion (grid, Latin hypercube), the derived `clock`, validation, Dask execution, resume.

The runs use droptest_ideal_spring.toml shortened to 0.25 s (first impact at 0.17 s), about 2 s each.
"""

from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rpsdt_cosim.cli import main
from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.sweep import ExecOptions, check_cases, clock_aim, design_points, expand, load_sweep, run_cases
from rpsdt_cosim.sweep.execute import run_case
from rpsdt_cosim.sweep.spec import ClockGeometry

ROOT = Path(__file__).resolve().parents[2]
DROP = ROOT / "scenarios" / "droptest_ideal_spring.toml"
AAR = ROOT / "scenarios" / "aar_12oclock.toml"
SHORT = '["run.stop_time_s=0.25"]'
K = "transfer.specimen.params.stiffness_n_per_m"


def write(tmp: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def test_grid_expansion_order_and_overrides(tmp_path: Path) -> None:
    path = write(tmp_path, f"""
[sweep]
base = "{DROP}"
set = {SHORT}
[parameters]
"{K}" = {{ start = 8000.0, stop = 16000.0, num = 3 }}
steps.h_c = {{ start = 1e-5, stop = 3e-5, step = 1e-5 }}
""")
    spec = load_sweep(path)
    points = design_points(spec)
    assert len(points) == 9
    assert points[0] == {K: 8000.0, "steps.h_c": 1e-5}
    assert points[1] == {K: 8000.0, "steps.h_c": 2e-5}  # the last parameter varies fastest
    assert points[-1] == {K: 16000.0, "steps.h_c": 3e-5}
    cases = expand(spec)
    assert [c.case_id for c in cases[:2]] == ["case_0001", "case_0002"]
    assert cases[4].overrides == ("run.stop_time_s=0.25", f"{K}=12000.0", "steps.h_c=2e-05")
    assert len(check_cases(spec, cases)) == 9


def test_latin_hypercube_is_stratified_and_seeded(tmp_path: Path) -> None:
    text = f"""
[sweep]
base = "{DROP}"
design = "lhs"
samples = 8
seed = {{seed}}
[parameters]
"{K}" = {{{{ start = 8000.0, stop = 16000.0 }}}}
"substructures.plate.start.c" = {{{{ values = [0.0, 5.18] }}}}
"""
    a = design_points(load_sweep(write(tmp_path, text.format(seed=7), "a.toml")))
    b = design_points(load_sweep(write(tmp_path, text.format(seed=7), "b.toml")))
    c = design_points(load_sweep(write(tmp_path, text.format(seed=8), "c.toml")))
    assert a == b and a != c
    k = np.array([p[K] for p in a])
    assert np.all((k >= 8000.0) & (k <= 16000.0))
    assert sorted(np.floor((k - 8000.0) / 1000.0).astype(int)) == list(range(8))  # one sample per stratum
    damping = [p["substructures.plate.start.c"] for p in a]
    assert damping.count(0.0) == damping.count(5.18) == 4  # a list is stratified by index


def test_clock_maths() -> None:
    geo = ClockGeometry(3.0, 0.244)
    aim12 = (-48.15018, 0.0, 5.34649)
    s, c = math.sin(math.radians(3.0)), math.cos(math.radians(3.0))
    # The axis foot is the drogue origin moved x_D = -0.16528 m along the pitched axis (aar_12oclock.toml).
    foot = np.array([-47.97236 - 0.16528 * c, 0.0, 5.58151 + 0.16528 * s])
    assert np.allclose(clock_aim(aim12, 12, geo), aim12, atol=1e-12)
    six, three, nine = (np.array(clock_aim(aim12, h, geo)) for h in (6, 3, 9))
    assert np.allclose(six - foot, -(np.array(aim12) - foot), atol=2e-5)  # the mirror below the axis
    assert six[2] > foot[2] > aim12[2]  # z down: 6 o'clock is below
    assert np.allclose(three, foot + np.array([0.0, 0.244, 0.0]), atol=2e-5)  # looking forward, 3 o'clock is +y
    assert np.allclose(nine, foot - np.array([0.0, 0.244, 0.0]), atol=2e-5)


def test_clock_and_closing_speed_overrides(tmp_path: Path) -> None:
    path = write(tmp_path, f"""
[sweep]
base = "{AAR}"
[parameters]
clock = {{ values = [12, 3] }}
closing_speed = {{ values = [2.0] }}
""")
    spec = load_sweep(path)
    twelve, three = expand(spec)
    assert "substructures.receiver.start.aim_x=-48.16689" in twelve.overrides  # the base scenario's aim
    assert "substructures.receiver.start.aim_y=0.244" in three.overrides
    assert "substructures.receiver.start.closing_speed=2.0" in three.overrides
    sc = check_cases(spec, [three])[0]
    assert sc.substructure("receiver").start["aim_y"] == pytest.approx(0.244)


@pytest.mark.parametrize(("body", "key"), [
    ('[sweep]\nbase = "nowhere.toml"\n[parameters]\nx = { values = [1] }', "sweep.base"),
    (f'[sweep]\nbase = "{DROP}"\nfoo = 1\n[parameters]\nx = {{ values = [1] }}', "sweep.foo"),
    (f'[sweep]\nbase = "{DROP}"\n[parameters]\n"run.stop_time_s" = {{ start = 0.1, stop = 0.2 }}',
     "parameters.run.stop_time_s"),
    (f'[sweep]\nbase = "{DROP}"\n[parameters]\nclock = {{ values = [3] }}', "parameters.clock"),
])
def test_bad_sweep_files_name_the_key(tmp_path: Path, body: str, key: str) -> None:
    path = write(tmp_path, body)
    with pytest.raises(ScenarioError, match=f"key '{key}'") as err:
        expand(load_sweep(path))
    assert str(path) in str(err.value)


def test_invalid_case_is_refused_before_running(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, f'[sweep]\nbase = "{DROP}"\n[parameters]\n"run.stop_time_s" = {{ values = [0.2, -1.0] }}')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "case_0002" in capsys.readouterr().err
    assert not (tmp_path / "out" / "case_0001").exists()


def _comparable(summary: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in summary.items() if k != "wall_time_s"}


@pytest.fixture(scope="module")
def dask_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("sweep")
    path = write(tmp, f'[sweep]\nbase = "{DROP}"\nset = {SHORT}\n[parameters]\n'
                      f'"{K}" = {{ values = [8000.0, 12000.0, 16000.0] }}')
    return path, tmp / "out"


def test_dask_sweep_matches_cases_run_alone(dask_sweep: tuple[Path, Path]) -> None:
    path, out = dask_sweep
    spec = load_sweep(path)
    cases = expand(spec)
    started = time.perf_counter()
    alone = [run_case(spec.base, c, out.parent / "alone" / c.case_id) for c in cases]
    serial = time.perf_counter() - started
    started = time.perf_counter()
    records = run_cases(spec.base, cases, out, ExecOptions(workers=2, progress=False))
    parallel = time.perf_counter() - started
    print(f"\n{len(cases)} cases: one after another {serial:.1f} s, on 2 Dask workers {parallel:.1f} s "
          f"(incl. cluster start), speed-up {serial / parallel:.2f}x")
    assert [r.status for r in records] == ["completed"] * 3
    for rec, ref in zip(records, alone, strict=True):
        assert rec.ran and _comparable(rec.summary) == _comparable(ref.summary)
    peaks = [r.summary["peak_contact_force_n"] for r in records]
    assert peaks == sorted(peaks)  # a stiffer specimen, a higher peak


def test_resume_runs_only_the_missing_case(dask_sweep: tuple[Path, Path]) -> None:
    path, out = dask_sweep
    spec = load_sweep(path)
    cases = expand(spec)
    shutil.rmtree(out / "case_0003")
    records = run_cases(spec.base, cases, out, ExecOptions(workers=2, progress=False))
    assert [r.case.case_id for r in records if r.ran] == ["case_0003"]
    assert all(r.status == "completed" for r in records)


def test_failed_case_is_recorded_and_sweep_finishes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # h = 1e-12 s is below the FMU's minimum for h (1e-9 s): the case fails its check against the FMU.
    path = write(tmp_path, f'[sweep]\nname = "failing"\nbase = "{DROP}"\nset = {SHORT}\n[parameters]\n'
                           '"substructures.plate.start.h" = { values = [1e-5, 1e-12] }')
    out = tmp_path / "out"
    code = main(["sweep", str(path), "--out", str(out), "--workers", "2", "--rank", "peak_contact_force_n"])
    assert code == 1
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["status"]) == ["completed", "error"]
    assert "minimum" in table["message"][1] and "substructures.plate.start.h" in table["message"][1]
    assert pd.read_csv(out / "results.csv")["case"].tolist() == ["case_0001", "case_0002"]
    assert (out / "figures" / "metric_peak_contact_force_n.png").is_file()
    printed = capsys.readouterr().out
    assert "total lab time of the 1 shortlisted case(s)" in printed
    assert "total lab time" in (out / "shortlist.txt").read_text()


def test_a_list_shaped_case_json_is_named_with_what_to_do(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, f'[sweep]\nbase = "{DROP}"\nset = {SHORT}\n[parameters]\n"{K}" = {{ values = [8000.0] }}')
    case_dir = tmp_path / "out" / "case_0001"
    case_dir.mkdir(parents=True)
    (case_dir / "case.json").write_text('[{"case": "case_0001"}]\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"{case_dir / 'case.json'}: expected a JSON object" in err and "got a list" in err
    assert f"Delete {case_dir}" in err and "Traceback" not in err
    assert not (case_dir / "summary.json").exists()  # nothing ran


def _closed_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])  # closed again when the block ends: nothing listens there


def test_a_closed_scheduler_port_is_one_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, f'[sweep]\nbase = "{DROP}"\nset = {SHORT}\n[parameters]\n"{K}" = {{ values = [8000.0] }}')
    out = tmp_path / "out"
    address = f"tcp://127.0.0.1:{_closed_port()}"
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", address]) == 2
    err = capsys.readouterr().err
    assert f"--scheduler {address}: no Dask scheduler answers there (Connection refused)" in err
    assert "dask scheduler" in err and "leave --scheduler out" in err and "Traceback" not in err
    assert not out.exists()  # refused before the sweep wrote anything
    assert main(["sweep", str(path), "--out", str(out), "--scheduler", "localhost"]) == 2
    assert "expected tcp://HOST:PORT" in capsys.readouterr().err


def test_a_port_that_answers_but_is_no_scheduler_is_one_clear_error(tmp_path: Path) -> None:
    import socket
    import threading

    from rpsdt_cosim.sweep.execute import _client

    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def answer() -> None:  # an HTTP server, say: it answers every connection with text and closes
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            with conn:
                conn.sendall(b"HTTP/1.0 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 4)

    thread = threading.Thread(target=answer, daemon=True)
    thread.start()
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        with pytest.raises(ScenarioError, match=r"no Dask scheduler answers there \(something answers"):
            _client(ExecOptions(scheduler=address))
    finally:
        stop.set()
        thread.join(2.0)
        server.close()


def _huge(tmp_path: Path, design: str) -> Path:
    """10^12 cases: six parameters of 100 values each (grid), or a Latin hypercube of 10^12 samples."""
    params = "\n".join(f'"substructures.plate.start.p{j}" = {{ start = 0.0, stop = 99.0, step = 1.0 }}'
                       for j in range(6))
    head = f'[sweep]\nbase = "{DROP}"\n' + ('design = "lhs"\nsamples = 1_000_000_000_000\nseed = 3\n'
                                           if design == "lhs" else "")
    return write(tmp_path, head + "[parameters]\n" + params, f"huge_{design}.toml")


@pytest.mark.parametrize("design", ["grid", "lhs"])
def test_a_sweep_of_10_to_the_12_cases_is_planned_in_bounded_memory(tmp_path: Path, design: str) -> None:
    import random
    import tracemalloc

    path = _huge(tmp_path, design)
    tracemalloc.start()
    try:
        plan = expand(load_sweep(path))
        assert plan.n_cases == len(plan) == 10**12
        first, last = plan[0], plan[-1]
        rng = random.Random(5)
        picks = {i: plan[i] for i in (rng.randrange(10**12) for _ in range(200))}
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20, f"{peak / 2**20:.1f} MB"
    print(f"\n{design}: 10^12 cases planned, first/last/200 random cases read, tracemalloc peak "
          f"{peak / 2**20:.2f} MB")
    key = [p.name for p in load_sweep(path).parameters]
    assert first.case_id == "case_0000000000001" and last.case_id == "case_1000000000000"
    if design == "grid":  # mixed radix, last parameter fastest
        assert [first.parameters[k] for k in key] == [0.0] * 6 and [last.parameters[k] for k in key] == [99.0] * 6
        for i, case in picks.items():
            digits = [int(case.parameters[k]) for k in key]
            assert int("".join(f"{d:02d}" for d in digits)) == i
    else:  # every value one of the listed ones, by stratified index of a permutation: i -> case is one-to-one
        for case in (first, last, *picks.values()):
            assert all(case.parameters[k] in [float(v) for v in range(100)] for k in key)
    assert plan[123_456_789].overrides == expand(load_sweep(path))[123_456_789].overrides  # the same each time


def test_the_lazy_latin_hypercube_puts_one_sample_in_every_stratum() -> None:
    from rpsdt_cosim.sweep.plan import Permutation

    for n in (1, 2, 7, 64, 1000, 4097):
        perm = Permutation(n, b"key")
        assert sorted(perm(i) for i in range(n)) == list(range(n))  # a bijection of [0, n)
    assert [Permutation(1000, b"a")(i) for i in range(5)] != [Permutation(1000, b"b")(i) for i in range(5)]


def test_a_sweep_over_the_case_limit_is_refused_at_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["sweep", str(_huge(tmp_path, "grid")), "--out", str(out)]) == 2  # counted, not enumerated
    err = capsys.readouterr().err
    assert "1,000,000,000,000 cases, more than the 1,000,000" in err and "RPSDT_COSIM_MAX_SWEEP_CASES" in err
    assert not out.exists()


def test_the_spread_of_a_campaign_over_its_completed_cases(tmp_path: Path) -> None:
    import pandas as pd

    from rpsdt_cosim.sweep.results import spread_table, write_spread

    table = pd.DataFrame({"case": ["c1", "c2", "c3", "c4"], "status": ["completed"] * 3 + ["safe_stop"],
                          "peak_contact_force_n": [4000.0, 5000.0, 6500.0, 9e9],
                          "coupled": [True, False, True, True], "latch_time_s": [0.75, None, 0.8, 0.7],
                          "contact_losses": [1, 0, 1, 1]})
    metrics = ["peak_contact_force_n", "coupled", "latch_time_s", "contact_losses", "not_reported"]
    spread = spread_table(table, metrics).set_index("metric")
    peak = spread.loc["peak_contact_force_n"]  # the safe-stopped case is left out
    assert (peak["count"], peak["min"], peak["median"], peak["max"]) == (3, 4000.0, 5000.0, 6500.0)
    assert peak["mean"] == pytest.approx(5166.666667) and peak["std"] == pytest.approx(1258.305739)
    assert spread.loc["coupled", "share_true"] == pytest.approx(2 / 3)
    assert spread.loc["latch_time_s", "count"] == 2 and "not_reported" not in spread.index
    # Counts of 0 and 1 are numbers, not a flag.
    assert spread.loc["contact_losses", "mean"] == pytest.approx(2 / 3)
    assert pd.isna(spread.loc["contact_losses", "share_true"])
    text = write_spread(spread.reset_index(), tmp_path)
    assert "peak_contact_force_n" in text and (tmp_path / "spread.csv").is_file()
