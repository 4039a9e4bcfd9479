"""A linear state-space FMU written in C here, compiled with ``fmpy.build``, and FmuComponent tests.

``build_lti_fmu`` writes an FMU the project's ``vehicle_fmus`` did not build: x' = A x + B u,
y = C x + D u with caller-chosen variable names, FMI 2.0 (CS + ME in one binary) or FMI 3.0 CS,
and two tunable parameters ``fail_time`` (doStep/derivatives return fmi*Error from then on,
logging a message) and ``nan_time`` (outputs are NaN from then on). The CS FMU integrates with
RK4 over 10 sub-steps per communication step. Other cosim tests import it from here.
"""

from __future__ import annotations

import re
import uuid
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from fmu_driver.cosim.fmu_component import FmuComponent, describe_fmu
from fmu_driver.errors import FmuError

_HEADERS = Path(__import__("fmpy").__file__).parent / "c-code"

_IMPLEMENTED2 = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2SetReal",
    "fmi2DoStep", "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
    "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates"}
_IMPLEMENTED3 = {
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateCoSimulation", "fmi3FreeInstance",
    "fmi3EnterInitializationMode", "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3Reset",
    "fmi3GetFloat64", "fmi3SetFloat64", "fmi3DoStep", "fmi3EnterStepMode"}

_CORE = r"""
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#define NX {nx}
#define NU {nu}
#define NY {ny}
static const double A[NX*NX] = {{{A}}};
static const double B[NX*NU] = {{{B}}};
static const double C[NY*NX] = {{{C}}};
static const double D[NY*NU] = {{{D}}};
/* value references: 1..NU inputs, NU+1..NU+NY outputs, then fail_time, nan_time, states, derivatives */
#define VR_FAIL (NU + NY + 1)
#define VR_NAN (NU + NY + 2)
#define VR_X (NU + NY + 3)
#define VR_DX (VR_X + NX)
typedef void (*log2_t)(void*, const char*, int, const char*, const char*, ...);
typedef void (*log3_t)(void*, int, const char*, const char*);
typedef struct {{ double x[NX], u[NU], t, fail_time, nan_time; log2_t log2; log3_t log3; void* env; char name[64]; }} Model;

static void say(Model* m, int status, const char* msg) {{
    if (m->log2) m->log2(m->env, m->name, status, "logError", msg);
    if (m->log3) m->log3(m->env, status, "logError", msg);
}}
static void deriv(const Model* m, const double* x, double* dx) {{
    for (int i = 0; i < NX; i++) {{
        double s = 0;
        for (int j = 0; j < NX; j++) s += A[i*NX+j] * x[j];
        for (int j = 0; j < NU; j++) s += B[i*NU+j] * m->u[j];
        dx[i] = s;
    }}
}}
static double out(const Model* m, int i) {{
    if (m->t >= m->nan_time) return NAN;
    double s = 0;
    for (int j = 0; j < NX; j++) s += C[i*NX+j] * m->x[j];
    for (int j = 0; j < NU; j++) s += D[i*NU+j] * m->u[j];
    return s;
}}
static Model* create(const char* name) {{
    Model* m = calloc(1, sizeof(Model));
    strncpy(m->name, name, 63); m->fail_time = 1e300; m->nan_time = 1e300;
    return m;
}}
static int get_real(Model* m, const unsigned* vr, size_t n, double* v) {{
    double dx[NX]; deriv(m, m->x, dx);
    for (size_t k = 0; k < n; k++) {{
        unsigned r = vr[k];
        if (r >= 1 && r <= NU) v[k] = m->u[r-1];
        else if (r <= NU + NY) v[k] = out(m, r - NU - 1);
        else if (r == VR_FAIL) v[k] = m->fail_time;
        else if (r == VR_NAN) v[k] = m->nan_time;
        else if (r >= VR_X && r < VR_X + NX) v[k] = m->x[r - VR_X];
        else if (r >= VR_DX && r < VR_DX + NX) v[k] = dx[r - VR_DX];
        else {{ say(m, 3, "get: bad value reference"); return 3; }}
    }}
    return 0;
}}
static int set_real(Model* m, const unsigned* vr, size_t n, const double* v) {{
    for (size_t k = 0; k < n; k++) {{
        unsigned r = vr[k];
        if (r >= 1 && r <= NU) m->u[r-1] = v[k];
        else if (r == VR_FAIL) m->fail_time = v[k];
        else if (r == VR_NAN) m->nan_time = v[k];
        else {{ say(m, 3, "set: variable cannot be set"); return 3; }}
    }}
    return 0;
}}
static int do_step(Model* m, double t, double h) {{
    if (t + h > m->fail_time + 1e-12) {{ say(m, 3, "deliberate failure: fail_time reached"); return 3; }}
    const int N = 10; double dt = h / N, k1[NX], k2[NX], k3[NX], k4[NX], xs[NX];
    for (int s = 0; s < N; s++) {{
        deriv(m, m->x, k1);
        for (int i = 0; i < NX; i++) xs[i] = m->x[i] + dt / 2 * k1[i];
        deriv(m, xs, k2);
        for (int i = 0; i < NX; i++) xs[i] = m->x[i] + dt / 2 * k2[i];
        deriv(m, xs, k3);
        for (int i = 0; i < NX; i++) xs[i] = m->x[i] + dt * k3[i];
        deriv(m, xs, k4);
        for (int i = 0; i < NX; i++) m->x[i] += dt / 6 * (k1[i] + 2*k2[i] + 2*k3[i] + k4[i]);
    }}
    m->t = t + h;
    return 0;
}}
"""

_FMI2 = r"""
typedef struct {{ log2_t logger; void* a; void* f; void* s; void* env; }} Callbacks;
typedef struct {{ int a, b, c, d, e; double next; }} EventInfo;
const char* fmi2GetTypesPlatform(void) {{ return "default"; }}
const char* fmi2GetVersion(void) {{ return "2.0"; }}
int fmi2SetDebugLogging(void* c, int on, size_t n, const char* const cat[]) {{ return 0; }}
void* fmi2Instantiate(const char* name, int type, const char* guid, const char* res,
                      const Callbacks* cb, int visible, int logging) {{
    Model* m = create(name); m->log2 = cb->logger; m->env = cb->env; return m;
}}
void fmi2FreeInstance(void* c) {{ free(c); }}
int fmi2SetupExperiment(void* c, int td, double tol, double t0, int sd, double t1) {{
    ((Model*)c)->t = t0; return 0;
}}
int fmi2EnterInitializationMode(void* c) {{ return 0; }}
int fmi2ExitInitializationMode(void* c) {{ return 0; }}
int fmi2Terminate(void* c) {{ return 0; }}
int fmi2Reset(void* c) {{ return 0; }}
int fmi2GetReal(void* c, const unsigned* vr, size_t n, double* v) {{ return get_real(c, vr, n, v); }}
int fmi2SetReal(void* c, const unsigned* vr, size_t n, const double* v) {{ return set_real(c, vr, n, v); }}
int fmi2DoStep(void* c, double t, double h, int noset) {{ return do_step(c, t, h); }}
int fmi2EnterEventMode(void* c) {{ return 0; }}
int fmi2NewDiscreteStates(void* c, EventInfo* e) {{ memset(e, 0, sizeof(EventInfo)); return 0; }}
int fmi2EnterContinuousTimeMode(void* c) {{ return 0; }}
int fmi2CompletedIntegratorStep(void* c, int noset, int* ev, int* term) {{ *ev = 0; *term = 0; return 0; }}
int fmi2SetTime(void* c, double t) {{ ((Model*)c)->t = t; return 0; }}
int fmi2SetContinuousStates(void* c, const double* x, size_t n) {{ memcpy(((Model*)c)->x, x, n * sizeof(double)); return 0; }}
int fmi2GetDerivatives(void* c, double* dx, size_t n) {{
    Model* m = c;
    if (m->t > m->fail_time + 1e-12) {{ say(m, 3, "deliberate failure: fail_time reached"); return 3; }}
    deriv(m, m->x, dx); return 0;
}}
int fmi2GetEventIndicators(void* c, double* z, size_t n) {{ return 0; }}
int fmi2GetContinuousStates(void* c, double* x, size_t n) {{ memcpy(x, ((Model*)c)->x, n * sizeof(double)); return 0; }}
int fmi2GetNominalsOfContinuousStates(void* c, double* x, size_t n) {{ for (size_t i = 0; i < n; i++) x[i] = 1; return 0; }}
"""

_FMI3 = r"""
const char* fmi3GetVersion(void) {{ return "3.0"; }}
int fmi3SetDebugLogging(void* c, bool on, size_t n, const char* const cat[]) {{ return 0; }}
void* fmi3InstantiateCoSimulation(const char* name, const char* token, const char* res, bool vis,
        bool logging, bool evm, bool early, const unsigned* req, size_t nreq, void* env,
        log3_t log, void* iu) {{
    Model* m = create(name); m->log3 = log; m->env = env; return m;
}}
void fmi3FreeInstance(void* c) {{ free(c); }}
int fmi3EnterInitializationMode(void* c, bool td, double tol, double t0, bool sd, double t1) {{
    ((Model*)c)->t = t0; return 0;
}}
int fmi3ExitInitializationMode(void* c) {{ return 0; }}
int fmi3EnterStepMode(void* c) {{ return 0; }}
int fmi3Terminate(void* c) {{ return 0; }}
int fmi3Reset(void* c) {{ return 0; }}
int fmi3GetFloat64(void* c, const unsigned* vr, size_t n, double* v, size_t nv) {{ return get_real(c, vr, n, v); }}
int fmi3SetFloat64(void* c, const unsigned* vr, size_t n, const double* v, size_t nv) {{ return set_real(c, vr, n, v); }}
int fmi3DoStep(void* c, double t, double h, bool noset, bool* ev, bool* term, bool* early, double* last) {{
    *ev = false; *term = false; *early = false;
    int s = do_step(c, t, h); *last = s ? t : t + h; return s;
}}
"""


def _stubs(version: int, implemented: set[str]) -> str:
    header = (_HEADERS / f"fmi{version}Functions.h").read_text()
    names = sorted(set(re.findall(rf"#define (fmi{version}[A-Za-z0-9]+)\s+fmi{version}FullName", header)))
    return "\n".join(f"int {n}(void) {{ return 3; }}" for n in names if n not in implemented)


def _nums(a: np.ndarray) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(a, float).ravel())


def build_lti_fmu(tmp: Path, name: str, A, B, C, D, inputs: list[str], outputs: list[str],
                  fmi_version: str = "3.0", units: dict[str, str] | None = None) -> Path:
    """Write and compile (``fmpy.build.build_platform_binary``) an LTI FMU; returns the ``.fmu``."""
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    A, B, C, D = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, C, D))
    nx, nu, ny = A.shape[0], B.shape[1], C.shape[0]
    assert len(inputs) == nu and len(outputs) == ny
    units = units or {}
    src = tmp / f"{name}_src"
    (src / "sources").mkdir(parents=True, exist_ok=True)
    v3 = fmi_version == "3.0"
    code = _CORE.format(nx=nx, nu=nu, ny=ny, A=_nums(A), B=_nums(B), C=_nums(C), D=_nums(D))
    code += (_FMI3 if v3 else _FMI2).format() + _stubs(3 if v3 else 2, _IMPLEMENTED3 if v3 else _IMPLEMENTED2)
    (src / "sources" / "model.c").write_text(code)
    token = "{" + str(uuid.uuid4()) + "}"
    params = [("fail_time", nu + ny + 1), ("nan_time", nu + ny + 2)]
    unit_defs = ("<UnitDefinitions>" + "".join(f'<Unit name="{u}"/>' for u in sorted(set(units.values())))
                 + "</UnitDefinitions>\n") if units else ""
    if v3:
        rows = ['<Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>']
        rows += [f'<Float64 name="{n}" valueReference="{i + 1}" causality="input" start="0"'
                 f'{" unit=%r" % units[n] if n in units else ""}/>'.replace("'", '"')
                 for i, n in enumerate(inputs)]
        rows += [f'<Float64 name="{n}" valueReference="{nu + i + 1}" causality="output"'
                 f'{" unit=%r" % units[n] if n in units else ""}/>'.replace("'", '"')
                 for i, n in enumerate(outputs)]
        rows += [f'<Float64 name="{n}" valueReference="{vr}" causality="parameter" '
                 f'variability="tunable" start="1e300"/>' for n, vr in params]
        outs = "".join(f'<Output valueReference="{nu + i + 1}"/>' for i in range(ny))
        xml = (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="3.0" '
               f'modelName="{name}" instantiationToken="{token}">\n'
               f'<CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true"/>\n'
               f'{unit_defs}<ModelVariables>\n' + "\n".join(rows) + '\n</ModelVariables>\n'
               f'<ModelStructure>{outs}</ModelStructure>\n</fmiModelDescription>\n')
        (src / "sources" / "buildDescription.xml").write_text(
            f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiBuildDescription fmiVersion="3.0">'
            f'<BuildConfiguration modelIdentifier="{name}"><SourceFileSet language="C99">'
            f'<SourceFile name="model.c"/></SourceFileSet></BuildConfiguration></fmiBuildDescription>\n')
    else:
        def sv(n, vr, caus, var, real, extra=""):
            return (f'<ScalarVariable name="{n}" valueReference="{vr}" causality="{caus}" '
                    f'variability="{var}"{extra}><Real {real}/></ScalarVariable>')
        rows = [sv(n, i + 1, "input", "continuous", 'start="0"') for i, n in enumerate(inputs)]
        rows += [sv(n, nu + i + 1, "output", "continuous", "") for i, n in enumerate(outputs)]
        rows += [sv(n, vr, "parameter", "tunable", 'start="1e300"') for n, vr in params]
        rows += [sv(f"x{i}", nu + ny + 3 + i, "local", "continuous", 'start="0"', ' initial="exact"')
                 for i in range(nx)]
        first_state = nu + ny + len(params) + 1
        rows += [sv(f"der(x{i})", nu + ny + 3 + nx + i, "local", "continuous",
                    f'derivative="{first_state + i}"') for i in range(nx)]
        outs = "".join(f'<Unknown index="{nu + i + 1}"/>' for i in range(ny))
        ders = "".join(f'<Unknown index="{first_state + nx + i}"/>' for i in range(nx))
        srcs = '<SourceFiles><File name="model.c"/></SourceFiles>'
        xml = (f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" '
               f'modelName="{name}" guid="{token}" numberOfEventIndicators="0">\n'
               f'<ModelExchange modelIdentifier="{name}">{srcs}</ModelExchange>\n'
               f'<CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true">'
               f'{srcs}</CoSimulation>\n{unit_defs}<ModelVariables>\n' + "\n".join(rows) +
               f'\n</ModelVariables>\n<ModelStructure><Outputs>{outs}</Outputs>'
               f'<Derivatives>{ders}</Derivatives></ModelStructure>\n</fmiModelDescription>\n')
    (src / "modelDescription.xml").write_text(xml)
    build_platform_binary(src, build_dir=_fresh(tmp / f"{name}_build"))
    fmu = tmp / f"{name}.fmu"
    create_zip_archive(fmu, src)
    return fmu


def _fresh(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


#: Pitch-like test plant: theta'' = -2 theta' + 3 u, outputs (theta, q); a damped integrator pair.
A2 = [[0.0, 1.0], [0.0, -2.0]]
B2 = [[0.0], [3.0]]
C2 = [[1.0, 0.0], [0.0, 1.0]]
D2 = [[0.0], [0.0]]


@pytest.fixture(scope="session")
def lti_fmus(tmp_path_factory) -> dict[str, Path]:
    """The same plant as FMI 3.0 CS (names ``stick``/``pitch``,``pitch_rate``) and FMI 2.0 CS+ME."""
    tmp = tmp_path_factory.mktemp("lti")
    return {
        "fmi3": build_lti_fmu(tmp, "Plant3", A2, B2, C2, D2, ["stick"], ["pitch", "pitch_rate"],
                              "3.0", units={"pitch": "rad"}),
        "fmi2": build_lti_fmu(tmp, "Plant2", A2, B2, C2, D2, ["u"], ["theta", "q"], "2.0"),
    }


def _reference(u: np.ndarray, h: float) -> np.ndarray:
    """Exact ZOH response (scipy.signal.cont2discrete, i.e. the matrix exponential) to samples u."""
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((np.array(A2), np.array(B2), np.array(C2),
                                                     np.array(D2)), h, method="zoh")
    x = np.zeros(2)
    ys = []
    for uk in u:
        ys.append(Cd @ x)  # output at t_k before the step (D = 0)
        x = Ad @ x + Bd[:, 0] * uk
    return np.array(ys)


def _drive(comp, in_name, out_names, u, h):
    comp.setup(0.0)
    ys = []
    try:
        for k, uk in enumerate(u):
            ys.append(comp.get(out_names))
            comp.set((in_name,), np.array([uk]))
            comp.do_step(k * h, h)
    finally:
        comp.terminate()
    return np.array(ys)


@pytest.mark.parametrize("kind,interface,names", [
    ("fmi3", "cs", ("stick", ("pitch", "pitch_rate"))),
    ("fmi2", "cs", ("u", ("theta", "q"))),
    ("fmi2", "me", ("u", ("theta", "q"))),
])
def test_fmu_component_matches_exact_zoh(lti_fmus, kind, interface, names):
    """CS (RK4 inside the C FMU) and ME (RK4 in FmuComponent) equal the exact ZOH solution."""
    h = 0.01
    t = np.arange(300) * h
    u = np.sin(2.0 * t) + 0.3 * np.cos(7.0 * t)
    comp = FmuComponent(lti_fmus[kind], name="plant", step_size=h, interface=interface)
    y = _drive(comp, names[0], names[1], u, h)
    ref = _reference(u, h)
    assert np.max(np.abs(ref)) > 0.1
    np.testing.assert_allclose(y, ref, atol=1e-10, rtol=0)


def test_inputs_outputs_parameters_listed(lti_fmus):
    comp = FmuComponent(lti_fmus["fmi3"])
    assert [v.name for v in comp.inputs] == ["stick"]
    assert [v.name for v in comp.outputs] == ["pitch", "pitch_rate"]
    assert comp.outputs[0].unit == "rad"
    assert {v.name for v in comp.parameters} == {"fail_time", "nan_time"}
    rows = describe_fmu(lti_fmus["fmi2"])
    assert {r["name"]: r["causality"] for r in rows}["u"] == "input"


def test_unknown_variable_suggests_and_lists(lti_fmus):
    comp = FmuComponent(lti_fmus["fmi3"], name="veh")
    with pytest.raises(FmuError, match=r"veh: FMU 'Plant3' has no variable 'pich'.*did you mean 'pitch'.*"
                                       r"its variables are: time, stick, pitch"):
        comp.variable("pich")
    with pytest.raises(FmuError, match="did you mean 'fail_time'"):
        FmuComponent(lti_fmus["fmi3"], start_values={"fail_tim": 1.0})


def test_do_step_error_names_component_time_status_and_log(lti_fmus):
    comp = FmuComponent(lti_fmus["fmi3"], name="veh", start_values={"fail_time": 0.05})
    with pytest.raises(FmuError, match=r"veh: fmi3DoStep failed at t=0.05 s \(status ERROR\); "
                                       r"FMU log: \[ERROR\] deliberate failure"):
        _drive(comp, "stick", ("pitch",), np.ones(20), 0.01)


def test_me_derivative_error_is_reported(lti_fmus):
    comp = FmuComponent(lti_fmus["fmi2"], name="veh", interface="me",
                        start_values={"fail_time": 0.02})
    with pytest.raises(FmuError, match=r"veh: fmi2GetDerivatives failed at t=0.02.*ERROR.*deliberate"):
        _drive(comp, "u", ("theta",), np.ones(20), 0.01)


def test_not_an_fmu(tmp_path):
    bad = tmp_path / "x.fmu"
    bad.write_text("hello")
    with pytest.raises(FmuError, match=r"x.fmu: not an FMU \(not a zip archive\)$"):
        FmuComponent(bad)
    with pytest.raises(FmuError, match="no such file"):
        FmuComponent(tmp_path / "missing.fmu")
    z = tmp_path / "z.fmu"
    with zipfile.ZipFile(z, "w") as zf:
        zf.writestr("readme.txt", "x")
    with pytest.raises(FmuError, match="no modelDescription.xml"):
        FmuComponent(z)


def test_wrong_platform_and_missing_interface(lti_fmus, tmp_path):
    src = lti_fmus["fmi3"]
    foreign = tmp_path / "foreign.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(foreign, "w") as zout:
        for item in zin.infolist():
            name = item.filename.replace("x86_64-linux", "x86_64-windows").replace(".so", ".dll")
            zout.writestr(name, zin.read(item.filename))
    with pytest.raises(FmuError, match=r"no binary for this platform \(linux64\); the FMU has binaries for: win64"):
        FmuComponent(foreign)
    with pytest.raises(FmuError, match="does not support Model Exchange"):
        FmuComponent(src, interface="me")
