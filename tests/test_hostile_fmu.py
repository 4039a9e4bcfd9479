"""A vehicle FMU as a Modelica or commercial tool might export it, and broken model descriptions.

``odd``: the roadster (``tests/fmus/roadster``) with the names such exports have (``car.body.r[1]``,
``car.body.yaw angle``, ``car.body.'ψ dot'``, ``car.a_y (CG)``, ``steering.δ``), an alias output, a
display unit, a non-ASCII description, an input without a start value and no
``<InitialUnknowns>`` (the last two break fmpy's validation, so the built archive gets the
description afterwards). It must run the lane change as the roadster does (same path error to
the recorded digits), and its names must reach the results table unchanged.

The broken descriptions need no binary: ``inspect`` refuses each in one line naming the problem.
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_build import FMUS, build_fmu
from fmu_driver import cli

ROADSTER = FMUS / "roadster"
RENAME = {"pos_x": "car.body.r[1]", "pos_y": "car.body.r[2]", "yaw_angle": "car.body.yaw angle",
          "yaw_rate": "car.body.'ψ dot'", "lat_acc": "car.a_y (CG)", "speed": "car.v",
          "steer_angle": "steering.δ", "acc_demand": "powertrain.a_demand", "v_start": "init.v[0]"}


def _odd_description() -> tuple[str, str]:
    """(the hostile description, a valid one fmpy builds from)."""
    xml = (ROADSTER / "modelDescription.xml").read_text()
    for a, b in RENAME.items():
        xml, n = re.subn(f'name="{re.escape(a)}"', f'name="{b}"', xml)
        assert n == 1, a
    xml = xml.replace('description="heading, positive to the left"', 'description="Gierwinkel ψ – positiv nach links"')
    xml = xml.replace('<Unit name="rad"><BaseUnit rad="1"/></Unit>',
                      '<Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>')
    xml = xml.replace('<Real unit="rad"/></ScalarVariable>', '<Real unit="rad" displayUnit="deg"/></ScalarVariable>', 1)
    xml = xml.replace("  </ModelVariables>", '    <ScalarVariable name="car.x_alias" valueReference="11" '
                      'causality="output" variability="continuous" initial="calculated" description="alias of r[1]">'
                      '\n      <Real unit="m"/></ScalarVariable>\n  </ModelVariables>')
    xml = xml.replace('<Unknown index="17" dependencies=""/>', '<Unknown index="17" dependencies=""/><Unknown index="19" dependencies=""/>')
    xml = re.sub(r"<InitialUnknowns>.*?</InitialUnknowns>", "", xml, flags=re.S)
    valid = xml
    xml = xml.replace('<Real unit="m/s2" start="0"/></ScalarVariable>', '<Real unit="m/s2"/></ScalarVariable>', 1)
    assert xml != valid
    return xml, valid


def _with_description(built: Path, target: Path, xml: str) -> Path:
    with zipfile.ZipFile(built) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item, xml.encode() if item.filename == "modelDescription.xml" else zin.read(item.filename))
    return target


def _scenario(text: str) -> str:
    for a, b in RENAME.items():
        text = text.replace(f'"vehicle.{a}"', f'"vehicle.{b}"').replace(f'"{a}"', f'"{b}"')
    text = text.replace("v_start = ", '"init.v[0]" = ')
    return text.replace("duration = 12.0", "duration = 4.0")


def test_an_odd_named_export_runs_as_the_roadster(tmp_path, monkeypatch, capsys):
    import pyarrow.parquet as pq

    xml, valid = _odd_description()
    built = build_fmu(ROADSTER, {"modelDescription.xml": valid}, name="odd")
    _with_description(built, tmp_path / "roadster.fmu", xml)
    shutil.copy(build_fmu(ROADSTER), tmp_path / "plain.fmu")
    toml = (ROADSTER / "lane_change.toml").read_text()
    (tmp_path / "odd.toml").write_text(_scenario(toml))
    (tmp_path / "plain.toml").write_text(toml.replace('fmu = "roadster.fmu"', 'fmu = "plain.fmu"')
                                         .replace("duration = 12.0", "duration = 4.0"))
    assert '"vehicle.car.body.\'ψ dot\'"' in (tmp_path / "odd.toml").read_text()
    monkeypatch.chdir(tmp_path)
    assert cli.main(["inspect", "roadster.fmu"]) == 0
    listing = capsys.readouterr().out
    assert "car.body.yaw angle" in listing and "Gierwinkel ψ" in listing and "car.x_alias" in listing
    for name in ("odd", "plain"):
        assert cli.main(["run", f"{name}.toml", "--out", name, "--no-rerun", "--in-process"]) == 0, capsys.readouterr().err
    capsys.readouterr()
    odd, plain = pq.read_table(tmp_path / "odd" / "results.parquet"), pq.read_table(tmp_path / "plain" / "results.parquet")
    compared = [a for a in RENAME if f"/vehicle/{a}" in plain.column_names]
    assert len(compared) >= 6, plain.column_names
    for a in compared:
        b = RENAME[a]
        np.testing.assert_array_equal(np.asarray(odd.column(f"/vehicle/{b}")), np.asarray(plain.column(f"/vehicle/{a}")))
    np.testing.assert_array_equal(np.asarray(odd.column("/vehicle/car.x_alias")), np.asarray(odd.column("/vehicle/car.body.r[1]")))
    assert "/vehicle/car.body.'ψ dot'" in odd.column_names


def _zip(folder: Path, name: str, xml: str) -> Path:
    p = folder / name
    with zipfile.ZipFile(p, "w") as z:
        z.writestr("modelDescription.xml", xml)
    return p


BROKEN = {
    "a name twice": (lambda x: x.replace('name="lat_acc"', 'name="speed"'),
                     "variable name 'speed' appears more than once"),
    "a dangling ModelStructure index": (lambda x: x.replace('<Unknown index="17" dependencies=""/>', '<Unknown index="99" dependencies=""/>'),
                                        "<ModelStructure><Unknown> index '99' names no variable (the description has 18 variables)"),
    "a dangling dependency": (lambda x: x.replace('<Unknown index="16" dependencies="10"/>', '<Unknown index="16" dependencies="10 42"/>'),
                              "<ModelStructure><Unknown> dependencies '42' names no variable"),
    "a Real start that is no number": (lambda x: x.replace('<Real unit="kg" start="1500"/>', '<Real unit="kg" start="1.5e3 kg"/>'),
                                       "variable 'mass' (Real) has start '1.5e3 kg': not a number"),
    "a unit factor 0": (lambda x: x.replace('<BaseUnit rad="1" factor="0.017453292519943295"/>', '<BaseUnit rad="1" factor="0"/>'),
                        "unit 'deg': <BaseUnit name='deg'> has factor 0.0, offset 0.0; expected a finite non-zero factor"),
    "a unit offset NaN": (lambda x: x.replace('<BaseUnit m="1" s="-1" factor="0.2777777777777778"/>',
                                              '<BaseUnit m="1" s="-1" factor="0.2777777777777778" offset="NaN"/>'),
                          "unit 'km/h': <BaseUnit name='km/h'> has factor 0.2777777777777778, offset nan"),
    "an Integer start that is no number": (lambda x: x.replace('<Integer start="1" min="1" max="2"/>', '<Integer start="one"/>'),
                                           "variable 'vehicle_id' (Integer) has start 'one': not a number"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_a_broken_description_is_one_line(tmp_path, monkeypatch, capsys, case):
    edit, words = BROKEN[case]
    xml = (ROADSTER / "modelDescription.xml").read_text()
    assert edit(xml) != xml
    _zip(tmp_path, "broken.fmu", edit(xml))
    _zip(tmp_path, "fine.fmu", xml)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["inspect", "fine.fmu"]) == 0
    capsys.readouterr()
    assert cli.main(["inspect", "broken.fmu"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "broken.fmu: invalid modelDescription.xml: " + words in err, err


def test_fmi3_structure_references_are_value_references(tmp_path):
    """FMI 3.0 names ModelStructure's variables by value reference: the bundled FMI 3 test FMUs
    pass, a reference to no variable is refused."""
    from fmu_driver.errors import FmuError
    from fmu_driver.fmi import open_description

    xml = (FMUS / "testcar3" / "modelDescription.xml").read_text()
    open_description(_zip(tmp_path, "ok.fmu", xml), require_binary=False)
    first = re.search(r'<Output valueReference="(\d+)"', xml)
    assert first, "testcar3 has an <Output valueReference=...>"
    bad = xml.replace(first.group(0), '<Output valueReference="4242"', 1)
    with pytest.raises(FmuError, match=r"<ModelStructure><Output> valueReference '4242' names no variable"):
        open_description(_zip(tmp_path, "bad.fmu", bad), require_binary=False)


def test_fmi3_array_variables_are_listed_but_never_exchanged(tmp_path):
    """An FMI 3.0 array (``<Dimension>``) read or written as a scalar would be its first element only:
    inspect shows its shape, connecting, setting or recording it is one line, the outputs leave it out."""
    from fmu_driver.errors import FmuError
    from fmu_driver.fmi import open_description

    xml = (FMUS / "testcar3" / "modelDescription.xml").read_text()
    xml = xml.replace('<Float64 name="time"', '<Float64 name="pos" valueReference="20" causality="output">'
                      '<Dimension start="2"/></Float64>\n    <Float64 name="time"', 1)
    d = open_description(_zip(tmp_path, "arr.fmu", xml), require_binary=False)
    assert {r["name"]: r["type"] for r in d.rows()}["pos"] == "Float64[2]"
    assert "pos" not in d.names("output") and "lat_pos" in d.names("output")
    with pytest.raises(FmuError, match=r"car: variable 'pos' is an FMI 3\.0 array \[2\]; only scalar variables can "
                                       r"be connected, set or recorded"):
        d.variable("pos", "car")
