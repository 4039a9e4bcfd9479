"""Files other than a run's: written whole or not at all, and refused early where they cannot be.

A full disk is simulated with ``RLIMIT_FSIZE`` (SIGXFSZ ignored: writes past the limit fail with
EFBIG, as ``tests/test_faults.py`` does for runs); a folder that cannot be written with a path
under a regular file (root ignores permission bits, so no chmod).
"""

from __future__ import annotations

import errno
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from fmu_driver.errors import OutputError
from fmu_driver.outputs import atomic_output, check_writable
from tracking_cases import lab_record, write_csv


def test_atomic_output_keeps_the_earlier_file_on_any_failure(tmp_path):
    p = tmp_path / "model.json"
    p.write_text("earlier")
    with pytest.raises(OutputError, match=r"model\.json: cannot write \(disk full \(no space left on device\)\)"):
        with atomic_output(p) as tmp:
            tmp.write_text("half")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    with pytest.raises(KeyboardInterrupt):
        with atomic_output(p) as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert p.read_text() == "earlier" and sorted(q.name for q in tmp_path.iterdir()) == ["model.json"]
    with atomic_output(p) as tmp:
        tmp.write_text("new")
    assert p.read_text() == "new" and sorted(q.name for q in tmp_path.iterdir()) == ["model.json"]


def test_check_writable_names_the_option(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match=r"--out .*file/r\.json: the folder .*file is not a folder"):
        check_writable(tmp_path / "file" / "r.json", "--out")
    with pytest.raises(OutputError, match=r"--out .*missing/r\.json: the folder .*missing does not exist"):
        check_writable(tmp_path / "missing" / "r.json", "--out")
    with pytest.raises(OutputError, match=r"--out .*: is a folder; expected a file name"):
        check_writable(tmp_path, "--out")
    check_writable(tmp_path / "new" / "deeper" / "d.fmu", "--system", create=True)  # the writer makes folders
    check_writable(tmp_path / "r.json", "--out")
    assert sorted(q.name for q in tmp_path.iterdir()) == ["file"]  # the probe is gone


def _limited(limit: int):
    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return pre


def _cli(cwd: Path, *argv: str, limit: int | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([sys.executable, "-m", "fmu_driver.cli", *argv], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env=env, preexec_fn=_limited(limit) if limit else None)


def test_scenarios_copy_on_a_full_disk_names_the_target_and_leaves_nothing(tmp_path):
    r = _cli(tmp_path, "scenarios", "copy", "pitch_tracking", "here", limit=200)
    assert r.returncode == 1, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0] == ("fmu-driver scenarios: error: here/pitch_tracking.toml: cannot write "
                                            "(file too large (file size limit reached: disk quota or ulimit -f))"), r.stderr
    assert list((tmp_path / "here").iterdir()) == []


def test_an_identify_report_on_a_full_disk_keeps_the_earlier_one(tmp_path):
    m = write_csv(tmp_path / "lab.csv", lab_record(n_periods=2, runs=1), names={"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x"})
    mapping = ",".join(f"{k}={'+'.join(v) if isinstance(v, list) else v}" for k, v in m.items())
    (tmp_path / "r.json").write_text("the earlier report\n")
    r = _cli(tmp_path, "identify", "data", "lab.csv", "--mapping", mapping, "--units", "deg", "--baseline-only",
             "--quiet", "--out", "r.json", limit=64)
    assert r.returncode == 1, r.stderr
    assert r.stderr == "fmu-driver identify: error: r.json: cannot write (file too large (file size limit reached: " \
                       "disk quota or ulimit -f))\n", r.stderr
    assert (tmp_path / "r.json").read_text() == "the earlier report\n"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["lab.csv", "r.json"]


@pytest.mark.parametrize("argv", [
    ["identify", "data", "lab.csv", "--mapping", "t=t", "--out", "file/r.json"],
    ["linearize", "aircraft_pitch", "--input", "u", "--outputs", "theta", "--out", "file/l.json"],
    ["export", "pitch_tracking", "--system", "file/loop.fmu"],
])
def test_an_output_under_a_file_is_refused_before_any_work(tmp_path, argv):
    (tmp_path / "file").write_text("x")
    (tmp_path / "lab.csv").write_text("t,u\n0,1\n")
    r = _cli(tmp_path, *argv)
    option = next(a for a in argv if a.startswith("--") and a not in ("--mapping", "--input", "--outputs"))
    assert r.returncode == 1 and r.stderr.count("\n") == 1, r.stderr
    assert f"error: {option} file/" in r.stderr and "is not a folder" in r.stderr, r.stderr


@pytest.mark.parametrize("phase, maxiter, wait", [("search", 30, 0.0), ("polish", 1, 0.3)])
def test_ctrl_c_in_a_parallel_fit_is_one_line(tmp_path, phase, maxiter, wait):
    """SIGINT to the whole process group (what Ctrl-C does) while ``identify --workers 2`` runs the
    differential evolution (forkserver pool) or the polish (fork pool): only ``interrupted``, no
    worker's KeyboardInterrupt traceback, no report, no process left.

    The polish starts as the one generation is reported and takes 1.2-1.6 s here (AMD EPYC,
    2 cores): the signal 0.3 s later lands well inside it (1.5 s later raced its end)."""
    import time

    m = write_csv(tmp_path / "lab.csv", lab_record(n_periods=2, runs=1), names={"t": "t", "f_t": "ft", "f_d": "fd", "u": "u", "x": "x"})
    mapping = ",".join(f"{k}={'+'.join(v) if isinstance(v, list) else v}" for k, v in m.items())

    def default_sigint():  # a shell's background job starts with SIGINT ignored: as at a terminal instead
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    p = subprocess.Popen([sys.executable, "-m", "fmu_driver.cli", "identify", "data", "lab.csv", "--mapping", mapping,
                          "--units", "deg", "--workers", "2", "--maxiter", str(maxiter), "--popsize", "3",
                          "--out", "r.json"], cwd=tmp_path, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                         text=True, start_new_session=True, preexec_fn=default_sigint)
    try:
        seen = []
        for line in p.stderr:  # the search has started when the first generation is reported
            seen.append(line)
            if line.startswith("generation 1:"):
                break
        time.sleep(wait)
        os.killpg(p.pid, signal.SIGINT)
        rest = p.stderr.read()
        code = p.wait(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert code == 130, "".join(seen) + rest
    assert rest.strip().splitlines()[-1:] == ["fmu-driver identify: interrupted"], rest
    assert "Traceback" not in rest and "KeyboardInterrupt" not in rest and "Process " not in rest, rest
    assert not (tmp_path / "r.json").exists()
    for _ in range(100):  # the forkserver and resource tracker end when their pipes close
        left = subprocess.run(["pgrep", "-s", str(p.pid)], capture_output=True, text=True).stdout.split()
        if not left:
            break
        time.sleep(0.1)
    assert left == [], left
