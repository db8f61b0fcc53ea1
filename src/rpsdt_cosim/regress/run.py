"""``rpsdt-cosim regress``: rerun scenarios, compare them with their baselines, or refresh the baselines.

Exit codes: 0 every check passes (or the baselines were written), 1 a regression (a FAIL row);
bad baseline files and scenarios without a baseline raise ``ScenarioError`` (exit code 2).
"""

from __future__ import annotations

import datetime
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib
from typing import TextIO

from rpsdt_cosim import __version__
from rpsdt_cosim.errors import ScenarioError
from rpsdt_cosim.recording.reader import RunLog, read_run
from rpsdt_cosim.regress.baseline import (
    DEFAULT_ABS,
    DEFAULT_REL,
    Baseline,
    ChannelSpec,
    MetricSpec,
    Scalar,
    is_baseline_file,
    read_baseline,
    scenario_reference,
    write_baseline,
)
from rpsdt_cosim.regress.compare import (
    DEFAULT_POINTS,
    Check,
    Flat,
    compare_channel,
    compare_metrics,
    flatten_summary,
    format_table,
    markdown_table,
    snapshot_channel,
)
from rpsdt_cosim.regress.ladder import run_converge
from rpsdt_cosim.runner import RunOutcome, load_checked, run_scenario
from rpsdt_cosim.scenario import Scenario

_NEW_HEADER = (
    "# Regression baseline of {scenario}, written by `rpsdt-cosim regress --update`.\n"
    "# --update rewrites the values and keeps the tolerances and notes stated here (see docs/regressions.md);\n"
    "# this comment block is kept too, other comments are not."
)


@dataclass(frozen=True)
class RegressOptions:
    """What ``regress`` does.

    Attributes
    ----------
    update
        Write the baselines from fresh runs instead of comparing.
    out_dir
        Root of the run folders (``<out_dir>/<baseline name>/``) and of ``regress.txt`` / ``regress.md``.
    baselines_dir
        Where baselines live; default ``<scenario folder>/baselines/``.
    overrides
        With ``update`` and a single target: the ``--set`` overrides the baseline stores.
    """

    update: bool = False
    out_dir: Path = Path("runs/regress")
    baselines_dir: Path | None = None
    overrides: tuple[str, ...] = ()


@dataclass
class Target:
    """A baseline to check or refresh; ``baseline`` is None for one ``--update`` creates."""

    path: Path
    scenario_path: Path
    baseline: Baseline | None = None


@dataclass
class Report:
    """Every row of a ``regress`` invocation and the notes printed along the way."""

    checks: list[Check] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def failures(self) -> list[Check]:
        return [c for c in self.checks if not c.passed]


def _is_sweep_file(path: Path) -> bool:
    """A sweep file (``[sweep]`` table) names a base scenario; it has no results of its own to compare."""
    try:
        return "sweep" in tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return False


def find_targets(path: Path, options: RegressOptions) -> tuple[list[Target], list[str]]:
    """The baselines ``path`` stands for, and notes about scenarios without one.

    ``path`` is a baseline file, a scenario file (every baseline of it; without one, an error unless
    ``update``), or a folder (every baseline in its ``baselines/``; scenarios without one are noted,
    or created with ``update``).
    """
    if not path.exists():
        raise ScenarioError(f"{path} does not exist: give a scenario, a baseline file or a scenario folder.")
    if path.is_file() and is_baseline_file(path):
        base = read_baseline(path)
        return [Target(path, base.scenario_path, base)], []
    folder = path if path.is_dir() else path.parent
    bdir = options.baselines_dir or folder / "baselines"
    baselines = [read_baseline(p) for p in sorted(bdir.glob("*.toml"))] if bdir.is_dir() else []
    scenarios = sorted(p for p in folder.glob("*.toml") if not is_baseline_file(p) and not _is_sweep_file(p)) \
        if path.is_dir() else [path]
    targets = [Target(b.path, b.scenario_path, b) for b in baselines
               if path.is_dir() or b.scenario_path == path.resolve()]
    covered = {t.scenario_path for t in targets}
    notes: list[str] = []
    for scenario in scenarios:
        if scenario.resolve() in covered:
            continue
        new = bdir / f"{scenario.stem}.toml"
        if options.update and new.exists():
            raise ScenarioError(f"{new} exists but is the baseline of another scenario, not of {scenario}; "
                                f"give {scenario} a baseline under another name or --baselines folder.")
        if options.update:
            targets.append(Target(new, scenario.resolve()))
        elif path.is_dir():
            notes.append(f"{scenario} has no baseline and is not checked; create {new} with: "
                         f"rpsdt-cosim regress {scenario} --update")
        else:
            raise ScenarioError(f"{scenario} has no baseline in {bdir}/ (expected {new}). Create it from a run "
                                f"with: rpsdt-cosim regress {scenario} --update")
    if not targets:
        raise ScenarioError(f"{path}: no baselines in {bdir}/ to check. " + " ".join(notes))
    return targets, notes


def _check_stored(base: Baseline) -> None:
    """Refuse to compare against entries without values (added by hand, not yet --update'd)."""
    for name, m in base.metrics.items():
        if not m.stored:
            raise ScenarioError(f"{base.path}: key 'metrics.{name}': has no value; store one with "
                                f"rpsdt-cosim regress {base.path} --update.")
    for name, c in base.channels.items():
        if not c.stored:
            raise ScenarioError(f"{base.path}: key 'channels.{name}': has no times_s/values; store them with "
                                f"rpsdt-cosim regress {base.path} --update.")


def _run(target: Target, overrides: list[str], out: Path, stream: TextIO) -> tuple[Scenario, Flat, RunLog | None]:
    """Run the target's scenario (no figures, no progress); return it, its flat summary and its log.

    For a converge baseline: the ladder's flat result, and no log (it has no channels).
    """
    where = target.path if target.baseline is not None else target.scenario_path
    try:
        sc = load_checked(target.scenario_path, overrides)
    except ScenarioError as exc:
        what = f"with the overrides {', '.join(overrides)} " if overrides else ""
        raise ScenarioError(f"{where}: its scenario {what}is not valid: {exc}") from exc
    if target.baseline is not None and target.baseline.converge is not None:
        return sc, run_converge(where, target.scenario_path, overrides, target.baseline.converge, out, stream), None
    shown = f" with {' '.join(overrides)}" if overrides else ""
    stream.write(f"regress: {target.path.stem}: running {target.scenario_path.name}{shown}\n")
    stream.flush()
    started = time.perf_counter()
    outcome: RunOutcome = run_scenario(sc, out, figures=False, progress=False)
    stream.write(f"regress: {target.path.stem}: {outcome.status} in {time.perf_counter() - started:.1f} s "
                 f"(outputs in {out}/)\n")
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return sc, flatten_summary(summary), read_run(out / "run.mcap")


def _metric(value: Scalar | None, old: MetricSpec | None) -> MetricSpec:
    """A refreshed metric: the new value with the tolerances and note the file states (or defaults)."""
    if old is not None:
        keep = not isinstance(value, (bool, str))  # tolerances apply to numbers only
        return MetricSpec(value, value is None, old.abs if keep else None, old.rel if keep else None, old.note)
    if isinstance(value, float):
        return MetricSpec(value, abs=DEFAULT_ABS, rel=DEFAULT_REL)
    return MetricSpec(value, value is None)


def default_channels(sc: Scenario) -> dict[str, ChannelSpec]:
    """Channels of a new baseline: each substructure's position outputs (roles x, y, z; e.g. the plate's z).

    A substructure without them contributes its first mapped output. The baseline lists its channels,
    so a reviewer adds or removes ``[channels.<name>]`` tables and the next --update fills them in.
    """
    channels = {}
    for s in sc.substructures:
        roles = [r for r in ("x", "y", "z") if r in s.outputs] or list(s.outputs)[:1]
        for role in roles:
            var = s.outputs[role]
            channels[f"{s.name}_{var}"] = ChannelSpec(f"/substructure/{s.name}", var, abs=DEFAULT_ABS,
                                                      rel=DEFAULT_REL)
    return channels


def refreshed(target: Target, sc: Scenario, flat: Flat, log: RunLog | None, overrides: list[str]) -> Baseline:
    """The baseline rewritten from a fresh run: values refreshed, tolerances and notes kept."""
    old = target.baseline or Baseline(
        path=target.path, scenario=scenario_reference(target.path, target.scenario_path),
        header_comment=_NEW_HEADER.format(scenario=target.scenario_path.name), channels=default_channels(sc))
    metrics = {name: _metric(value, old.metrics.get(name)) for name, value in flat.items() if not old.excluded(name)}
    try:
        channels = {name: snapshot_channel(spec, log, len(spec.times_s) or DEFAULT_POINTS)
                    for name, spec in old.channels.items()} if log is not None else {}
    except KeyError as exc:
        raise ScenarioError(f"{target.path}: a channel is not in the run log: {str(exc).strip(chr(39))}") from exc
    return Baseline(path=old.path, scenario=old.scenario, overrides=overrides,
                    created=datetime.date.today().isoformat(), version=__version__, note=old.note,
                    exclude=old.exclude, header_comment=old.header_comment,
                    metrics=metrics, channels=channels, converge=old.converge)


def _update(target: Target, options: RegressOptions, stream: TextIO, report: Report) -> None:
    overrides = list(options.overrides) if options.overrides else (
        target.baseline.overrides if target.baseline else [])
    sc, flat, log = _run(target, overrides, options.out_dir / target.path.stem, stream)
    new = refreshed(target, sc, flat, log, overrides)
    write_baseline(new)
    before = target.baseline.metrics if target.baseline else {}
    added = [n for n in new.metrics if n not in before]
    removed = [n for n in before if n not in new.metrics]
    stream.write(f"regress: wrote {new.path} ({len(new.metrics)} metrics, {len(new.channels)} channel(s); "
                 f"{len(added)} new, {len(removed)} removed{': ' + ', '.join(removed) if removed else ''})\n")
    statuses = {v for k, v in flat.items() if k == "status" or (k.startswith("rows.") and k.endswith(".status"))}
    if statuses != {"completed"}:
        shown = ", ".join(sorted(str(v) for v in statuses))
        report.notes.append(f"{new.path}: written from a run that ended with status {shown}.")


def _compare(target: Target, options: RegressOptions, stream: TextIO, report: Report) -> None:
    base = target.baseline
    assert base is not None  # only --update has targets without a baseline
    _, flat, log = _run(target, base.overrides, options.out_dir / base.name, stream)
    rows, new = compare_metrics(base, flat)
    for name, spec in base.channels.items():
        assert log is not None  # a converge baseline has no channels (read_baseline refuses them)
        rows.extend(compare_channel(base.name, name, spec, log))
    report.checks.extend(rows)
    failing = [r for r in rows if not r.passed]
    if failing:  # only the failures on screen; every row is in regress.txt / regress.md
        stream.write(format_table(failing) + "\n")
    passed = len(rows) - len(failing)
    verdict = "all pass" if not failing else f"{len(failing)} FAIL, {passed} pass"
    stream.write(f"regress: {base.name}: {len(rows)} checks, {verdict}\n\n")
    if new:
        report.notes.append(f"{base.path}: {len(new)} summary keys are not in the baseline and not compared "
                            f"({', '.join(new[:5])}{', ...' if len(new) > 5 else ''}); --update adds them.")
    if base.version and base.version != __version__:
        report.notes.append(f"{base.path}: written by rpsdt-cosim {base.version}, this is {__version__}.")


def regress(path: Path, options: RegressOptions, stream: TextIO | None = None) -> int:
    """Check (or with ``options.update`` refresh) every baseline ``path`` stands for.

    Parameters
    ----------
    path
        A baseline file, a scenario file, or a folder of scenarios with a ``baselines/`` folder.
    options
        Update or compare, output and baseline folders, overrides for a new baseline.
    stream
        Where progress and the table go (default ``sys.stdout``); notes go to ``sys.stderr``.

    Returns
    -------
    int
        0 when every check passes or every baseline was written; 1 when a check fails.

    Raises
    ------
    ScenarioError
        A bad baseline file, a scenario without a baseline, or ``--set`` where it does not apply.
    """
    stream = stream or sys.stdout  # looked up now, so a redirected sys.stdout is honoured
    targets, notes = find_targets(Path(path), options)
    report = Report(notes=notes)
    if options.overrides and not (options.update and len(targets) == 1):
        raise ScenarioError("--set applies to --update of a single scenario or baseline (it sets the overrides "
                            "the baseline stores); a regression runs exactly what its baseline states.")
    if not options.update:
        for target in targets:
            assert target.baseline is not None
            _check_stored(target.baseline)
    for target in targets:
        (_update if options.update else _compare)(target, options, stream, report)
    for note in report.notes:
        print(f"rpsdt-cosim: note: {note}", file=sys.stderr)
    if options.update:
        return 0
    _write_tables(report, options.out_dir)
    failures = report.failures
    if not failures:
        stream.write(f"regress: {len(targets)} baseline(s), {len(report.checks)} checks: all pass (every row in "
                     f"{options.out_dir / 'regress.txt'})\n")
        return 0
    names = ", ".join(f"{c.scenario}: {c.name}" for c in failures[:8]) + (", ..." if len(failures) > 8 else "")
    stream.write(f"regress: FAIL: {len(failures)} of {len(report.checks)} checks ({names}); the table is in "
                 f"{options.out_dir / 'regress.txt'}\n")
    return 1


def _write_tables(report: Report, out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "regress.txt").write_text(format_table(report.checks) + "\n", encoding="utf-8")
    verdict = "all pass" if not report.failures else f"{len(report.failures)} FAIL"
    (out_dir / "regress.md").write_text(f"### rpsdt-cosim regress: {verdict}\n\n{markdown_table(report.checks)}\n",
                                        encoding="utf-8")
