"""``fmu-driver validate FILE``: check a scenario file (schema, FMU variables, connections, design).

Prints one ``ok`` line, then one line per note: vehicle inputs left unconnected and the values
they hold, declared units passed unconverted, the internal model's quality and whether it agrees
with the vehicle FMU linearised at the start point (a ``warning:`` line with the figures when
not). ``docs/own-fmu.md`` says what each means.
"""

from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("validate", help="check a scenario file without running it",
                              description=__doc__.splitlines()[0])
    p.add_argument("file", help="scenario .toml, or a sweep file (a top-level base key, docs/sweep.md)")
    p.add_argument("--schema-only", action="store_true",
                   help="only the file's keys and values (no FMU build, no driver design)")
    p.set_defaults(func=handler)


def handler(args) -> int:
    from ..limits import check_scenario as check_limits
    from ..scenario import build, load
    from ..scenario.summary import check_reference
    from ..sweep.check import is_sweep_file, validate_sweep

    from ..scenario.load import check_text_file

    check_text_file(Path(args.file))  # /dev/zero, a FIFO: refused before anything reads it
    if is_sweep_file(args.file):  # a sweep file: every point checked, the first one built
        print("\n".join(validate_sweep(args.file, args.schema_only)))
        return 0
    sc = load(args.file)
    check_limits(sc)      # resource estimates, physiological bounds
    check_reference(sc)   # every file the run will read: the reference here, the others in build
    if not args.schema_only:
        run = build(sc, progress=False, compare=True)
        print(f"{sc.file}: ok ({sc.driver['task']} task, vehicle {sc.vehicle.fmu}, "
              f"{len(run.connections)} connections, {len(run.record)} recorded signals, "
              f"h = {sc.step} s, {sc.run['duration']} s)")
        for note in run.notes:
            print(f"  {note}")
    else:
        print(f"{sc.file}: ok (schema)")
    return 0
