#!/usr/bin/env python3
"""Build the project's FMUs: ``python tools/build_fmu.py [NAME ...] [--force] [--fmi {2,3}]``.

Each ``models/<name>/`` (a ``model.toml`` and C sources, with the shared FMI glue in ``models/common/``)
becomes ``fmus/<name>.fmu`` (FMI 2.0), or with ``--fmi 3`` ``fmus/<name>_fmi3.fmu`` (FMI 3.0, the same
C model); an FMU whose sources have not changed is left alone ("up to date"). ``--update-ref`` also
writes ``models/<name>/<name>_ref.csv``, the reference result the tests check rebuilt FMUs against.
Exit code 0 when every FMU is built or up to date, 3 (``FmuError``) with the reason otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

try:
    from rpsdt_cosim.errors import FmuError
    from rpsdt_cosim.fmu.build import build_models, find_project_root
    from rpsdt_cosim.fmu.reference import write_reference
except ModuleNotFoundError:  # run from a checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    from rpsdt_cosim.errors import FmuError
    from rpsdt_cosim.fmu.build import build_models, find_project_root
    from rpsdt_cosim.fmu.reference import write_reference


def main(argv: list[str] | None = None) -> int:
    """Parse the command line, build, print one line per model; return the exit code."""
    parser = argparse.ArgumentParser(description="Build fmus/<name>.fmu from models/<name>/ (C sources + model.toml).")
    parser.add_argument("names", nargs="*", metavar="NAME", help="models to build (default: all)")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date")
    parser.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                        help="FMI version: 2 -> fmus/<name>.fmu (default), 3 -> fmus/<name>_fmi3.fmu")
    parser.add_argument("--update-ref", action="store_true",
                        help="also write models/<name>/<name>_ref.csv, the reference result (FMPy, default experiment)")
    parser.add_argument("--root", type=Path, default=None,
                        help="project root (default: the folder above this script holding models/common)")
    args = parser.parse_args(argv)
    root = args.root or find_project_root(Path(__file__).resolve().parent) or find_project_root(Path.cwd())
    if root is None:
        print("error: no project root found (a folder holding models/common); pass --root", file=sys.stderr)
        return 2
    try:
        results = build_models(root, args.names or None, force=args.force, fmi=args.fmi)
    except FmuError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    for result in results:
        where = result.fmu_path.relative_to(root) if result.fmu_path.is_relative_to(root) else result.fmu_path
        print(f"{result.name}: {'built' if result.rebuilt else 'up to date'} ({where})")
        if args.update_ref:
            ref = write_reference(result.fmu_path, root / "models" / result.name)
            print(f"{result.name}: reference written ({ref.relative_to(root) if ref.is_relative_to(root) else ref})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
