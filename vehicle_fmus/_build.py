"""Build a bundled model into an ``.fmu`` with fmpy's own build path, with a cache.

The cache key is a hash of every source the binary depends on (framework, model,
code generator, fmpy's headers), so an edit to any of them triggers a rebuild.
Builds go to a private temporary directory and are published with an atomic
``os.replace``, so concurrent builds of the same FMU are safe.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import zipfile
from pathlib import Path

from fmu_driver.errors import BuildError

from ._codegen import config_header, fmi2_model_description, fmi3_build_description, fmi3_model_description
from ._spec import PACKAGE_DIR, load_spec, model_dir

FRAMEWORK_DIR = PACKAGE_DIR / "framework"
FMI_VERSIONS = {"2": "2.0", "2.0": "2.0", "3": "3.0", "3.0": "3.0"}
_fd_lock = threading.Lock()


def cache_dir() -> Path:
    """``$FMU_DRIVER_CACHE`` if set, else ``~/.cache/fmu-driver/fmus``."""
    env = os.environ.get("FMU_DRIVER_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "fmu-driver" / "fmus"


def normalize_version(fmi_version: str) -> str:
    try:
        return FMI_VERSIONS[str(fmi_version)]
    except KeyError:
        raise BuildError(f"fmi_version {fmi_version!r}: expected '2.0' or '3.0'") from None


def _source_files(name: str | Path, fmi: str) -> list[Path]:
    adapter = "fmi2.c" if fmi == "2.0" else "fmi3.c"
    fw = [FRAMEWORK_DIR / f for f in ("model.h", "core.c", "expm.c", adapter)]
    return fw + [model_dir(name) / "model.c"]


def source_hash(name: str | Path, fmi: str) -> str:
    """Hash of everything that determines the built FMU (``name``: bundled name or model folder)."""
    import fmpy

    h = hashlib.sha256(f"{load_spec(name).name if isinstance(name, Path) else name}\0{fmi}\0".encode())
    c_code = Path(fmpy.__file__).parent / "c-code"
    deps = _source_files(name, fmi) + [model_dir(name) / "model.json"]
    deps += [PACKAGE_DIR / f for f in ("_spec.py", "_codegen.py", "_build.py")]
    deps += sorted(c_code.iterdir())
    for path in deps:
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def check_toolchain() -> None:
    """Raise BuildError with one line if cmake or a C compiler is missing."""
    missing = [tool for tool, ok in (("cmake", shutil.which("cmake")),
                                     ("a C compiler (gcc)", shutil.which("cc") or shutil.which("gcc")))
               if not ok]
    if missing:
        raise BuildError(
            f"building the bundled FMUs needs {' and '.join(missing)}: install them "
            "(e.g. 'apt-get install cmake gcc' or 'conda install cmake c-compiler')"
        )


@contextlib.contextmanager
def _redirect_fds(log_path: Path):
    """Send the child processes' stdout/stderr (cmake, compiler) to ``log_path``."""
    with _fd_lock, open(log_path, "w") as log:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = os.dup(1), os.dup(2)
        try:
            os.dup2(log.fileno(), 1)
            os.dup2(log.fileno(), 2)
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def _stage(name: str | Path, fmi: str, token: str, unzipdir: Path) -> None:
    """Write the source FMU (modelDescription.xml + sources/) into ``unzipdir``."""
    spec = load_spec(name)
    src = unzipdir / "sources"
    src.mkdir(parents=True)
    files = _source_files(name, fmi)
    for f in files:
        shutil.copyfile(f, src / f.name)
    (src / "config.h").write_text(config_header(spec, token))
    c_sources = [f.name for f in files if f.suffix == ".c"]
    if fmi == "2.0":
        (unzipdir / "modelDescription.xml").write_text(fmi2_model_description(spec, token, c_sources))
    else:
        (unzipdir / "modelDescription.xml").write_text(fmi3_model_description(spec, token))
        (src / "buildDescription.xml").write_text(fmi3_build_description(spec, c_sources))


def _zip(unzipdir: Path, target: Path) -> None:
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(unzipdir.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(unzipdir).as_posix())


def build_fmu(name: str | Path, fmi_version: str = "2.0") -> Path:
    """Return the cached ``.fmu`` of model ``name``, building it first if needed.

    Parameters
    ----------
    name : str or pathlib.Path
        A bundled model's name, or the folder of a generated model (its ``model.json`` and
        ``model.c`` on the shared framework, e.g. written by ``fmu_driver.export``).
    fmi_version : str
        ``"2.0"`` or ``"3.0"``.

    Returns
    -------
    pathlib.Path
        The ``.fmu`` in :func:`cache_dir`, named ``<model>-fmi<v>-<source hash>.fmu``.

    Raises
    ------
    BuildError
        Missing toolchain or a failed compile (one line with the compiler's last output).
    """
    from fmpy.build import build_platform_binary

    fmi = normalize_version(fmi_version)
    digest = source_hash(name, fmi)
    label = load_spec(name).name if isinstance(name, Path) else name
    target = cache_dir() / f"{label}-fmi{fmi[0]}-{digest}.fmu"
    if target.exists():
        return target
    check_toolchain()
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp_dir = tempfile.TemporaryDirectory(prefix=f"build-{label}-", dir=target.parent)
    except OSError as err:
        raise BuildError(_cache_error(target.parent, err)) from None
    token = "{" + f"{label}-{fmi}-{digest}" + "}"
    with tmp_dir as tmp:
        tmp = Path(tmp)
        unzipdir, build_dir = tmp / "fmu", tmp / "cmake"
        build_dir.mkdir()
        _stage(name, fmi, token, unzipdir)
        log = tmp / "build.log"
        try:
            with _redirect_fds(log):
                build_platform_binary(unzipdir, build_dir,
                                      cmake_options={"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"})
        except (subprocess.CalledProcessError, OSError) as err:
            tail = " | ".join(log.read_text(errors="replace").strip().splitlines()[-5:])
            raise BuildError(f"building FMU {label!r} (FMI {fmi}) failed: {err}; last output: {tail}") from err
        # The cmake build leaves nothing but the binary in unzipdir/binaries.
        part = tmp / "out.fmu"
        try:
            _zip(unzipdir, part)
            os.replace(part, target)
        except OSError as err:
            raise BuildError(_cache_error(target.parent, err)) from None
    return target


def _cache_error(folder: Path, err: OSError) -> str:
    """One line naming the cache folder and where it came from (``FMU_DRIVER_CACHE`` or the
    default); was ``error: /path: File exists`` for a cache that is a file."""
    from fmu_driver.outputs import os_error_text

    why = os_error_text(err)
    if isinstance(err, FileExistsError) or (isinstance(err, NotADirectoryError)):
        why += ": it or a folder above it is a file"
    elif isinstance(err, PermissionError):
        why += ": not writable"
    env = os.environ.get("FMU_DRIVER_CACHE")
    where = f"FMU_DRIVER_CACHE={env}" if env else f"the default FMU cache {folder} (FMU_DRIVER_CACHE unset)"
    return (f"{where}: cannot build FMUs there ({why}); set FMU_DRIVER_CACHE to a writable folder")
