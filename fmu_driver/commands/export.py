"""``fmu-driver export SCENARIO --out driver.fmu | --system loop.fmu | --ssp loop.ssp``: native FMUs.

``--out``: the scenario's driver, designed as ``fmu-driver run`` would (task, parameters,
internal model, ``dt``, path), as a co-simulation FMU (FMI 2.0 or 3.0) that needs no Python at
run time. ``--system``: the whole closed loop (forcing, driver, vehicle, further FMUs and the
connections) as one container FMU whose outputs carry the run's signal names. ``--ssp``: the
same loop as an SSP 1.0 package. ``docs/export.md`` says how to use each in another host.
"""

from __future__ import annotations

from ..errors import ScenarioError


def register(subparsers) -> None:
    p = subparsers.add_parser("export", help="write the scenario's driver, or its whole loop, as native FMUs",
                              description=__doc__.splitlines()[0])
    p.add_argument("scenario", help="scenario .toml (or a bundled scenario's name)")
    p.add_argument("--out", help="the driver's .fmu to write")
    p.add_argument("--system", help="the whole loop as one container .fmu to write")
    p.add_argument("--ssp", help="the whole loop as an SSP package (.ssp) to write")
    p.add_argument("--fmi-version", default="2", choices=["2", "3", "2.0", "3.0"],
                   help="FMI version of the exported FMUs (default 2; the container is FMI 2.0)")
    p.add_argument("--internals", action="store_true",
                   help="--out: also output the driver's internals (percepts, estimates, command, cost terms)")
    p.set_defaults(func=handler)


def handler(args) -> int:
    from ..bundled import resolve
    from ..scenario import build, load

    path = resolve(args.scenario)
    if not (args.out or args.system or args.ssp):
        raise ScenarioError(path, "export", "nothing to write: give --out driver.fmu, --system loop.fmu "
                            "and/or --ssp loop.ssp")
    from ..outputs import check_writable

    for option in ("out", "system", "ssp"):  # before the build and the C compile, not after
        if getattr(args, option):
            check_writable(getattr(args, option), f"--{option}", create=True)
    run = build(load(path), progress=False)
    version = args.fmi_version[0] + ".0"
    if args.out:
        from ..export.scenario import export_scenario_driver

        out = export_scenario_driver(run, args.out, fmi_version=version, internals=args.internals)
        print(f"{out}: {run.task.kind} driver, dt = {run.design.dt:g} s, FMI {version} co-simulation")
    if args.system:
        from ..export.container import export_system

        out = export_system(run, args.system, fmi_version=version)
        print(f"{out}: the whole loop ({', '.join(c.name for c in run.components)}) as one FMI 2.0 "
              f"co-simulation container, step {run.step:g} s")
    if args.ssp:
        from ..export.ssp import export_ssp

        out = export_ssp(run, args.ssp, fmi_version=version)
        print(f"{out}: the whole loop as an SSP 1.0 package (SystemStructure.ssd, {len(run.components)} "
              "components and their FMUs)")
    return 0
