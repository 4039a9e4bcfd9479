"""The ``fmu-driver`` command line: a thin dispatcher over the subcommand modules.

Each subcommand lives in ``fmu_driver/commands/<name>.py`` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
taking the parsed arguments and returning an exit code.
"""

from __future__ import annotations

from .blas_threads import one_blas_thread

one_blas_thread()  # before numpy is first imported

import argparse  # noqa: E402
import importlib  # noqa: E402
import os  # noqa: E402
import pkgutil  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402

from . import __version__  # noqa: E402
import warnings  # noqa: E402

from .errors import FmuDriverError, RunAborted  # noqa: E402
from .outputs import os_error_text  # noqa: E402
from .text import printable  # noqa: E402


#: Environment variable that lets an unexpected exception's traceback through (debugging).
TRACEBACK_ENV = "FMU_DRIVER_TRACEBACK"
#: Exit code of an unexpected exception (sysexits.h EX_SOFTWARE: an internal software error).
INTERNAL_ERROR = 70


def _innermost_project_frame(err: BaseException) -> str:
    """`` at fmu_driver/x.py:N`` of the innermost traceback frame inside this package, or ``""``."""
    import traceback

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    frames = [f for f in traceback.extract_tb(err.__traceback__)
              if os.path.abspath(f.filename).startswith(os.path.join(root, "fmu_driver") + os.sep)]
    if not frames:
        return ""
    return f" at {os.path.relpath(frames[-1].filename, root)}:{frames[-1].lineno}"


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``prog: error: ...; see prog --help``),
    exit status 2, like every other bad input (argparse prints the usage block first)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {printable(message)} (see {self.prog} --help)\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or of ``only`` that one (a command line naming its
    subcommand needs no other command's module, nor what that module imports).

    Parameters
    ----------
    only
        A subcommand's name (a module of :mod:`fmu_driver.commands`); ``None``: all of them.

    Returns
    -------
    argparse.ArgumentParser
    """
    parser = _Parser(
        prog="fmu-driver",
        description="The Nash & Cole LQG driver/pilot model in co-simulation with vehicle FMUs, "
                    "recorded to rerun; parameter identification from measured tracking data.")
    parser.add_argument("--version", action="version", version=f"fmu-driver {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    from . import commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if only is None or info.name == only:
            importlib.import_module(f"{commands.__name__}.{info.name}").register(sub)
    return parser


def _named_command(argv: list[str]) -> str | None:
    """The subcommand ``argv`` names (its first word not an option), if it is one; else ``None``."""
    from . import commands

    first = next((a for a in argv if not a.startswith("-")), None)
    names = {m.name for m in pkgutil.iter_modules(commands.__path__)}
    return first if first in names else None


def main(argv: list[str] | None = None) -> int:
    """Run ``fmu-driver ARGV`` (default: the process's arguments); the exit code.

    A stop signal before the command has started is ``interrupted`` (130); once the command
    has returned, its result stands (a late Ctrl-C of the real command line is ignored while
    the interpreter exits, instead of killing it with its files complete but no exit code).
    """
    whole = argv is None
    try:
        code = _main(sys.argv[1:] if whole else list(argv))
    except KeyboardInterrupt:
        print("fmu-driver: interrupted", file=sys.stderr)
        code = 130
    if whole and threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)
    return code


def _main(argv: list[str]) -> int:
    # rerun's Rust side logs a failed file write as coloured lines of its own; the recording's
    # failure reaches the user as the one-line error instead (set before rerun is imported)
    os.environ.setdefault("RUST_LOG", "off")
    parser = build_parser(_named_command(argv))
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    # numpy/scipy warnings never reach the terminal as warnings: on an error the one-line error
    # says what went wrong; on success each distinct one is one "note:" line
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = int(args.func(args) or 0)
        except RunAborted as err:
            print(f"fmu-driver {args.command}: error: {printable(err)}", file=sys.stderr)
            return err.exit_code
        except FmuDriverError as err:
            print(f"fmu-driver {args.command}: error: {printable(err)}", file=sys.stderr)
            return 1
        except OSError as err:
            where = f"{err.filename}: " if err.filename else ""
            print(f"fmu-driver {args.command}: error: {printable(where)}{os_error_text(err)}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(f"fmu-driver {args.command}: interrupted", file=sys.stderr)
            return 130
        except RecursionError:
            named = getattr(args, "file", None) or getattr(args, "scenario", None)
            print(f"fmu-driver {args.command}: error: {printable(str(named)) + ': ' if named else ''}nested too "
                  "deeply to read (arrays or tables within each other thousands of levels deep)", file=sys.stderr)
            return 1
        except Exception as err:  # a bug met on the way, not a known bad input: still one line
            if os.environ.get(TRACEBACK_ENV):
                raise
            where = _innermost_project_frame(err)
            text = str(err).strip().splitlines()[0] if str(err).strip() else ""
            print(f"fmu-driver {args.command}: internal error: {type(err).__name__}"
                  f"{': ' + printable(text) if text else ''}{where} (a bug, not your input as far as we "
                  f"know: rerun with {TRACEBACK_ENV}=1 for the traceback and report it)", file=sys.stderr)
            return INTERNAL_ERROR
    seen = []
    for w in (caught if code == 0 else ()):  # a failed command's one error line stands alone
        text = f"note: {w.category.__name__}: {str(w.message).splitlines()[0] if str(w.message) else ''}"
        if text not in seen:
            seen.append(text)
            print(printable(text), file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
