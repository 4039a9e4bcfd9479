"""Building, caching, validation and the CLI of the bundled FMUs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

import vehicle_fmus
from fmu_driver import cli
from fmu_driver.errors import BuildError
from vehicle_fmus import _build

MODELS = ["aircraft_pitch", "single_track_linear", "single_track_nonlinear"]
VERSIONS = ["2.0", "3.0"]


def test_available_lists_the_three_models():
    assert vehicle_fmus.available() == MODELS
    assert vehicle_fmus.available(include_test=True) == sorted(MODELS + ["passthrough"])


@pytest.mark.parametrize("name", MODELS + ["passthrough"])
@pytest.mark.parametrize("version", VERSIONS)
def test_validate_fmu_is_clean(built_fmus, name, version):
    path = built_fmus(name, version)
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    platform = "linux64" if version == "2.0" else "x86_64-linux"
    assert f"binaries/{platform}/{name}.so" in names
    assert "sources/model.c" in names  # a source FMU as well


@pytest.mark.parametrize("version", VERSIONS)
def test_both_interfaces_and_state_capabilities_declared(built_fmus, version):
    from fmpy import read_model_description

    md = read_model_description(str(built_fmus("single_track_nonlinear", version)))
    assert md.coSimulation is not None and md.modelExchange is not None
    for iface in (md.coSimulation, md.modelExchange):
        assert iface.canGetAndSetFMUstate and iface.canSerializeFMUstate


def test_cache_is_outside_the_source_tree_and_reused(built_fmus):
    path = built_fmus("aircraft_pitch")
    repo = Path(vehicle_fmus.__file__).resolve().parents[1]
    assert repo not in path.resolve().parents
    mtime = path.stat().st_mtime_ns
    assert vehicle_fmus.build("aircraft_pitch") == path
    assert path.stat().st_mtime_ns == mtime


def test_hash_changes_with_any_source(monkeypatch, tmp_path):
    base = _build.source_hash("passthrough", "2.0")
    assert base != _build.source_hash("passthrough", "3.0")
    assert base != _build.source_hash("aircraft_pitch", "2.0")
    extra = tmp_path / "extra.c"
    extra.write_text("/* a */")
    files = _build._source_files
    monkeypatch.setattr(_build, "_source_files", lambda n, f: files(n, f) + [extra])
    h1 = _build.source_hash("passthrough", "2.0")
    extra.write_text("/* b */")
    assert len({base, h1, _build.source_hash("passthrough", "2.0")}) == 3


def test_missing_toolchain_is_one_clear_line(monkeypatch, tmp_path):
    monkeypatch.setenv("FMU_DRIVER_CACHE", str(tmp_path))
    monkeypatch.setattr(shutil, "which", lambda tool: None)
    with pytest.raises(BuildError) as err:
        vehicle_fmus.build("passthrough")
    msg = str(err.value)
    assert "\n" not in msg and "cmake" in msg and "C compiler" in msg and "install" in msg


def test_unknown_name_and_version():
    with pytest.raises(BuildError, match="unknown bundled FMU 'nope'"):
        vehicle_fmus.build("nope")
    with pytest.raises(BuildError, match="expected '2.0' or '3.0'"):
        vehicle_fmus.build("aircraft_pitch", "1.0")


def test_two_processes_building_at_once(tmp_path):
    """Concurrent builds into one empty cache: both succeed and publish the same file."""
    env = {**os.environ, "FMU_DRIVER_CACHE": str(tmp_path)}
    code = "import vehicle_fmus; print(vehicle_fmus.build('passthrough'))"
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=120)[0].strip() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert outs[0] == outs[1] and validate_fmu(outs[0]) == []
    assert [p.name for p in tmp_path.iterdir()] == [Path(outs[0]).name]  # no temp leftovers


def test_cli_list_and_build(built_fmus, capsys):
    assert cli.main(["fmus", "list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in MODELS)
    path = built_fmus("single_track_nonlinear", "3.0")
    assert cli.main(["fmus", "build", "single_track_nonlinear", "--fmi-version", "3"]) == 0
    assert capsys.readouterr().out.strip() == f"single_track_nonlinear\t{path}"
    assert cli.main(["fmus", "build", "nope"]) == 1
    assert "unknown bundled FMU 'nope'" in capsys.readouterr().err
