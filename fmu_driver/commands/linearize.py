"""``fmu-driver linearize FMU --input NAME [--input NAME] --outputs A,B,... [--at name=value ...]``."""

from __future__ import annotations

import argparse
from pathlib import Path


def _assignment(text: str) -> tuple[str, float | int | bool]:
    """``name=value``: ``true``/``false`` is a bool, an integer literal an int, else a float
    (the FMI layer checks the value against the variable's type)."""
    name, sep, value = text.partition("=")
    try:
        if not sep or not name.strip():
            raise ValueError
        v = value.strip()
        if v.lower() in ("true", "false"):
            return name.strip(), v.lower() == "true"
        try:
            return name.strip(), int(v)
        except ValueError:
            return name.strip(), float(v)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--at {text!r}: expected name=value with a number or true/false, "
                                         "e.g. U=25") from None


#: Wall-time limit [s] of ``fmu-driver linearize`` (the bundled FMUs take well under a second).
DEFAULT_TIMEOUT = 300.0


def _positive(text: str) -> float:
    try:
        value = float(text)
        if not (value > 0 and value < float("inf")):
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"--timeout {text!r}: expected a positive number of seconds") from None
    return value


def _names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError("--outputs: expected a comma-separated list of output names")
    return names


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``linearize`` subcommand."""
    from ..linearize import METHODS

    p = subparsers.add_parser(
        "linearize", help="linear model of an FMU around an operating point (the driver's internal model)",
        description="Linearise an FMU from its input(s) to the outputs the driver senses: Jacobians for "
                    "Model Exchange, pulse experiments and an eigensystem realisation for Co-Simulation-only "
                    "FMUs. Prints matrices, poles, DC gains, the method and the fit quality.")
    p.add_argument("fmu", help="path of a .fmu, or the name of a bundled FMU (fmu-driver fmus list)")
    p.add_argument("--input", action="append", required=True, metavar="NAME", dest="inputs",
                   help="input; repeat for more (the first is the control input, others disturbances)")
    p.add_argument("--outputs", required=True, type=_names, metavar="A,B,...", help="outputs, comma-separated")
    p.add_argument("--at", action="append", type=_assignment, default=[], metavar="name=value",
                   help="operating point: parameter, input or state start value (SI units); repeatable")
    p.add_argument("--method", choices=METHODS, default="auto", help="linearisation route (default: auto)")
    p.add_argument("--dt", type=float, default=None, help="communication step of CS experiments [s]")
    p.add_argument("--no-validate", action="store_true", help="skip the multisine validation experiment")
    p.add_argument("--out", type=Path, default=None, metavar="FILE.json", help="write the linear model file")
    p.add_argument("--timeout", type=_positive, default=DEFAULT_TIMEOUT, metavar="S",
                   help=f"wall-time limit of the whole linearisation [s] (default {DEFAULT_TIMEOUT:g}): an FMU "
                        "that hangs is stopped and named in one line")
    p.set_defaults(func=run)


def _resolve(fmu: str) -> Path:
    path = Path(fmu)
    if path.exists():
        return path
    import vehicle_fmus

    if fmu in vehicle_fmus.available():
        return vehicle_fmus.build(fmu)
    from ..errors import FmuError

    raise FmuError(f"{fmu}: no such FMU file, nor a bundled FMU ({', '.join(vehicle_fmus.available())})")


def run(args: argparse.Namespace) -> int:
    """Linearise, print the model and optionally write it."""
    from ..linearize import linearize

    from ..supervise import call_supervised

    fmu = _resolve(args.fmu)
    if args.out is not None:  # a folder that cannot be written is refused before the experiments
        from ..outputs import check_writable

        check_writable(args.out, "--out")
    # the FMU runs in a supervised worker: a crash, exit or signal is one line, not a dead CLI
    model = call_supervised(linearize, fmu, args.inputs, args.outputs, what=f"linearize {fmu}",
                            at=dict(args.at), method=args.method, dt=args.dt,
                            validate=not args.no_validate, timeout=args.timeout)
    print(model.describe())
    if args.out is not None:
        print(f"wrote {model.to_json(args.out)}")
    return 0
