"""A vehicle FMU built in the tests: other variable names, FMI 3.0 Co-Simulation only.

The FMU is a linear bicycle (``steer`` road-wheel angle, ``gust`` lateral force at the CG;
outputs ``lat_pos``, ``heading``, ``yawrate``, ``lat_acc`` and ``long_pos`` = U t) integrated
with RK4 at 1 ms sub-steps, compiled with fmpy's own build path
(``fmpy.build.build_platform_binary``). Only the functions the CS route calls are real; the
rest are exported stubs. Used by ``test_linearize_fmi3.py`` and ``test_internal_model.py``.
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

PARAMS = {"mass": 1200.0, "inertia": 1800.0, "lf": 1.0, "lr": 1.5, "cf": 9.0e4, "cr": 1.1e5, "speed": 15.0}

C_SOURCE = r"""
#include <stdlib.h>
#include <string.h>
#include "fmi3Functions.h"

enum { MASS, INERTIA, LF, LR, CF, CR, SPEED, STEER, GUST, LAT_POS, HEADING, YAWRATE, LAT_ACC, LONG_POS, NVR };
static const double START[NVR] = {1200, 1800, 1.0, 1.5, 9.0e4, 1.1e5, 15.0, 0, 0, 0, 0, 0, 0, 0};
enum { NX = 5 };

typedef struct { double v[NVR]; double x[NX]; double t; } Inst;   /* x = lat_pos, heading, vy, yawrate, long_pos */

static void deriv(const Inst *c, const double *x, double *dx)
{
    const double *v = c->v, U = v[SPEED];
    const double Ff = v[CF] * (v[STEER] - (x[2] + v[LF] * x[3]) / U);
    const double Fr = v[CR] * (-(x[2] - v[LR] * x[3]) / U);
    dx[0] = U * x[1] + x[2];
    dx[1] = x[3];
    dx[2] = (Ff + Fr + v[GUST]) / v[MASS] - U * x[3];
    dx[3] = (v[LF] * Ff - v[LR] * Fr) / v[INERTIA];
    dx[4] = U;   /* long_pos: straight ahead at the constant speed of the linear model */
}

static void outputs(Inst *c)
{
    double dx[NX];
    deriv(c, c->x, dx);
    c->v[LAT_POS] = c->x[0]; c->v[HEADING] = c->x[1]; c->v[YAWRATE] = c->x[3]; c->v[LONG_POS] = c->x[4];
    c->v[LAT_ACC] = dx[2] + c->v[SPEED] * c->x[3];
}

const char *fmi3GetVersion(void) { return fmi3Version; }
fmi3Status fmi3SetDebugLogging(fmi3Instance i, fmi3Boolean on, size_t n, const fmi3String c[]) { return fmi3OK; }

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String res, fmi3Boolean vis,
    fmi3Boolean log, fmi3Boolean ev, fmi3Boolean early, const fmi3ValueReference req[], size_t nreq,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback logger, fmi3IntermediateUpdateCallback upd)
{
    Inst *c = calloc(1, sizeof(Inst));
    if (c) memcpy(c->v, START, sizeof START);
    return c;
}
void fmi3FreeInstance(fmi3Instance i) { free(i); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance i, fmi3Boolean td, fmi3Float64 tol, fmi3Float64 t0,
                                       fmi3Boolean sd, fmi3Float64 stop) { ((Inst *)i)->t = t0; return fmi3OK; }
fmi3Status fmi3ExitInitializationMode(fmi3Instance i) { outputs(i); return fmi3OK; }
fmi3Status fmi3EnterStepMode(fmi3Instance i) { return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance i) { return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance i) { Inst *c = i; memset(c, 0, sizeof *c); memcpy(c->v, START, sizeof START); return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n, fmi3Float64 val[], size_t nv)
{
    Inst *c = i;
    outputs(c);
    for (size_t k = 0; k < n; k++) { if (vr[k] >= NVR) return fmi3Error; val[k] = c->v[vr[k]]; }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance i, const fmi3ValueReference vr[], size_t n, const fmi3Float64 val[], size_t nv)
{
    Inst *c = i;
    for (size_t k = 0; k < n; k++) { if (vr[k] >= NVR || vr[k] >= LAT_POS) return fmi3Error; c->v[vr[k]] = val[k]; }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance i, fmi3Float64 t, fmi3Float64 h, fmi3Boolean nsp, fmi3Boolean *ev,
                      fmi3Boolean *term, fmi3Boolean *early, fmi3Float64 *last)
{
    Inst *c = i;
    int n = (int)(h / 1e-3 + 0.5); if (n < 1) n = 1;
    const double dt = h / n;
    for (int s = 0; s < n; s++) {   /* classical RK4 */
        double k1[NX], k2[NX], k3[NX], k4[NX], y[NX];
        deriv(c, c->x, k1);
        for (int j = 0; j < NX; j++) y[j] = c->x[j] + 0.5 * dt * k1[j];
        deriv(c, y, k2);
        for (int j = 0; j < NX; j++) y[j] = c->x[j] + 0.5 * dt * k2[j];
        deriv(c, y, k3);
        for (int j = 0; j < NX; j++) y[j] = c->x[j] + dt * k3[j];
        deriv(c, y, k4);
        for (int j = 0; j < NX; j++) c->x[j] += dt / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    }
    c->t = t + h;
    *ev = fmi3False; *term = fmi3False; *early = fmi3False; *last = c->t;
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance i, fmi3FMUState *s)
{
    if (!*s) *s = malloc(sizeof(Inst));
    memcpy(*s, i, sizeof(Inst));
    return fmi3OK;
}
fmi3Status fmi3SetFMUState(fmi3Instance i, fmi3FMUState s) { memcpy(i, s, sizeof(Inst)); return fmi3OK; }
fmi3Status fmi3FreeFMUState(fmi3Instance i, fmi3FMUState *s) { free(*s); *s = NULL; return fmi3OK; }
"""

NAMES = ["mass", "inertia", "lf", "lr", "cf", "cr", "speed", "steer", "gust", "lat_pos", "heading", "yawrate", "lat_acc",
         "long_pos"]


def _model_description(can_save: bool, once: bool) -> str:
    rows = []
    for vr, name in enumerate(NAMES):
        if vr < 7:
            rows.append(f'<Float64 name="{name}" valueReference="{vr}" causality="parameter" '
                        f'variability="tunable" start="{PARAMS[name]!r}"/>')
        elif vr < 9:
            rows.append(f'<Float64 name="{name}" valueReference="{vr}" causality="input" start="0"/>')
        else:
            rows.append(f'<Float64 name="{name}" valueReference="{vr}" causality="output"/>')
    rows.append(f'<Float64 name="time" valueReference="{len(NAMES)}" causality="independent" variability="continuous"/>')
    outs = "".join(f'<Output valueReference="{vr}"/>' for vr in range(9, len(NAMES)))
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="3.0" modelName="testcar" '
            f'instantiationToken="{{testcar-1}}">\n<CoSimulation modelIdentifier="testcar" '
            f'canGetAndSetFMUState="{str(can_save).lower()}" canBeInstantiatedOnlyOncePerProcess="{str(once).lower()}" '
            f'canHandleVariableCommunicationStepSize="true"/>\n<ModelVariables>\n' + "\n".join(rows) +
            f'\n</ModelVariables>\n<ModelStructure>{outs}</ModelStructure>\n</fmiModelDescription>\n')


def _stubs(implemented: str) -> str:
    """Every FMI 3.0 function fmpy looks up but this FMU does not implement: an error stub."""
    import fmpy

    header = (Path(fmpy.__file__).parent / "c-code" / "fmi3Functions.h").read_text()
    names = re.findall(r"#define\s+(fmi3\w+)\s+fmi3FullName\(", header)
    missing = [n for n in names if not re.search(rf"\b{n}\s*\(", implemented)]
    return "".join(f"int {n}(void) {{ return 3; }}\n" for n in missing)


def _zip(directory: Path, target: Path) -> Path:
    with zipfile.ZipFile(target, "w") as z:
        for f in directory.rglob("*"):
            z.write(f, f.relative_to(directory).as_posix())
    return target


#: variant -> (canGetAndSetFMUState, canBeInstantiatedOnlyOncePerProcess); "once" has neither route
VARIANTS = {"saved-state": (True, False), "fresh": (False, False), "once": (False, True)}


def build_testcar(root: Path, variants=tuple(VARIANTS)) -> dict[str, Path]:
    """Compile the FMU once under ``root``; ``variant -> .fmu`` (skips the test without cmake)."""
    from fmpy.build import build_platform_binary

    unz = root / "unzipped"
    (unz / "sources").mkdir(parents=True)
    (unz / "sources" / "testcar.c").write_text(C_SOURCE)
    (unz / "sources" / "stubs.c").write_text(_stubs(C_SOURCE))
    (unz / "sources" / "buildDescription.xml").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">'
        '<BuildConfiguration modelIdentifier="testcar"><SourceFileSet language="C99">'
        '<SourceFile name="testcar.c"/><SourceFile name="stubs.c"/></SourceFileSet>'
        '</BuildConfiguration></fmiBuildDescription>\n')
    (unz / "modelDescription.xml").write_text(_model_description(True, False))
    build_dir = root / "build"
    build_dir.mkdir()
    if shutil.which("cmake") is None:
        pytest.skip("cmake is needed to build the test FMU")
    build_platform_binary(unz, build_dir)
    out = {}
    for variant in variants:
        save, once = VARIANTS[variant]
        (unz / "modelDescription.xml").write_text(_model_description(save, once))
        out[variant] = _zip(unz, root / f"testcar_{variant}.fmu")
    return out


def bicycle_reference(p: dict, omega: np.ndarray) -> np.ndarray:
    """G(j omega) from (steer, gust) to (lat_pos, heading, yawrate, lat_acc), from the equations
    of motion of the linear bicycle (Rajamani 2012, Eqs. 2.30-2.31; force at the CG)."""
    m, Iz, a, b, Cf, Cr, U = (p[k] for k in ("mass", "inertia", "lf", "lr", "cf", "cr", "speed"))
    # states y, psi, v, r
    A = np.array([[0, U, 1, 0], [0, 0, 0, 1],
                  [0, 0, -(Cf + Cr) / (m * U), (b * Cr - a * Cf) / (m * U) - U],
                  [0, 0, (b * Cr - a * Cf) / (Iz * U), -(a * a * Cf + b * b * Cr) / (Iz * U)]])
    B = np.array([[0, 0], [0, 0], [Cf / m, 1 / m], [a * Cf / Iz, 0]])
    C = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1], A[2] + U * np.array([0, 0, 0, 1])])
    D = np.vstack([np.zeros((3, 2)), B[2]])
    return np.array([D + C @ np.linalg.solve(1j * w * np.eye(4) - A, B) for w in omega])
