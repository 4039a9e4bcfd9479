"""``fmu-driver inspect FMU``: list an FMU's variables (causality, type, unit, start)."""

from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser("inspect", help="list the variables of an FMU (or bundled model name)",
                              description=__doc__.splitlines()[0])
    p.add_argument("fmu", help=".fmu path or bundled model name (e.g. aircraft_pitch)")
    p.add_argument("--fmi-version", default="2.0", choices=("2.0", "3.0"),
                   help="FMI version when building a bundled model")
    p.set_defaults(func=handler)


def handler(args) -> int:
    from ..cosim.fmu_component import describe_fmu, read_fmu_description
    from ..scenario import BUNDLED

    path = args.fmu
    if args.fmu in BUNDLED:
        import vehicle_fmus

        path = str(vehicle_fmus.build(args.fmu, args.fmi_version))
    md = read_fmu_description(path)
    kinds = [k for k, v in (("CS", md.coSimulation), ("ME", md.modelExchange)) if v is not None]
    print(f"{md.modelName}: FMI {md.fmiVersion} ({', '.join(kinds)}), {path}")
    rows = describe_fmu(path)
    cols = ("name", "causality", "variability", "type", "unit", "start")
    width = {c: max(len(c), *(len(r[c]) for r in rows)) for c in cols}
    print("  ".join(c.ljust(width[c]) for c in cols) + "  description")
    for r in rows:
        print("  ".join(r[c].ljust(width[c]) for c in cols) + "  " + r["description"])
    return 0
