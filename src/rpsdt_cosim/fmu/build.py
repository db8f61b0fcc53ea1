"""Build FMI 2.0 (and, on request, FMI 3.0) co-simulation FMUs from the C models in ``models/<name>/``.

Each model folder holds ``model.toml`` (the model's identity and every variable: the one source of
truth) and its C sources; ``models/common/`` holds the FMI glue shared by all models. For each model:

1. read and check ``model.toml`` (:func:`load_model_spec`);
2. generate ``modelDescription.xml`` and the C files ``model_vars.h`` / ``model_vars.c`` (value
   references and the variable table the glue checks calls against) into ``build/<name>/``, so the XML
   and the C code cannot disagree;
3. compile glue and model with the system C compiler (``$CC``, default ``cc``), warnings as errors,
   into ``binaries/<platform>/<name>.so|.dylib|.dll``;
4. zip ``fmus/<name>.fmu`` with ``sources/`` (everything needed to rebuild it elsewhere, described by
   ``sources/buildDescription.xml``) and ``resources/build_hash.txt``, and check it with
   ``fmpy.validate_fmu``.

The build hash covers the model folder, ``models/common``, this module and the compiler command; an
FMU whose stored hash matches is up to date and is not rebuilt.

``fmi=3`` builds the same model as an FMI 3.0 FMU, ``fmus/<name>_fmi3.fmu``: the FMI 3.0 model
description (:mod:`rpsdt_cosim.fmu.codegen3`) and ``glue3.c`` over the same FMI 2.0 core, compiled with
``RPSDT_FMI3`` so that only the fmi3* functions are exported.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from rpsdt_cosim.errors import FmuError
from rpsdt_cosim.fmu import codegen, codegen3, codegen_c
from rpsdt_cosim.fmu.codegen import ModelSpec, load_model_spec
from rpsdt_cosim.fmu.describe import fmi3_platform

__all__ = [
    "BuildResult",
    "ModelSpec",
    "build_model",
    "build_models",
    "ensure_fmu",
    "find_project_root",
    "fmi_platform",
    "load_model_spec",
]

#: Bump when the layout of a built FMU changes, to force every model to rebuild.
BUILD_FORMAT = "2"
#: Where the build hash is kept inside the FMU.
HASH_MEMBER = "resources/build_hash.txt"
#: Compiler flags used on every platform (C99, warnings are errors, only FMI symbols exported).
CFLAGS = (
    "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-Wshadow", "-Wstrict-prototypes",
    "-Wmissing-prototypes", "-fvisibility=hidden",
)
_LINK_FLAGS = {"linux": ("-fPIC", "-shared"), "darwin": ("-fPIC", "-dynamiclib"), "win": ("-shared",)}
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # fixed timestamps: the same inputs give the same archive
#: The FMI 3.0 build's suffix of the FMU's file name and build folder (the model identifier stays the name).
FMI3_SUFFIX = "_fmi3"
_FMI3_ONLY = ("glue3.c", "fmi3_abi.h")  # left out of FMI 2.0 builds


@dataclass(frozen=True)
class BuildResult:
    """Outcome of building one model: where its FMU is and whether it was (re)built now."""

    name: str
    fmu_path: Path
    rebuilt: bool


def find_project_root(start: Path) -> Path | None:
    """The nearest folder at or above ``start`` that holds ``models/common``, or ``None``."""
    here = start.absolute()
    if here.is_file():
        here = here.parent
    for folder in (here, *here.parents):
        if (folder / "models" / "common").is_dir():
            return folder
    return None


def fmi_platform() -> tuple[str, str]:
    """This machine's FMI 2.0 binaries folder and shared-library suffix, e.g. ``("linux64", ".so")``."""
    bits = 64 if sys.maxsize > 2**32 else 32
    if sys.platform.startswith("linux"):
        return f"linux{bits}", ".so"
    if sys.platform == "darwin":
        return f"darwin{bits}", ".dylib"
    if sys.platform in ("win32", "cygwin"):
        return f"win{bits}", ".dll"
    raise FmuError(f"Cannot build FMUs on platform '{sys.platform}': FMI 2.0 names binaries for linux, darwin "
                   "and win only.")


def build_models(root: Path, names: Sequence[str] | None = None, force: bool = False,
                 fmi: int = 2) -> list[BuildResult]:
    """Build the models under ``root/models`` (all of them, or those in ``names``) into ``root/fmus``.

    ``fmi = 3`` builds the FMI 3.0 variants, ``fmus/<name>_fmi3.fmu``.

    A model whose FMU is up to date is skipped (``rebuilt=False``) unless ``force``. Raises
    :class:`FmuError` for an unknown model name, a bad ``model.toml``, a compiler error (with the
    compiler's message) or an FMU that fails ``fmpy.validate_fmu``.
    """
    available = available_models(root)
    if names is None:
        names = available
    for name in names:
        if name not in available:
            raise FmuError(f"No model '{name}' in {root / 'models'} (available: {', '.join(available) or 'none'}); "
                           "a model is a folder with a model.toml.")
    if fmi not in (2, 3):
        raise FmuError(f"FMI version {fmi} cannot be built: choose 2 or 3.")
    return [build_model(root, name, force, fmi) for name in names]


def available_models(root: Path) -> list[str]:
    """Names of the model folders under ``root/models`` (those with a ``model.toml``; not ``common``)."""
    models = root / "models"
    if not (models / "common").is_dir():
        raise FmuError(f"{root} is not an rpsdt-cosim project: {models / 'common'} (the FMI glue) is missing.")
    return sorted(d.name for d in models.iterdir()
                  if d.is_dir() and d.name != "common" and (d / "model.toml").is_file())


def build_model(root: Path, name: str, force: bool = False, fmi: int = 2) -> BuildResult:
    """Build ``root/models/<name>`` into ``root/fmus/<name>.fmu`` (``<name>_fmi3.fmu``) unless it is up to date."""
    stem = name + (FMI3_SUFFIX if fmi == 3 else "")
    fmu_path = root / "fmus" / f"{stem}.fmu"
    digest = source_hash(root, name, fmi)
    if not force and _stored_hash(fmu_path) == digest:
        return BuildResult(name, fmu_path, rebuilt=False)
    with _lock(root / "build" / f".{stem}.lock"):
        if not force and _stored_hash(fmu_path) == digest:  # built by another process meanwhile
            return BuildResult(name, fmu_path, rebuilt=False)
        _build(root, name, digest, fmu_path, fmi)
    return BuildResult(name, fmu_path, rebuilt=True)


def _project_model(path: Path) -> tuple[Path, str, int] | None:
    """(root, model name, FMI version) if ``path`` is ``<root>/fmus/<name>[_fmi3].fmu`` of a model in ``<root>``."""
    if path.suffix.lower() != ".fmu" or path.parent.name != "fmus":
        return None
    root, stem = path.parent.parent, path.stem
    name, fmi = (stem.removesuffix(FMI3_SUFFIX), 3) if stem.endswith(FMI3_SUFFIX) else (stem, 2)
    if (root / "models" / "common").is_dir() and (root / "models" / name / "model.toml").is_file():
        return root, name, fmi
    return None


def ensure_fmu(fmu_path: Path) -> Path:
    """Return ``fmu_path``, building it first if it is a project's ``fmus/<name>.fmu`` that is stale.

    An FMU at ``<root>/fmus/<name>.fmu`` with sources in ``<root>/models/<name>/`` is (re)built when it is
    missing or out of date; any other existing file is returned as it is. Raises :class:`FmuError` if
    the file is missing and there is no model source to build it from.
    """
    path = Path(fmu_path).expanduser().absolute()
    project = _project_model(path)
    if project is not None:
        build_model(project[0], project[1], fmi=project[2])
        return path
    if path.is_file():
        return path
    raise FmuError(
        f"FMU file {path} does not exist, and there is no model source to build it from (an FMU at "
        f"<project>/fmus/{path.stem}.fmu is built from <project>/models/{path.stem}/model.toml and its C "
        "sources): fix the FMU path in the scenario, or put the FMU there."
    )


def needs_build(fmu_path: Path) -> bool:
    """True if :func:`ensure_fmu` would compile ``fmu_path`` (a project FMU missing or older than its sources)."""
    project = _project_model(Path(fmu_path).expanduser().absolute())
    if project is None:
        return False
    root, name, fmi = project
    return _stored_hash(Path(fmu_path).expanduser().absolute()) != source_hash(root, name, fmi)


def source_hash(root: Path, name: str, fmi: int = 2) -> str:
    """SHA-256 over everything a build of ``name`` depends on (sources, this module, compiler command)."""
    h = hashlib.sha256()
    h.update(f"rpsdt-cosim FMU build format {BUILD_FORMAT}\0{fmi_platform()}\0FMI {fmi}\0".encode())
    h.update("\0".join(_compiler()).encode() + b"\0")
    for module in (Path(__file__), Path(codegen.__file__), Path(codegen_c.__file__), Path(codegen3.__file__)):
        h.update(module.read_bytes())
    models = root / "models"
    for folder in (models / "common", models / name):
        for path in _source_files(folder):
            if path.name.endswith("_ref.csv"):  # the reference result is checked against the FMU, not built into it
                continue
            data = path.read_bytes()
            h.update(f"{path.relative_to(models).as_posix()}\0{len(data)}\0".encode())
            h.update(data)
    return h.hexdigest()


# ---- the build itself ------------------------------------------------------------------------------

def _build(root: Path, name: str, digest: str, fmu_path: Path, fmi: int) -> None:
    spec = load_model_spec(root / "models" / name)
    if spec.identifier != name:
        raise FmuError(f"{spec.source}: modelIdentifier '{spec.identifier}' must equal the folder name '{name}'.")
    common = root / "models" / "common"
    out = root / "build" / fmu_path.stem
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    categories = codegen.read_log_categories(common / "log_categories.h")
    sources = _sources_for_fmu(common, spec.source.parent, out)
    if fmi == 2:
        sources = {n: p for n, p in sources.items() if n not in _FMI3_ONLY}
    c_names = sorted(n for n in sources if n.endswith(".c"))
    xml, guid = codegen.model_description(spec, categories, c_names, fmi)
    generated = {
        "modelDescription.xml": xml,
        "model_vars.h": codegen_c.c_header(spec, guid),
        "model_vars.c": codegen_c.c_table(spec),
        "model_access.h": codegen_c.c_access(spec),
    }
    for file_name, text in generated.items():
        (out / file_name).write_text(text, encoding="utf-8")

    c_files = [p for p in sources.values() if p.suffix == ".c"]
    defines = ("RPSDT_FMI3",) if fmi == 3 else ()
    build_xml = codegen_c.build_description(spec.identifier, c_names, " ".join(CFLAGS), defines)
    (out / "buildDescription.xml").write_text(build_xml, encoding="utf-8")
    sources["buildDescription.xml"] = out / "buildDescription.xml"

    platform, suffix = fmi_platform()
    if fmi == 3:
        platform = fmi3_platform()
    library = out / "binaries" / platform / f"{spec.identifier}{suffix}"
    library.parent.mkdir(parents=True)
    _compile(name, c_files, [common, spec.source.parent, out], library, defines)

    members: list[tuple[str, bytes]] = [("modelDescription.xml", xml.encode("utf-8")),
                                        (f"binaries/{platform}/{library.name}", library.read_bytes())]
    members += [(f"sources/{n}", p.read_bytes()) for n, p in sorted(sources.items())]
    members.append((HASH_MEMBER, f"{digest}\n".encode()))
    fmu_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = fmu_path.with_name(f".{fmu_path.stem}.{os.getpid()}.tmp.fmu")
    try:
        _write_zip(tmp, members)
        _validate(tmp, fmu_path)
        os.replace(tmp, fmu_path)
    finally:
        tmp.unlink(missing_ok=True)


def _sources_for_fmu(common: Path, model_dir: Path, generated: Path) -> dict[str, Path]:
    """File name in ``sources/`` -> file: the glue, the model's C files and model.toml, generated C."""
    files: dict[str, Path] = {}
    candidates = [p for p in (*_source_files(common), *_source_files(model_dir)) if p.suffix in (".c", ".h")]
    candidates += [model_dir / "model.toml"]
    candidates += [generated / n for n in ("model_vars.h", "model_vars.c", "model_access.h")]
    for path in candidates:
        if path.name in files:
            raise FmuError(f"Source file name {path.name} occurs in both {files[path.name]} and {path}; sources/ of "
                           "an FMU is one flat folder, so rename one of them.")
        files[path.name] = path
    return files


def _compiler() -> list[str]:
    """The C compiler command: ``$CC`` split like a shell would (e.g. ``ccache gcc``), else ``cc``."""
    return shlex.split(os.environ.get("CC", "")) or ["cc"]


def _compile(name: str, c_files: list[Path], include_dirs: list[Path], library: Path,
             defines: Sequence[str] = ()) -> None:
    platform_key = next(k for k in _LINK_FLAGS if fmi_platform()[0].startswith(k))
    command = [*_compiler(), *CFLAGS, *_LINK_FLAGS[platform_key], *(f"-D{d}" for d in defines)]
    for folder in include_dirs:
        command += ["-I", str(folder)]
    command += ["-o", str(library), *(str(p) for p in c_files), "-lm"]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
    except FileNotFoundError as exc:
        raise FmuError(f"Cannot build FMU '{name}': C compiler '{command[0]}' not found. Install gcc or clang, "
                       "or set $CC to your compiler.") from exc
    except subprocess.TimeoutExpired as exc:
        raise FmuError(f"Cannot build FMU '{name}': the C compiler did not finish within 600 s.") from exc
    if done.returncode != 0:
        message = (done.stderr + done.stdout).strip()
        raise FmuError(f"Compiling FMU '{name}' failed (exit code {done.returncode}):\n"
                       f"{shlex.join(command)}\n{message}")


def _write_zip(path: Path, members: list[tuple[str, bytes]]) -> None:
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for member, data in members:
            info = zipfile.ZipInfo(member, date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if member.startswith("binaries/") else 0o644) << 16
            zf.writestr(info, data)


def _validate(candidate: Path, final: Path) -> None:
    from fmpy.validation import validate_fmu  # the fmu layer is the only one that imports fmpy

    problems = validate_fmu(str(candidate))
    if problems:
        listing = "\n".join(f"  - {p}" for p in problems)
        raise FmuError(f"The built FMU {final} fails fmpy.validate_fmu ({len(problems)} problems):\n{listing}")


# ---- up-to-date check -------------------------------------------------------------------------------

def _source_files(folder: Path) -> list[Path]:
    """Regular files under ``folder``, sorted; hidden files, editor backups and caches are left out."""
    if not folder.is_dir():
        return []
    files = []
    for path in folder.rglob("*"):
        parts = path.relative_to(folder).parts
        if any(p.startswith(".") or p == "__pycache__" for p in parts) or path.name.endswith("~"):
            continue
        if path.is_file():
            files.append(path)
    return sorted(files)


def _stored_hash(fmu_path: Path) -> str | None:
    try:
        with zipfile.ZipFile(fmu_path) as zf:
            return zf.read(HASH_MEMBER).decode("ascii").strip()
    except (OSError, KeyError, zipfile.BadZipFile, UnicodeDecodeError):
        return None


@contextlib.contextmanager
def _lock(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (POSIX; elsewhere a no-op), so parallel builds do not collide."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+b") as handle:
        try:
            import fcntl
        except ImportError:  # Windows: builds of one model must not run concurrently
            yield
            return
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
