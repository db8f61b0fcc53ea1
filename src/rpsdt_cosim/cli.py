"""The ``rpsdt-cosim`` command.

``rpsdt-cosim SCENARIO.toml [--out DIR] [--set key=value ...]`` runs a scenario (the same as
``rpsdt-cosim run ...``). Subcommands: ``run``, ``validate``, ``resume``, ``regress``, ``sweep``, ``lab``,
``inspect``, ``build-fmus``, ``export``, ``view``, ``animate``.

Exit codes: 0 success; 1 unexpected failure (or, for regress, a regression); 2 bad scenario; 3 FMU problem;
4 transfer-system problem; 5 safe stop; 6 output cannot be written; 130 SIGINT, 143 SIGTERM. Errors print
one paragraph, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from rpsdt_cosim import __version__
from rpsdt_cosim.errors import RpsdtError, ScenarioError

SUBCOMMANDS = ("run", "validate", "inspect", "build-fmus", "resume", "regress", "sweep", "lab", "export", "view",
               "animate")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rpsdt-cosim",
        description="Robotic pseudodynamic testing: co-simulate FMUs with an emulated robot lab.",
        epilog="Run a scenario: rpsdt-cosim scenarios/droptest.toml",
    )
    parser.add_argument("--version", action="version", version=f"rpsdt-cosim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="run a scenario (the default when the first argument is a .toml file)")
    run.add_argument("scenario", type=Path, help="scenario TOML file")
    run.add_argument("--out", type=Path, default=None, help="run folder (default runs/<scenario stem>/)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario value, e.g. --set steps.h_c=1e-4 (repeatable)")
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument("--quiet", action="store_true", help="no progress display")
    run.add_argument("--live", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                     help="serve the run as it goes to Foxglove on ws://127.0.0.1:PORT (default 8765)")
    run.add_argument("--force", action="store_true",
                     help="write into an existing folder that is not a run folder (no file of it is replaced)")
    _add_supervision(run)

    val = sub.add_parser("validate", help="check a scenario without running it")
    val.add_argument("scenario", type=Path)
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")

    res = sub.add_parser("resume", help="continue a stopped run from its last checkpoint")
    res.add_argument("run_dir", type=Path, help="the run folder (with checkpoint/)")
    res.add_argument("--no-figures", action="store_true")
    res.add_argument("--quiet", action="store_true")
    _add_supervision(res)

    ins = sub.add_parser("inspect", help="show an FMU's variables and capabilities (any FMI 2.0/3.0 FMU)")
    ins.add_argument("fmu", type=Path)

    build = sub.add_parser("build-fmus", help="build the FMUs of models/ into fmus/ (only what changed)")
    build.add_argument("names", nargs="*", help="model names (default: all)")
    build.add_argument("--force", action="store_true", help="rebuild even if up to date")
    build.add_argument("--root", type=Path, default=None, help="project root (default: found from cwd)")
    build.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                       help="FMI version: 3 builds fmus/<name>_fmi3.fmu from the same model (default 2)")

    reg = sub.add_parser("regress", help="rerun scenarios and compare them with their baselines (for CI)")
    reg.add_argument("path", type=Path, help="a scenario, a baseline file, or a folder with baselines/")
    reg.add_argument("--update", action="store_true", help="write the baselines from fresh runs (keeps tolerances)")
    reg.add_argument("--out", type=Path, default=Path("runs/regress"), metavar="DIR",
                     help="run folders and the table (default runs/regress/)")
    reg.add_argument("--baselines", type=Path, default=None, metavar="DIR",
                     help="baseline folder (default <folder>/baselines/)")
    reg.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="with --update: the overrides the baseline stores (a reduced variant)")
    from rpsdt_cosim.sweep import add_parser as add_sweep_parser

    add_sweep_parser(sub)
    from rpsdt_cosim.converge import add_parser as add_converge_parser

    add_converge_parser(sub)

    exp = sub.add_parser("export", help="write a run's logged topics as CSV or Parquet tables")
    exp.add_argument("run_dir", type=Path, help="the run folder (with run.mcap)")
    exp.add_argument("--format", choices=("csv", "parquet"), default="csv")
    exp.add_argument("--out", type=Path, default=None, metavar="DIR", help="default RUN_DIR/export/")

    from rpsdt_cosim.view.cli import add_parsers as add_view_parsers

    add_view_parsers(sub)

    lab = sub.add_parser("lab", help="start or stop the lab-mode processes (supervisor, robot emulator)")
    lab.add_argument("action", choices=("up", "down", "status"))
    lab.add_argument("scenario", type=Path, nargs="?", default=None, help="take addresses from its [transfer.lab]")
    lab.add_argument("--session", type=Path, default=Path(".rpsdt-lab.json"), help="session file")
    lab.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    return parser


def _add_supervision(parser: argparse.ArgumentParser) -> None:
    from rpsdt_cosim.supervise import DEFAULT_WATCHDOG_S

    parser.add_argument("--watchdog", type=float, default=DEFAULT_WATCHDOG_S, metavar="SECONDS",
                        help="end the run if it makes no progress for this long, e.g. an FMU call that never "
                        f"returns (default {DEFAULT_WATCHDOG_S:g}; 0: never)")
    parser.add_argument("--supervise", dest="supervise", action="store_true", default=None,
                        help="run in a child process watched by this one (the default on the command line)")
    parser.add_argument("--no-supervise", dest="supervise", action="store_false",
                        help="run in this process: an FMU crash then takes it down without a summary")


def _supervised(args: argparse.Namespace, argv: Sequence[str] | None) -> int | None:
    """Run ``args`` as a supervised child if asked (by default when the command line is this process's)."""
    if not (args.supervise or (args.supervise is None and argv is None)):
        return None
    from rpsdt_cosim.supervise import run_supervised

    if args.command == "resume":
        out_dir, name = args.run_dir, args.run_dir.name
    else:
        out_dir, name = args.out or Path("runs") / args.scenario.stem, args.scenario.stem
    return run_supervised(_normalise_argv(sys.argv[1:] if argv is None else argv), out_dir, name, args.watchdog)


def _cmd_lab(args: argparse.Namespace) -> int:
    from rpsdt_cosim.lab.session_cli import lab_cli

    return lab_cli(args.action, args.session, args.scenario, args.overrides)


def _cmd_export(args: argparse.Namespace) -> int:
    from rpsdt_cosim.api import open_run

    for path in open_run(args.run_dir).export(args.format, args.out):
        print(path)
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from rpsdt_cosim.view.cli import cmd_view

    return cmd_view(args)


def _cmd_animate(args: argparse.Namespace) -> int:
    from rpsdt_cosim.view.cli import cmd_animate

    return cmd_animate(args)


def _normalise_argv(argv: Sequence[str]) -> list[str]:
    args = list(argv)
    if args and args[0] not in SUBCOMMANDS and not args[0].startswith("-") and args[0].endswith(".toml"):
        args.insert(0, "run")
    return args


def _cmd_inspect(args: argparse.Namespace) -> int:
    from rpsdt_cosim.fmu.describe import describe_fmu, format_info

    print(format_info(describe_fmu(args.fmu)))
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    from rpsdt_cosim.errors import FmuError
    from rpsdt_cosim.fmu.build import build_models, find_project_root

    root = args.root or find_project_root(Path.cwd())
    if root is None:
        raise FmuError(
            f"no project root with models/common/ above {Path.cwd()}: run build-fmus inside an rpsdt-cosim "
            "checkout or pass --root."
        )
    for result in build_models(root, args.names or None, force=args.force, fmi=args.fmi):
        state = "built" if result.rebuilt else "up to date"
        print(f"{result.name:<14} {state:<11} {result.fmu_path}")
    return 0


def _cmd_validate(args: argparse.Namespace) -> int:
    from rpsdt_cosim.runner import load_checked
    from rpsdt_cosim.scenario.load import read_toml

    if args.scenario.is_file() and "sweep" in read_toml(args.scenario):  # a campaign, not one scenario
        from rpsdt_cosim.sweep import check_cases, expand, load_sweep

        if args.overrides:
            raise ScenarioError(f"{args.scenario} is a sweep file: --set applies to scenarios; put the overrides "
                                "in its [sweep] set = [...]")
        spec = load_sweep(args.scenario)
        cases = expand(spec)
        check_cases(spec, cases)
        print(f"{args.scenario}: valid sweep '{spec.name}' ({len(cases)} cases over {spec.base}); "
              f"run it with: rpsdt-cosim sweep {args.scenario}")
        return 0
    scenario = load_checked(args.scenario, args.overrides)
    print(f"{args.scenario}: valid ({scenario.summary_line()})")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from rpsdt_cosim.runner import run_scenario_cli

    return run_scenario_cli(args)


def _cmd_resume(args: argparse.Namespace) -> int:
    from rpsdt_cosim.runner import resume_run_cli

    # No checkpoint (checkpoint.old is the fallback while a new one is being swapped in) is a usage error.
    if not any((args.run_dir / name).is_dir() for name in ("checkpoint", "checkpoint.old")):
        what = "is not a folder" if not args.run_dir.is_dir() else "has no checkpoint"
        raise ScenarioError(f"{args.run_dir} {what}: only a run started with run.checkpoint_every > 0 (e.g. "
                            "--set run.checkpoint_every=10) can be resumed, from its checkpoint/ folder.")

    return resume_run_cli(args)


def _cmd_regress(args: argparse.Namespace) -> int:
    from rpsdt_cosim.regress import RegressOptions, regress

    options = RegressOptions(args.update, args.out, args.baselines, tuple(args.overrides))
    return regress(args.path, options)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from rpsdt_cosim.sweep import run_sweep_cli

    return run_sweep_cli(args)


def _cmd_converge(args: argparse.Namespace) -> int:
    from rpsdt_cosim.converge import converge_cli

    return converge_cli(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rpsdt-cosim`` console script; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(_normalise_argv(sys.argv[1:] if argv is None else argv))
    if args.command is None:
        parser.print_help()
        return 2
    handlers = {"run": _cmd_run, "validate": _cmd_validate, "inspect": _cmd_inspect, "build-fmus": _cmd_build,
                "resume": _cmd_resume, "regress": _cmd_regress, "sweep": _cmd_sweep, "lab": _cmd_lab,
                "export": _cmd_export, "converge": _cmd_converge, "view": _cmd_view, "animate": _cmd_animate}
    try:
        if args.command in ("run", "resume") and (supervised := _supervised(args, argv)) is not None:
            return supervised
        code: int = handlers[args.command](args)
        return code
    except RpsdtError as exc:
        print(f"rpsdt-cosim: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("rpsdt-cosim: interrupted", file=sys.stderr)
        return 130
    except RecursionError:
        print("rpsdt-cosim: error: an input is nested too deep to be read.", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug: one paragraph, the traceback only if asked for
        if os.environ.get("RPSDT_COSIM_TRACEBACK"):
            raise
        print(f"rpsdt-cosim: error: unexpected {type(exc).__name__}: {str(exc)[:500]}. This is a bug in rpsdt-cosim "
              "or an input it does not check yet; set RPSDT_COSIM_TRACEBACK=1 for the traceback.", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
