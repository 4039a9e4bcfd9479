"""Measured data as other labs write it: European CSVs, Windows encodings, units in the header,
MATLAB cell and struct arrays (v5 and v7.3), and time columns that go back.

Each readable file is compared with the same record read from a plain CSV (or the record itself);
each refused one is one line naming the file and the column or sample.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from fmu_driver.errors import DataError
from fmu_driver.identify.data import declared_unit, load_tracking
from tracking_cases import lab_record, mat_variables, write_csv

LAB = lab_record(n_periods=2, runs=2)
NAMES = {"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x"}
MAPPING = {"t": "t", "f_t": "ft", "f_d": "fd", "u": ["u1", "u2"], "x": ["x1", "x2"]}


def _plain(tmp_path):
    """The record as a plain comma-separated file (degrees, '.' decimals) and its lines."""
    p = tmp_path / "plain.csv"
    write_csv(p, LAB, names=NAMES, run_sep="", comments=())
    return p, p.read_text().splitlines()


def _same(a, b):
    for key in ("t", "f_t", "f_d", "u", "x"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


@pytest.mark.parametrize("sep", [";", "\t"])
def test_decimal_commas_with_semicolons_or_tabs_read_as_the_plain_file(tmp_path, sep):
    plain, lines = _plain(tmp_path)
    p = tmp_path / "eu.csv"
    p.write_text("# Versuch 3\n% MATLAB-style comment\n// and a C-style one\n" + "\n".join(ln.replace(",", sep).replace(".", ",") for ln in lines) + "\n")
    assert "," in p.read_text().splitlines()[5]  # decimal commas were written
    _same(load_tracking(p, MAPPING, units="deg"), load_tracking(plain, MAPPING, units="deg"))


def test_decimal_commas_between_commas_name_the_likely_cause(tmp_path):
    _, lines = _plain(tmp_path)
    p = tmp_path / "bad.csv"
    p.write_text("\n".join([lines[0]] + [ln.replace(".", ",") for ln in lines[1:]]) + "\n")
    with pytest.raises(DataError, match=r"bad\.csv: line 3 has \d+ fields, the header has 7 \(decimal commas in a "
                                        r"comma-separated file\?") as info:
        load_tracking(p, MAPPING, units="deg")
    assert "\n" not in str(info.value)


def test_utf16_cp1252_and_bom_files_read_as_the_plain_file(tmp_path):
    plain, lines = _plain(tmp_path)
    ref = load_tracking(plain, MAPPING, units="deg")
    text = "# Übung, Proband 3, 20 °C\r\n" + "\r\n".join(lines) + "\r\n"
    for name, data in (("utf16.csv", text.encode("utf-16")), ("cp1252.csv", text.encode("cp1252")),
                       ("bom.csv", ("\ufeff" + text).encode("utf-8"))):
        (tmp_path / name).write_bytes(data)
        _same(load_tracking(tmp_path / name, MAPPING, units="deg"), ref)
    # a cp1252 header: the names are read as written
    p = tmp_path / "names.csv"
    p.write_bytes(("Zeit [s],Soll [°],Störung [°],Knüppel 1 [°],Lage 1 [°],Knüppel 2 [°],Lage 2 [°]\n"
                   + "\n".join(lines[1:]) + "\n").encode("cp1252"))
    d = load_tracking(p, {"t": "Zeit", "f_t": "Soll", "f_d": "Störung", "u": ["Knüppel 1", "Knüppel 2"],
                          "x": ["Lage 1", "Lage 2"]}, units="deg")
    _same(d, ref)


def test_a_non_utf8_byte_in_a_data_row_is_refused_with_its_line(tmp_path):
    p = tmp_path / "junk.csv"
    p.write_bytes(b"t,u\n0,1\n0.1,\xb12\n")
    with pytest.raises(DataError, match=r"junk\.csv: not UTF-8 text \(byte 0xb1 at offset 12\) in line 3"):
        load_tracking(p)


def test_units_in_the_header_must_agree_with_units(tmp_path):
    names = {"t": "time (ms)", "f_t": "target [deg]", "f_d": "disturbance [deg]", "u": "stick [deg]", "x": "pitch [deg]"}
    p = tmp_path / "units.csv"
    mapping = write_csv(p, LAB, names=names)
    text = p.read_text().splitlines()
    ms = [",".join([repr(float(ln.split(",")[0]) * 1000.0)] + ln.split(",")[1:]) for ln in text[2:]]
    p.write_text("\n".join(text[:2] + ms) + "\n")
    with pytest.raises(DataError, match=r"units\.csv: column 'target \[deg\]' \(for 'f_t'\) is in deg by its "
                                        r"header, the data are read as rad: give --units deg"):
        load_tracking(p, mapping)
    d = load_tracking(p, mapping, units="deg")
    assert d.dt == pytest.approx(1 / 60, rel=1e-9)  # the [ms] column read in milliseconds
    np.testing.assert_allclose(d.u, LAB.u, rtol=1e-7, atol=1e-12)
    assert [declared_unit(n) for n in ("u [rad]", "x (Degrees)", "t [s]", "y [m]", "u", "F [N]")] == \
        ["rad", "deg", "s", None, None, None]
    p.write_text(p.read_text().replace("time (ms)", "time (min)", 1))
    with pytest.raises(DataError, match=r"column 'time \(min\)' \(for 't'\) is in min by its header; expected seconds"):
        load_tracking(p, mapping, units="deg")


@pytest.mark.parametrize("swap, words", [
    (lambda b: b[:200] + [b[201], b[200]] + b[202:], "goes back or repeats at sample 201 (3.35 -> 3.3333333 s"),
    (lambda b: b[:300] + [b[299]] + b[301:], "goes back or repeats at sample 300"),
    (lambda b: b[:400] + b[405:], "jumps (a gap or an uneven step) at sample 400"),
])
def test_time_that_goes_back_or_jumps_names_the_sample(tmp_path, swap, words):
    _, lines = _plain(tmp_path)
    p = tmp_path / "t.csv"
    p.write_text("\n".join([lines[0]] + swap(lines[1:])) + "\n")
    with pytest.raises(DataError) as info:
        load_tracking(p, MAPPING, units="deg")
    assert "t.csv: variable 't' is not uniformly increasing: it " + words in str(info.value)


def _cell(arrays):
    c = np.empty((1, len(arrays)), dtype=object)
    for i, a in enumerate(arrays):
        c[0, i] = a
    return c


def test_matlab_cell_and_struct_arrays_hold_runs(tmp_path):
    v = mat_variables(LAB)
    runs = {k: [v[k][:, i] for i in range(LAB.n_runs)] for k in ("u", "x")}
    scipy.io.savemat(tmp_path / "cell.mat", {"t": v["t"], "ft": v["ft"], "fd": v["fd"],
                                              "u": _cell([r[:, None] for r in runs["u"]]), "x": _cell(runs["x"])})
    sa = np.zeros((1, LAB.n_runs), dtype=[("u", object), ("x", object), ("note", object)])
    for i in range(LAB.n_runs):
        sa[0, i]["u"], sa[0, i]["x"], sa[0, i]["note"] = runs["u"][i], runs["x"][i], f"run {i}"
    scipy.io.savemat(tmp_path / "structs.mat", {"t": v["t"], "ft": v["ft"], "fd": v["fd"], "run": sa})
    for name, mapping in (("cell.mat", {**NAMES}), ("structs.mat", {**NAMES, "u": "run.u", "x": "run.x"})):
        d = load_tracking(tmp_path / name, mapping, units="deg")
        np.testing.assert_allclose(d.u, LAB.u, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(d.x, LAB.x, rtol=1e-12, atol=1e-15)
    one = load_tracking(tmp_path / "cell.mat", {**NAMES, "u": "u{2}", "x": "x{2}"}, units="deg")
    np.testing.assert_allclose(one.u[:, 0], LAB.u[:, 1], rtol=1e-12)
    one = load_tracking(tmp_path / "structs.mat", {**NAMES, "u": "run(1).u", "x": "run(1).x"}, units="deg")
    np.testing.assert_allclose(one.x[:, 0], LAB.x[:, 0], rtol=1e-12)
    with pytest.raises(DataError, match=r"structs\.mat: variable 'run\.note' holds a cell or struct array whose "
                                        r"element 1 is not a numeric vector, expected numbers"):
        load_tracking(tmp_path / "structs.mat", {**NAMES, "u": "run.note", "x": "run.x"}, units="deg")
    scipy.io.savemat(tmp_path / "uneven.mat", {"t": v["t"], "ft": v["ft"], "fd": v["fd"], "x": v["x"],
                                                "u": _cell([runs["u"][0], runs["u"][1][:-5]])})
    n = LAB.t.size
    with pytest.raises(DataError, match=rf"uneven\.mat: variable 'u' holds a cell or struct array of vectors of "
                                        rf"unequal lengths \[{n - 5}, {n}\], expected numbers"):
        load_tracking(tmp_path / "uneven.mat", NAMES, units="deg")


def test_matlab_v73_cell_array_holds_runs(tmp_path):
    h5py = pytest.importorskip("h5py")
    v = mat_variables(LAB)
    p = tmp_path / "v73.mat"
    with h5py.File(p, "w", userblock_size=512) as fh:  # as MATLAB writes a 1 x R cell: references into #refs#
        refs = fh.create_group("#refs#")
        for k, a in (("t", v["t"]), ("ft", v["ft"]), ("fd", v["fd"]), ("x", v["x"]), ("x2", v["x"][:, 1:])):
            fh.create_dataset(k, data=a.T).attrs["MATLAB_class"] = np.bytes_("double")
        rr = []
        for i in range(LAB.n_runs):
            d = refs.create_dataset(f"r{i}", data=v["u"][:, i:i + 1].T)
            d.attrs["MATLAB_class"] = np.bytes_("double")
            rr.append(d.ref)
        c = fh.create_dataset("u", data=np.array([rr], dtype=h5py.ref_dtype).T)
        c.attrs["MATLAB_class"] = np.bytes_("cell")
    with open(p, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file".ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM")
    d = load_tracking(p, NAMES, units="deg")
    np.testing.assert_allclose(d.u, LAB.u, rtol=1e-12, atol=1e-15)
    d = load_tracking(p, {**NAMES, "u": "u{2}", "x": "x2"}, units="rad")  # no unit declared in a .mat
    np.testing.assert_allclose(d.u[:, 0], v["u"][:, 1], rtol=1e-12)


def test_cli_units_disagreeing_with_the_header_is_one_line(tmp_path, capsys, monkeypatch):
    from fmu_driver.cli import main

    names = {"t": "time [s]", "f_t": "target [deg]", "f_d": "disturbance [deg]", "u": "stick [deg]", "x": "pitch [deg]"}
    m = write_csv(tmp_path / "lab.csv", LAB, names=names)
    mapping = ",".join(f"{k}={'+'.join(v) if isinstance(v, list) else v}" for k, v in m.items())
    monkeypatch.chdir(tmp_path)
    assert main(["identify", "data", "lab.csv", "--mapping", mapping, "--out", "r.json"]) == 1
    err = capsys.readouterr().err
    assert err == ("fmu-driver identify: error: lab.csv: column 'target [deg]' (for 'f_t') is in deg by its header, "
                   "the data are read as rad: give --units deg\n")
    assert not (tmp_path / "r.json").exists()


def test_a_waypoint_file_with_semicolons_decimal_commas_units_and_bom_reads_as_the_plain_one(tmp_path):
    from fmu_driver.forcing.paths import WaypointPath

    (tmp_path / "eu.csv").write_bytes("\ufeff# Strecke Übung\r\nx [m];y (m);Kommentar\r\n0;0;a\r\n10,5;1,25;b\r\n20;2;c\r\n"
                                      .encode("utf-8"))
    (tmp_path / "plain.csv").write_text("x,y\n0,0\n10.5,1.25\n20,2\n")
    x = np.linspace(0, 20, 41)
    np.testing.assert_array_equal(WaypointPath.from_csv(tmp_path / "eu.csv").y(x),
                                  WaypointPath.from_csv(tmp_path / "plain.csv").y(x))
    (tmp_path / "bad.csv").write_text("x;y\n0;0\n10.5;1,25,3\n")
    with pytest.raises(DataError, match=r"bad\.csv: line 3, column 'y': expected a number in m, got '1,25,3'"):
        WaypointPath.from_csv(tmp_path / "bad.csv")
