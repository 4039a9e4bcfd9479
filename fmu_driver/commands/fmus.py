"""``fmu-driver fmus list|build [NAME] [--fmi-version 2|3]``: the bundled FMUs."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fmus`` subcommand."""
    p = subparsers.add_parser("fmus", help="list or build the bundled vehicle/aircraft FMUs",
                              description="List or build the bundled FMUs (built on first use into a cache).")
    p.add_argument("action", choices=("list", "build"), help="list the models, or build one (or all) and print paths")
    p.add_argument("name", nargs="?", help="model to build (default: all)")
    p.add_argument("--fmi-version", choices=("2", "3", "2.0", "3.0"), default="2",
                   help="FMI version of the built FMU (default: 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the model list, or build and print ``<name>\\t<path>`` per model."""
    import vehicle_fmus

    if args.action == "list":
        for name in vehicle_fmus.available(include_test=True):
            tag = " (test helper)" if name in vehicle_fmus.TEST_FMUS else ""
            print(f"{name}{tag}: {vehicle_fmus.describe(name)}")
        return 0
    names = [args.name] if args.name else vehicle_fmus.available()
    for name in names:
        print(f"{name}\t{vehicle_fmus.build(name, args.fmi_version)}")
    return 0
