"""Measured-data loading/validation and the Eq. (8) VAF."""

import numpy as np
import pytest
import scipy.io

from conftest import needs_data
from fmu_driver.datasets import data_dir
from fmu_driver.errors import DataError
from fmu_driver.identify.data import load_ae2224i, load_tracking
from fmu_driver.identify.vaf import excited_bins, vaf, vaf_excited

AE = data_dir() / "ae2224i"


# ---- VAF: hand-computed cases ------------------------------------------------------------
def test_vaf_hand_computed():
    m = np.array([1.0, -2.0, 2.0])  # sum m^2 = 9
    p = np.array([1.0, -1.0, 2.0])  # sum (m-p)^2 = 1
    assert vaf(m, p) == pytest.approx((1 - 1 / 9) * 100, abs=1e-12)
    assert vaf(m, m) == 100.0
    assert vaf(m, np.zeros(3)) == pytest.approx(0.0)
    assert vaf(m, -m) == pytest.approx(-300.0)  # (1 - 36/9) * 100


def test_vaf_excited_removes_remnant():
    n = 1024
    k = np.arange(n)
    bins = np.array([5, 11, 23])
    sig = sum(np.sin(2 * np.pi * b * k / n + b) for b in bins)
    remnant = 0.3 * np.sin(2 * np.pi * 40 * k / n)
    # remnant off the excited bins: frequency VAF is exact, time VAF is Eq. (8) by hand
    assert vaf_excited(sig + remnant, sig, bins) == pytest.approx(100.0, abs=1e-9)
    expected = (1 - np.sum(remnant**2) / np.sum((sig + remnant) ** 2)) * 100
    assert vaf(sig + remnant, sig) == pytest.approx(expected, rel=1e-12)
    # half the amplitude at the excited bins: error power 1/4 of signal power -> 75 %
    assert vaf_excited(sig, 0.5 * sig, bins) == pytest.approx(75.0, abs=1e-9)
    assert list(excited_bins(sig)) == [5, 11, 23]


def test_vaf_shape_and_zero_errors():
    with pytest.raises(DataError, match="shape"):
        vaf(np.ones(3), np.ones(4))
    with pytest.raises(DataError, match="zero"):
        vaf(np.zeros(3), np.ones(3))


# ---- ae2224i files -------------------------------------------------------------------------
@needs_data("ae2224i")
def test_load_ae2224i_converts_and_averages():
    d = load_ae2224i(AE / "subj1_C2.mat")
    raw = scipy.io.loadmat(AE / "subj1_C2.mat")
    assert d.n_runs == 5 and d.u.shape == (8192, 5) and d.dt == pytest.approx(0.01)
    np.testing.assert_allclose(d.u[:, 2], np.deg2rad(raw["u"][:, 2]))
    np.testing.assert_allclose(d.f_t, np.deg2rad(raw["ft"].ravel()))
    np.testing.assert_allclose(d.e, d.f_t[:, None] - d.x, atol=1e-6)  # README: e = ft - x
    a = d.average()
    assert a.n_runs == 1
    np.testing.assert_allclose(a.u[:, 0], np.deg2rad(raw["u"]).mean(axis=1))
    np.testing.assert_array_equal(d.run(4).u[:, 0], d.u[:, 4])
    with pytest.raises(DataError, match="run 5"):
        d.run(5)
    assert list(excited_bins(d.f_t)) == [6, 13, 27, 41, 53, 73, 103, 139, 194, 229]


# ---- bad data: one line naming file and variable --------------------------------------------
def _mat(tmp_path, **over):
    n = 200
    v = {"t": np.arange(n) * 0.01, "ft": np.sin(np.arange(n) / 9), "fd": np.cos(np.arange(n) / 7),
         "u": np.ones((n, 2)), "x": np.ones((n, 2))}
    v.update(over)
    v = {k: a for k, a in v.items() if a is not None}
    p = tmp_path / "d.mat"
    scipy.io.savemat(p, v)
    return p


MAP = {"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x"}


@pytest.mark.parametrize(
    "over, kwargs, pattern",
    [
        ({"u": None}, {}, r"d\.mat: variable 'u' \(for 'u'\) not found"),
        ({"x": np.ones((150, 2))}, {}, r"d\.mat: variable 'x' has 150 samples, 't' has 200"),
        ({"ft": np.r_[np.zeros(10), np.nan, np.zeros(189)]}, {}, r"d\.mat: variable 'ft' has NaN/inf values \(first at sample 10\)"),
        ({}, {"dt": 0.02}, r"d\.mat: variable 't' has sample time 0\.01 s, expected 0\.02 s"),
        ({"t": np.r_[np.arange(100) * 0.01, 1.5 + np.arange(100) * 0.01]}, {}, r"d\.mat: variable 't' is not uniformly"),
        ({}, {"min_duration": 81.92}, r"d\.mat: variable 't' covers 2\.000 s, shorter than the 81\.92 s window"),
        ({"x": np.ones((200, 3))}, {}, r"d\.mat: variables .* unequal numbers of runs"),
    ],
)
def test_bad_mat_data(tmp_path, over, kwargs, pattern):
    p = _mat(tmp_path, **over)
    with pytest.raises(DataError, match=pattern) as info:
        load_tracking(p, MAP, **kwargs)
    assert "\n" not in str(info.value)


def test_csv_runs_and_errors(tmp_path):
    n = 50
    t = np.arange(n) * 0.01
    rows = ["time,ft,fd,u1,u2,x1,x2"] + [f"{a},{np.sin(a)},{np.cos(a)},{a},{2*a},{3*a},{4*a}" for a in t]
    p = tmp_path / "d.csv"
    p.write_text("\n".join(rows) + "\n")
    m = {"t": "time", "f_t": "ft", "f_d": "fd", "u": ["u1", "u2"], "x": ["x1", "x2"]}
    d = load_tracking(p, m, units="deg")
    assert d.n_runs == 2
    np.testing.assert_allclose(d.u[:, 1], np.deg2rad(2 * t))
    with pytest.raises(DataError, match=r"d\.csv: variable 'xx' \(for 'x'\) not found"):
        load_tracking(p, {**m, "x": "xx"})
    with pytest.raises(DataError, match="shorter than the 81.92 s window"):
        load_tracking(p, m).window(81.92)
    p.write_text("\n".join(rows[:5] + ["0.05,1,1,nan,1,1,1"] + rows[6:]) + "\n")
    with pytest.raises(DataError, match=r"d\.csv: variable 'u1' has NaN"):
        load_tracking(p, m)


# ---- formats of other labs (issue 16) ---------------------------------------------------------
from tracking_cases import lab_record, mat_variables, write_csv, write_mat73  # noqa: E402

LAB = lab_record(runs=2, seed=4)


def test_csv_comments_separators_and_rounded_time(tmp_path):
    for sep in (",", ";", "\t", " "):
        p = tmp_path / "lab.csv"
        m = write_csv(p, LAB, sep=sep, comments=("# lab export", "#   units: deg", ""), digits=6, run_sep="_",
                      names={"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x"})
        d = load_tracking(p, m, units="deg")
        assert d.n_runs == 2 and d.dt == 1 / 60  # 6-digit time column: the 60 Hz rate, not its rounding
        np.testing.assert_allclose(d.u, LAB.u, rtol=1e-5, atol=1e-9)


def test_csv_columns_by_index_and_forgiving_names(tmp_path):
    p = tmp_path / "noheader.csv"
    m = write_csv(p, LAB, header=False)
    assert m["t"] == "0" and m["u"] == ["3", "5"]
    d = load_tracking(p, m, units="deg")
    np.testing.assert_allclose(d.x, LAB.x, rtol=1e-7, atol=1e-12)
    p = tmp_path / "named.csv"
    write_csv(p, LAB, names={"t": "Time [s]", "f_t": "Target (deg)", "f_d": "Dist", "u": "Stick", "x": "State.X"})
    d = load_tracking(p, {"t": "time", "f_t": "target", "f_d": "dist", "u": ["stick 1", 5], "x": ["state_x_1", "statex2"]},
                      units="deg")  # "Target (deg)": read as rad it is refused (tests/test_hostile_data.py)
    np.testing.assert_allclose(d.u[:, 1], LAB.u[:, 1], rtol=1e-7, atol=1e-12)  # column 5 is "Stick 2"
    with pytest.raises(DataError, match=r"named\.csv: column index 9 \(for 'u'\) out of range; the file has columns 0\.\.6"):
        load_tracking(p, {"t": "time", "f_t": "target", "f_d": "dist", "u": 9, "x": "state x 1"}, units="deg")
    with pytest.raises(DataError, match=r"named\.csv: variable 'stik 1' \(for 'u'\) not found \(did you mean 'Stick 1'\?\)"):
        load_tracking(p, {"t": "time", "f_t": "target", "f_d": "dist", "u": "stik 1", "x": "state x 1"}, units="deg")
    p.write_text("t,f_t,f_d,u,x 1,x_1\n" + "".join(f"{i / 100},{i},{-i},{i},1,2\n" for i in range(4)))
    with pytest.raises(DataError, match=r"'x1' \(for 'x'\) matches several variables \['x 1', 'x_1'\]"):
        load_tracking(p, {"x": "x1"})


@pytest.mark.parametrize("content, pattern", [
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", r"bin\.csv: a binary file \(NUL byte at offset 8\); expected a text CSV"),
    (b"t,u\n0,\xff\xfe\n", r"bin\.csv: not UTF-8 text \(byte 0xff at offset 6\)"),
    (b"# only a comment\n\n", r"bin\.csv: no data rows"),
    (b"t,u,u\n0,1,2\n", r"bin\.csv: column name\(s\) \['u'\] appear more than once"),
])
def test_csv_not_text_refused_in_one_line(tmp_path, content, pattern):
    p = tmp_path / "bin.csv"
    p.write_bytes(content)
    with pytest.raises(DataError, match=pattern) as info:
        load_tracking(p)
    assert "\n" not in str(info.value)


def test_mat_v5_text_struct_and_complex(tmp_path):
    v = mat_variables(LAB)
    scipy.io.savemat(tmp_path / "s.mat", {**v, "u": "not a signal"})
    with pytest.raises(DataError, match=r"s\.mat: variable 'u' holds text, expected numbers"):
        load_tracking(tmp_path / "s.mat", MAP)
    scipy.io.savemat(tmp_path / "c.mat", {**v, "u": v["u"] * 1j})
    with pytest.raises(DataError, match=r"c\.mat: variable 'u' holds complex numbers"):
        load_tracking(tmp_path / "c.mat", MAP)
    # several conditions per file, as structs (data_C1.u, ...)
    scipy.io.savemat(tmp_path / "subj1.mat", {"t": v["t"], "data_C1": {k: v[k] for k in ("ft", "fd", "u", "x", "e")}})
    d = load_tracking(tmp_path / "subj1.mat", {"t": "t", **{k: f"data_C1.{n}" for k, n in
                                                             [("f_t", "ft"), ("f_d", "fd"), ("u", "u"), ("x", "x"), ("e", "e")]}},
                      units="deg")
    np.testing.assert_allclose(d.u, LAB.u, rtol=1e-12)


def test_mat_v73_hdf5_in_matlab_layout(tmp_path):
    pytest.importorskip("h5py", reason="needs h5py (pip install 'fmu-driver[mat73]') for MATLAB v7.3 files")
    v = mat_variables(LAB)
    p = tmp_path / "v73.mat"
    write_mat73(p, v, text={"subject": "pilot 3"})
    d = load_tracking(p, MAP | {"e": "e"}, units="deg")
    scipy.io.savemat(tmp_path / "v5.mat", v)
    d5 = load_tracking(tmp_path / "v5.mat", MAP | {"e": "e"}, units="deg")
    assert d.u.shape == (LAB.t.size, 2)
    for k in ("t", "f_t", "f_d", "u", "x", "e"):
        np.testing.assert_array_equal(getattr(d, k), getattr(d5, k))
    with pytest.raises(DataError, match=r"v73\.mat: variable 'subject' holds text, expected numbers"):
        load_tracking(p, MAP | {"u": "subject"})


def test_mat_v73_without_h5py_names_the_extra(tmp_path, monkeypatch):
    p = tmp_path / "v73.mat"
    p.write_bytes(b"MATLAB 7.3 MAT-file".ljust(512, b" ") + b"\x89HDF\r\n\x1a\n" + b"\x00" * 64)
    monkeypatch.setitem(__import__("sys").modules, "h5py", None)  # import h5py -> ImportError
    with pytest.raises(DataError, match=r"v73\.mat: a MATLAB v7\.3 \(HDF5\) file; reading it needs h5py: pip install 'fmu-driver\[mat73\]'"):
        load_tracking(p)


def test_constant_signals_refused(tmp_path):
    v = mat_variables(LAB)
    scipy.io.savemat(tmp_path / "k.mat", {**v, "x": np.ones_like(v["x"])})
    with pytest.raises(DataError, match=r"k\.mat: variable 'x' is constant \(run 1\)"):
        load_tracking(tmp_path / "k.mat", MAP)
