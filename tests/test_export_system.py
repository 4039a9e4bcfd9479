"""Issue 14, items 3-4: the whole loop without Python, as a container FMU and as an SSP package.

* ``fmpy.simulate_fmu`` of the container (``--system``) reproduces the fmu-driver run to 1e-10
  on every exchanged signal: the container transfers its connections in the listed order before
  stepping, and the links are listed in the master's Gauss-Seidel order, so the host's stepping
  order equals the master's -- also for the lane change, whose vehicle output ``a_y`` feeds
  through from ``delta_sw``.
* fmpy's SSP simulator is a Jacobi host (every component stepped on the outputs of the previous
  step, connectors starting at 0.0, row ``k`` holding the outputs at ``t_(k+1)``): its run is
  compared with the fmu-driver components stepped in that same order (:func:`_jacobi`, the run
  with the host's one-step delays inserted), and its difference from the master's run is stated
  and asserted: the open-loop forcing is the master's shifted by one row, exactly; the loop
  differs from the master's (the delays are real).
* ``validate_fmu`` is clean for every exported FMU and the container; no binary links libpython.
"""

import re
import shutil
import subprocess
import tomllib
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from fmu_driver.bundled import resolve
from fmu_driver.cli import main
from fmu_driver.errors import ExportError
from fmu_driver.export.container import write_container
from fmu_driver.export.ssp import PARAMETERS, write_ssp
from fmu_driver.export.system import system_parts
from fmu_driver.scenario import build, from_dict

pytestmark = pytest.mark.skipif(shutil.which("cmake") is None, reason="building FMUs needs cmake")

CASES = [("pitch_tracking", 20.0), ("iso3888_linear", 12.0)]


def _run(name, duration, connections=None):
    src = resolve(name)
    doc = tomllib.loads(src.read_text())
    doc["run"]["duration"] = duration
    doc["run"].pop("analysis_window", None)
    doc.pop("output", None)
    if connections:
        doc.setdefault("connections", {}).update(connections)
    return build(from_dict(doc, src), progress=False)


def _simulate_container(fmu, run):
    import fmpy

    return fmpy.simulate_fmu(str(fmu), stop_time=run.duration, step_size=run.step,
                             output_interval=run.step)


def _assert_reproduces(run, r, names):
    a = run.master().run(run.duration).raise_error()
    n = len(a.time)
    assert len(r) == n + 1                      # fmpy also records t = duration
    np.testing.assert_allclose(r["time"][:n], a.time, rtol=0, atol=1e-9)
    for name in names:
        scale = max(np.abs(a[name]).max(), 1.0)
        np.testing.assert_allclose(r[name][:n], a[name], rtol=0, atol=1e-10 * scale, err_msg=name)


@pytest.mark.parametrize("name, duration", CASES)
def test_the_container_reproduces_the_run(name, duration, tmp_path):
    from fmpy.validation import validate_fmu

    run = _run(name, duration)
    parts = system_parts(run, tmp_path / "parts")
    fmu = write_container(parts, tmp_path / "loop.fmu")
    for comp in parts.components:
        assert validate_fmu(str(comp.fmu)) == [], comp.name
    assert validate_fmu(str(fmu)) == []
    r = _simulate_container(fmu, run)
    exchanged = [n for n, _ in run.record if n in parts.signals]
    assert set(exchanged) >= {"vehicle.theta", "driver.u"} or "vehicle.a_y" in exchanged
    assert set(r.dtype.names) >= set(parts.signals)   # the run's signal names
    _assert_reproduces(run, r, parts.signals)


def test_a_scaled_connection_runs_through_a_gain_fmu(tmp_path):
    run = _run("pitch_tracking", 5.0, {"vehicle.f_d": {"source": "task.f_d", "gain": 0.5, "offset": 0.001}})
    parts = system_parts(run, tmp_path / "parts")
    assert "gain_vehicle_f_d" in [c.name for c in parts.components]
    r = _simulate_container(write_container(parts, tmp_path / "loop.fmu"), run)
    _assert_reproduces(run, r, parts.signals)


def _jacobi(run, n):
    """fmpy.ssp.simulation's schedule on the run's own components: each step sets every input from
    the outputs read after the previous step (0.0 before the first), steps every component, reads."""
    for c in run.components:
        c.setup(0.0)
    held = {con.target: 0.0 for con in run.connections}
    rows = []
    for k in range(n):
        for c in run.components:
            cons = [con for con in run.connections if con.target.split(".")[0] == c.name]
            if cons:
                c.set([con.target.split(".", 1)[1] for con in cons], np.array([held[con.target] for con in cons]))
            c.do_step(k * run.step, run.step)
        values = {}
        for c in run.components:
            names = [v.name for v in c.outputs]
            values.update({f"{c.name}.{v}": x for v, x in zip(names, c.get(names))})
        for con in run.connections:
            held[con.target] = con.gain * values[con.source] + con.offset
        rows.append(values)
    for c in run.components:
        c.terminate()
    return rows


@pytest.mark.parametrize("name, duration", CASES)
def test_fmpys_ssp_simulator_runs_the_package_as_a_jacobi_host(name, duration, tmp_path):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd, read_ssv

    run = _run(name, duration)
    parts = system_parts(run, tmp_path / "parts")
    ssp = write_ssp(parts, tmp_path / "loop.ssp")
    ssd = read_ssd(str(ssp))                                          # validates against the SSP 1.0 schema
    assert [e.name for e in ssd.system.elements] == [c.name for c in parts.components]
    with zipfile.ZipFile(ssp) as zf:
        assert {f"resources/{c.name}.fmu" for c in parts.components} <= set(zf.namelist())
    params = read_ssv(str(ssp), PARAMETERS)
    assert {p.name for p in params.parameters} >= {"driver.seed", "driver.noise"}
    r = simulate_ssp(str(ssp), stop_time=run.duration, step_size=run.step, parameter_set=params)
    n = len(r)
    ref = _jacobi(_run(name, duration), n)
    for s in parts.signals:
        y = np.array([row[s] for row in ref])
        scale = max(np.abs(y).max(), 1.0)
        np.testing.assert_allclose(r[s], y, rtol=0, atol=1e-10 * scale, err_msg=s)
    # the stated difference from the master's run: row k is t_(k+1) (the open-loop forcing shifted
    # by one row exactly), and the loop itself differs (zero start connectors, one-step delays)
    a = run.master().run(run.duration).raise_error()
    forcing = [s for s in parts.signals if s.startswith("task.") and np.abs(a[s]).max() > 0]
    for s in forcing:
        np.testing.assert_allclose(r[s][:-1], a[s][1:n], rtol=0, atol=1e-15, err_msg=s)
    control = "driver." + run.task.control.name
    assert np.abs(r[control][:-1] - a[control][1:n]).max() > 1e-6 * np.abs(a[control]).max()


def test_no_binary_links_or_loads_libpython(tmp_path):
    fmu = tmp_path / "loop.fmu"
    assert main(["export", "iso3888_linear", "--system", str(fmu)]) == 0
    unzip = tmp_path / "unzip"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzip)
    libs = [p for p in unzip.rglob("*.so")]
    assert len(libs) >= 4                                              # container + task, vehicle, driver
    for lib in libs:
        dyn = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True, check=True).stdout
        needed = re.findall(r"Shared library: \[(.*?)\]", dyn)
        assert needed and not any("python" in n for n in needed), (lib, needed)
        assert b"libpython" not in lib.read_bytes(), lib


def test_the_cli_writes_the_container_and_the_ssp(tmp_path, capsys):
    assert main(["export", "pitch_tracking", "--system", str(tmp_path / "p.fmu"),
                 "--ssp", str(tmp_path / "p.ssp")]) == 0
    out = capsys.readouterr().out
    assert "the whole loop (task, vehicle, driver) as one FMI 2.0 co-simulation container" in out
    assert "SSP 1.0 package" in out and (tmp_path / "p.fmu").exists() and (tmp_path / "p.ssp").exists()


class Wiper:
    """A Python component with no C implementation (the speed keeper has one since
    tests/test_export_speed.py); only its name is read before the refusal."""

    name = "wiper"


def test_a_component_with_no_c_implementation_is_refused_in_one_line(tmp_path):
    run = _run("pitch_tracking", 1.0)
    with pytest.raises(ExportError, match=r"component 'wiper' \(Wiper\) has no C implementation") as err:
        system_parts(replace(run, components=[*run.components, Wiper()]), tmp_path)
    assert "\n" not in str(err.value)


def test_the_link_order_is_what_makes_the_container_the_masters_step(tmp_path):
    """The same lane-change loop with its links listed the other way round (the driver fed before the
    vehicle gets this step's steering: a_y one step late) no longer reproduces the run."""
    run = _run("iso3888_linear", 12.0)
    parts = system_parts(run, tmp_path / "parts")
    assert parts.links[0].target == ("vehicle", "delta_sw")        # the feedthrough vehicle's input first
    rev = replace(parts, links=tuple(reversed(parts.links)))
    r = _simulate_container(write_container(rev, tmp_path / "rev.fmu"), run)
    a = run.master().run(run.duration).raise_error()
    n = len(a.time)
    assert np.abs(r["driver.delta_sw"][:n] - a["driver.delta_sw"]).max() > 1e-3


def test_the_container_holds_what_its_start_up_needs_and_no_more(tmp_path):
    """Issue 14's start-up (fmu_driver/export/container.py, "Start-up"): the container binary only for
    the platforms of the components' binaries, no component sources, libraries stored, a compact
    container.json -- and the components themselves still have their binaries and descriptions."""
    import json

    run = _run("pitch_tracking", 1.0)
    parts = system_parts(run, tmp_path / "parts")
    fmu = write_container(parts, tmp_path / "loop.fmu")
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
        cfg_text = zf.read("resources/container.json").decode()
        libs = [i for i in zf.infolist() if i.filename.endswith((".so", ".dll", ".dylib"))]
    assert [n for n in names if n.startswith("binaries/") and not n.endswith("/")] == [
        "binaries/linux64/container_fmu.so"]
    assert not [n for n in names if "/sources/" in n] and "Container.zip" not in names
    assert libs and all(i.compress_type == zipfile.ZIP_STORED for i in libs)
    cfg = json.loads(cfg_text)
    assert cfg_text == json.dumps(cfg, separators=(",", ":"))
    for c in cfg["components"]:
        assert f"resources/{c['path']}/binaries/linux64/{c['modelIdentifier']}.so" in names
        assert f"resources/{c['path']}/modelDescription.xml" in names


def test_a_component_with_no_binary_for_the_containers_platforms_is_refused_in_one_line(tmp_path):
    run = _run("pitch_tracking", 1.0)
    parts = system_parts(run, tmp_path / "parts")
    task = parts.components[0]
    win = tmp_path / "task_win64.fmu"                                  # the same FMU, binary under win64
    with zipfile.ZipFile(task.fmu) as src, zipfile.ZipFile(win, "w") as dst:
        for item in src.infolist():
            dst.writestr(item.filename.replace("binaries/linux64/", "binaries/win64/"), src.read(item))
    comps = (replace(task, fmu=win), *parts.components[1:])
    with pytest.raises(ExportError, match=r"no platform has a binary of every component \(task: win64; "
                                          r"vehicle: linux64; driver: linux64\)") as err:
        write_container(replace(parts, components=comps), tmp_path / "loop.fmu")
    assert "\n" not in str(err.value)
