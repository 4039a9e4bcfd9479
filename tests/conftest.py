"""Shared fixtures: the bundled FMUs, built once per session (cached across sessions), and
:func:`needs_data`, the skip marker of tests that need a data set of the data folder (``fmu_driver.datasets``)."""

from __future__ import annotations

from pathlib import Path

from fmu_driver.blas_threads import one_blas_thread

one_blas_thread()  # as the CLI: before numpy is first imported (and inherited by fit workers)

import signal  # noqa: E402

# A test session started in the background of a non-interactive shell inherits SIGINT ignored
# (POSIX), and Python then keeps it ignored: the Ctrl-C tests (in this process and in the CLI
# subprocesses, which inherit the disposition) would test nothing. Restore Python's default.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

import pytest  # noqa: E402

from fmu_driver.datasets import data_available, data_dir  # noqa: E402


def needs_data(name: str) -> pytest.MarkDecorator:
    """Skip marker for tests that read data set ``name`` (e.g. ``"ae2224i"``) when it is absent.

    Use as ``@needs_data("ae2224i")`` on a test or ``pytestmark = needs_data("ae2224i")`` in a
    module; the skip reason is one line naming the folder that was looked in.
    """
    return pytest.mark.skipif(not data_available(name),
                              reason=f"needs data set {name!r}, not in {data_dir()} (set FMU_DRIVER_DATA)")


class BuiltFmus:
    """Lazy map ``(name, fmi_version) -> Path`` of built FMUs (``vehicle_fmus.build``)."""

    def __init__(self) -> None:
        self._paths: dict[tuple[str, str], Path] = {}

    def __call__(self, name: str, fmi_version: str = "2.0") -> Path:
        import vehicle_fmus

        key = (name, fmi_version)
        if key not in self._paths:
            self._paths[key] = vehicle_fmus.build(name, fmi_version)
        return self._paths[key]


@pytest.fixture(scope="session")
def built_fmus() -> BuiltFmus:
    """Call ``built_fmus(name, fmi_version="2.0")`` for the path of a built ``.fmu``."""
    return BuiltFmus()


@pytest.fixture(scope="session")
def lti_fmus(tmp_path_factory) -> dict[str, Path]:
    """The pitch-like LTI plant (``tests/lti_fmu.py``) as FMI 3.0 CS (names ``stick``/``pitch``,
    ``pitch_rate``) and FMI 2.0 CS+ME (``u``/``theta``, ``q``)."""
    from lti_fmu import A2, B2, C2, D2, build_lti_fmu

    tmp = tmp_path_factory.mktemp("lti")
    return {
        "fmi3": build_lti_fmu(tmp, "Plant3", A2, B2, C2, D2, ["stick"], ["pitch", "pitch_rate"],
                              "3.0", units={"pitch": "rad"}),
        "fmi2": build_lti_fmu(tmp, "Plant2", A2, B2, C2, D2, ["u"], ["theta", "q"], "2.0"),
    }


@pytest.fixture
def cli_command(monkeypatch):
    """``install(name, func)``: the CLI gains a subcommand ``name`` running ``func(args)`` (for the
    tests of what ``cli.main`` makes of a command's result, warnings and exceptions)."""
    from fmu_driver import cli

    real = cli.build_parser

    def install(name, func):
        def parser(only=None):
            p = real("scenarios")
            p._subparsers._group_actions[0].add_parser(name).set_defaults(func=func)
            return p

        monkeypatch.setattr(cli, "build_parser", parser)

    return install
