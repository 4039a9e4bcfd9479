"""A run's output folder: which folders may be written, one run at a time, files that are never corrupt.

Guarantees (``docs/recording.md``, "What is kept on failure"):

* every output file is written under a temporary name in its own folder (``.<name>.<pid>.tmp``
  or a sink's ``<name>.partial``) and renamed to its final name when complete
  (:func:`atomic_write_text`; ``os.replace`` is atomic within one file system, POSIX
  ``rename(2)``), so a final name holds a complete file or nothing;
* :class:`RunLock`: one run at a time in a folder -- an ``flock(2)`` on ``.fmu-driver.lock``,
  released by the kernel when the process ends, however it ends (no stale locks);
* :func:`prepare_out_dir`: a folder that holds files but is not a previous run's (no run's
  ``summary.json``) is refused unless ``overwrite`` (a previous run's folder is reused: its run
  files are replaced, other files stay); a folder outside the working directory only when the caller says it
  was given on the command line (``[output] dir`` of a scenario file may not point there);
* :func:`os_error_text`: an ``OSError`` as one line (disk full, file too large, permission
  denied, ...), for the one-line errors of :class:`fmu_driver.errors.OutputError`.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
from pathlib import Path

from .errors import OutputError

#: The files a run writes into its output folder (final names).
RUN_FILES = ("summary.json", "results.parquet", "run.rrd")
#: The lock file of a run in progress.
LOCK_FILE = ".fmu-driver.lock"
#: Suffixes of a run's temporary files (left behind only by a process killed outright).
TEMP_SUFFIXES = (".partial", ".tmp")


def os_error_text(err: OSError) -> str:
    """One line for an ``OSError``: ``disk full`` / ``file size limit reached`` / the strerror."""
    if err.errno == errno.ENOSPC:
        return "disk full (no space left on device)"
    if err.errno == errno.EFBIG:
        return "file too large (file size limit reached: disk quota or ulimit -f)"
    if err.errno == errno.EDQUOT:
        return "disk quota exceeded"
    return err.strerror or str(err).splitlines()[0]


def write_probe(path: str | os.PathLike[str]) -> OSError | None:
    """The error a write to ``path`` meets now, if any (e.g. ``EFBIG``, ``ENOSPC``): names the
    cause when a library's writer thread failed without saying why. Appends one byte: only for
    a file about to be removed."""
    try:
        with open(path, "ab") as f:
            f.write(b"\0")
            f.flush()
            os.fsync(f.fileno())
    except OSError as err:
        return err
    return None


def cut_short(path: str | os.PathLike[str]) -> OSError | None:
    """An ``OSError`` if the file at ``path`` may have been cut off by a writer that could not say
    so (rerun's file writer only logs): its size reached the file size limit (``RLIMIT_FSIZE``),
    or its file system has no free block left; ``None`` otherwise."""
    try:
        import resource

        size = os.stat(path).st_size
        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if soft != resource.RLIM_INFINITY and size >= soft:
            return OSError(errno.EFBIG, os.strerror(errno.EFBIG), str(path))
        if os.statvfs(path).f_bfree == 0:
            return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    except (ImportError, OSError):
        pass
    return None


def is_run_file(name: str) -> bool:
    """True for a file a run writes (final or temporary name) and the lock file."""
    if name in RUN_FILES or name == LOCK_FILE:
        return True
    base = name.lstrip(".")
    return any(base.startswith(f) and base.endswith(TEMP_SUFFIXES) for f in RUN_FILES)


def is_previous_run(folder: Path) -> bool:
    """True if ``folder`` holds a run's ``summary.json`` (a JSON object with status and steps)
    or the leftovers of a run in progress / killed (lock file, temporary names)."""
    try:
        names = [p.name for p in folder.iterdir()]
    except OSError:
        return False
    if any(n == LOCK_FILE or (is_run_file(n) and n not in RUN_FILES) for n in names):
        return True
    try:
        s = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(s, dict) and "status" in s and "steps" in s


def prepare_out_dir(out: str | os.PathLike[str], *, from_command_line: bool, overwrite: bool = False,
                    key: str = "[output] dir") -> Path:
    """Check (and create) a run's output folder before any work.

    Parameters
    ----------
    out
        The folder.
    from_command_line
        ``True`` if the user gave it on the command line (``--out``): it may be anywhere;
        ``False`` (``[output] dir`` of a scenario file): it must be inside the working directory.
    overwrite
        Accept a folder that holds files a run does not write (they are left alone).
    key
        How the folder was given, for the messages.

    Returns
    -------
    pathlib.Path
        The folder (created if missing).

    Raises
    ------
    OutputError
        One line: outside the working directory, not a folder, holds other files, or cannot be
        created / written.
    """
    path = Path(out)
    if not from_command_line:
        cwd = Path.cwd().resolve()
        resolved = (cwd / path).resolve()
        if resolved != cwd and cwd not in resolved.parents:
            raise OutputError(f"{key} {str(out)!r} is outside the working directory {cwd}; a scenario "
                              f"file may only write below it (give --out {out} on the command line)")
    if path.exists() and not path.is_dir():
        raise OutputError(f"{path}: output folder is not a folder")
    if path.is_dir() and not overwrite:
        try:
            names = sorted(p.name for p in path.iterdir())
        except OSError as err:
            raise OutputError(f"{path}: cannot read the output folder ({os_error_text(err)})") from None
        others = [n for n in names if not is_run_file(n)]
        if others and not is_previous_run(path):
            shown = ", ".join(others[:3]) + (f" and {len(others) - 3} more" if len(others) > 3 else "")
            raise OutputError(f"{path}: output folder holds files that are not a previous run's "
                              f"({shown}); choose another folder or give --overwrite")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"{path}: cannot create the output folder ({os_error_text(err)})") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"{path}: output folder is not writable")
    return path


class RunLock:
    """Hold ``<folder>/.fmu-driver.lock`` for a run (``with RunLock(out): ...``).

    Raises
    ------
    OutputError
        Another process holds the lock (a run in progress into the same folder), or the lock
        file cannot be created.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.path = Path(folder) / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> "RunLock":
        """Take the lock at once or raise :class:`OutputError` (never waits)."""
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as err:
            raise OutputError(f"{self.path.parent}: cannot create the lock file "
                              f"{LOCK_FILE} ({os_error_text(err)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                other = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise OutputError(f"{self.path.parent}: another run (pid {other}) is writing into this "
                              f"folder; wait for it or choose another --out") from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        except OSError:
            pass  # the pid is informative only
        self._fd = fd
        return self

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(fd)

    def __enter__(self) -> "RunLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def temp_name(path: str | os.PathLike[str]) -> Path:
    """The temporary name of ``path`` in its own folder: ``.<name>.<pid>.tmp``."""
    p = Path(path)
    return p.with_name(f".{p.name}.{os.getpid()}.tmp")


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` via a temporary file in the same folder and ``os.replace``.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputError
        One line naming ``path`` (e.g. disk full); ``path`` is then untouched and the temporary
        file removed.
    """
    p = Path(path)
    tmp = temp_name(p)
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{p}: cannot write ({os_error_text(err)})") from None
    return p


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]):
    """A file written whole or not at all: yields a temporary path beside ``path`` (:func:`temp_name`)
    for the caller to write, then renames it to ``path`` (``os.replace``) once the block completes.

    Exported FMUs, linear-model and report files use it, so a full disk, a read-only folder or an
    interrupt leaves an earlier ``path`` as it was and no cut file under any name.

    Raises
    ------
    OutputError
        An ``OSError`` in the block or the rename, as one line naming ``path``; any other exception
        passes through. The temporary file is removed either way.
    """
    p = Path(path)
    tmp = temp_name(p)
    try:
        yield tmp
        with open(tmp, "rb") as fh:  # on disk before the rename: a crash leaves the old file or the new
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{p}: cannot write ({os_error_text(err)})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def check_writable(path: str | os.PathLike[str], option: str, *, create: bool = False) -> None:
    """Refuse, before any work, an output file ``path`` (given as ``option``) whose folder does not
    exist or cannot be written (read-only file system, permissions, disk full): a probe file is
    created and removed beside it. ``create``: the writer makes missing folders, so the nearest
    existing one is probed instead.

    Raises
    ------
    OutputError
        One line naming the option and the path.
    """
    p = Path(path)
    folder = p.resolve().parent
    while create and not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise OutputError(f"{option} {path}: the folder {folder} {what}")
    if p.is_dir():
        raise OutputError(f"{option} {path}: is a folder; expected a file name")
    probe = temp_name(folder / f"probe-{p.name}")
    err = write_probe(probe)
    try:
        probe.unlink()
    except OSError:
        pass
    if err is not None:
        raise OutputError(f"{option} {path}: cannot write into {folder} ({os_error_text(err)})")


def remove_run_files(folder: str | os.PathLike[str]) -> None:
    """Delete what an earlier run left in ``folder`` (final and temporary names; other files stay)."""
    folder = Path(folder)
    for p in folder.iterdir():
        if p.name != LOCK_FILE and is_run_file(p.name):
            try:
                p.unlink()
            except FileNotFoundError:
                pass
            except OSError as err:
                raise OutputError(f"{p}: cannot remove the earlier run's file ({os_error_text(err)})") from None
