"""The cold-start worker (kernels/warmup.py): its share, its stored signatures, its cache and how a run waits."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from rpsdt_cosim.kernels import _jit, warmup
from rpsdt_cosim.runner import load_checked, run_scenario

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(not _jit.enabled(), reason="numba missing or kernels off")


def _plan(key: str, seconds: float) -> warmup.KernelPlan:
    return warmup.KernelPlan(key, (), seconds)


def test_the_worker_takes_the_share_that_ends_the_compile_soonest() -> None:
    # In first-call order: the run compiles a and b (9 s) while the worker compiles c and d (13 s).
    kernels = [_plan("a", 8.0), _plan("b", 1.0), _plan("c", 8.0), _plan("d", 5.0)]
    assert [p.key for p in warmup.worker_share(kernels)] == ["c", "d"]
    assert warmup.compile_wall_s(kernels, {"c", "d"}) == 13.0
    assert warmup.compile_wall_s(kernels, set()) == 22.0  # all in the run's process
    assert warmup.compile_wall_s(kernels, {"a"}) == 22.0  # the first-called one: the run waits at once
    # The longest kernel called first stays in the run, which would wait for it anyway.
    assert [p.key for p in warmup.worker_share([_plan("a", 30.0), _plan("b", 1.0)])] == ["b"]
    # A tie goes to the larger share: the run simulates between first calls, the worker only compiles.
    assert [p.key for p in warmup.worker_share([_plan("a", 2.0), _plan("b", 5.0), _plan("c", 1.0)])] == ["b", "c"]


def test_every_listed_kind_has_signatures_and_costs() -> None:
    stored = warmup.plans()
    assert set(stored) == {"tennis_ball", "probe_drogue"}
    for kernels in stored.values():
        assert len({p.key for p in kernels}) == len(kernels)
        assert all(p.signatures and p.compile_s >= 0.0 for p in kernels)


@pytest.mark.parametrize(("scenario", "kind", "stop_s"), [("droptest", "tennis_ball", 0.2),
                                                          ("aar_12oclock", "probe_drogue", 0.45)])
def test_a_run_compiles_only_listed_signatures(tmp_path: Path, scenario: str, kind: str, stop_s: float) -> None:
    """Fails when a kernel's arguments changed: rerun tools/kernel_signatures.py."""
    sc = load_checked(ROOT / "scenarios" / f"{scenario}.toml", [f"run.stop_time_s={stop_s}"])
    with warmup.recorded_calls() as rows:
        outcome = run_scenario(sc, tmp_path / "run", figures=False, progress=False)
    assert outcome.summary["n_pseudo_steps"] > 0
    stored = {p.key: set(p.signatures) for p in warmup.plans()[kind]}
    assert rows, "no kernel was called"
    for key, row in rows.items():
        assert key in stored, f"{key} is called but not in signatures.json; run tools/kernel_signatures.py"
        assert set(row["signatures"]) <= stored[key], f"{key}: new argument types; run tools/kernel_signatures.py"
    order = [p.key for p in warmup.plans()[kind]]
    assert [key for key in order if key in rows] == list(rows), "first calls in another order: rerun the tool"


def test_worker_fills_the_cache_and_marks_it(tmp_path: Path) -> None:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    key = "rpsdt_cosim.kernels.tennis_ball:law_memory"
    done = subprocess.run([sys.executable, "-m", "rpsdt_cosim.kernels.warmup", "tennis_ball", key], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    folder = next(tmp_path.glob("numba-*"))
    assert (folder / "warm-tennis_ball.done").exists()
    # A new process finds the kernel in the cache: numba counts a cache hit, not a compile.
    probe = ("import sys; from numba import types; from rpsdt_cosim.kernels import warmup, tennis_ball;"
             "p = {q.key: q for q in warmup.plans()['tennis_ball']}[sys.argv[1]];"
             "d = tennis_ball.law_memory.compiled();"
             "names = {n: getattr(types, n) for n in dir(types)};"
             "[d.compile(tuple(eval(s, {'__builtins__': {}}, names))) for s in p.signatures];"
             "print(sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values()))")
    seen = subprocess.run([sys.executable, "-c", probe, key], env=env, capture_output=True, text=True, timeout=600)
    assert seen.returncode == 0, seen.stderr
    hits, misses = map(int, seen.stdout.split())
    assert hits >= 1 and misses == 0


def test_no_worker_when_cached_single_core_or_switched_off(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not warmup.start("tennis_ball", cpus=1)
    assert not warmup.start("no_such_kind", cpus=2)
    (_jit.cache_dir() / "warm-tennis_ball.done").touch()
    assert not warmup.start("tennis_ball", cpus=2)
    (_jit.cache_dir() / "warm-tennis_ball.done").unlink()
    monkeypatch.setenv("RPSDT_COSIM_WARMUP", "0")
    assert not warmup.start("tennis_ball", cpus=2)


def test_the_run_waits_once_before_a_kernel_compiled_elsewhere(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[str] = []
    monkeypatch.setattr(_jit, "_compiled_elsewhere", set())
    monkeypatch.setattr(_jit, "_wait_for_elsewhere", None)
    _jit.wait_before_compiling({f"{__name__}:_twice"}, lambda: calls.append("waited"))
    _jit._LazyKernel(_thrice).compiled()
    assert calls == []  # not one of the worker's
    twice = _jit._LazyKernel(_twice)
    twice.compiled()
    assert calls == ["waited"]
    assert twice(2.0) == 4.0
    _jit._LazyKernel(_twice).compiled()
    assert calls == ["waited"]  # the worker is done: no second wait


def _twice(x: float) -> float:
    return 2.0 * x


def _thrice(x: float) -> float:
    return 3.0 * x


def test_a_second_run_waits_on_the_first_runs_worker(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The lock held (as a worker of another run holds it): no second worker, and the wait ends at release."""
    import fcntl
    import threading

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(_jit, "_compiled_elsewhere", set())
    monkeypatch.setattr(_jit, "_wait_for_elsewhere", None)
    spawned: list[object] = []
    monkeypatch.setattr(warmup.subprocess, "Popen", lambda *a, **k: spawned.append(a))
    lock_path = _jit.cache_dir() / "warm-tennis_ball.lock"
    with open(lock_path, "a") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        assert warmup.start("tennis_ball", cpus=2)
        assert spawned == []
        wait = _jit._wait_for_elsewhere
        assert wait is not None
        threading.Timer(0.3, lambda: fcntl.flock(held, fcntl.LOCK_UN)).start()
        wait()  # returns once the holder lets go
        assert warmup._lock_state(lock_path) == "free"
