"""Small FMI 2.0 Co-Simulation FMUs in C, built in the tests: FMUs we did not write in Python.

No PyPI package ships binaries of the Modelica Reference-FMUs, so the third-party side of the
SSP tests is three tiny C models in the Reference-FMUs' spirit, compiled with ``cc -shared
-fPIC`` against the FMI 2.0 headers that ship with fmpy (``fmpy/c-code``) and zipped with a
hand-written modelDescription.xml:

    CGain        y = k u                        (direct feedthrough; u, y in m; k = 2)
    CIntegrator  x_{k+1} = x_k + h u_k, x_0 = x0 (explicit Euler; x0 = 1); m_seen = m and
                 b_seen = b latched at each doStep (Integer / Boolean inputs)
    CCounter     n_{k+1} = n_k + increment; y = 0.5 n [m]; flag = n odd; t = t_k [s]

Time inside is t_{k+1} = currentCommunicationPoint + h as the master passes it (no accumulation).
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from pathlib import Path

from fmi2_c_stubs import SHARED_FUNCTIONS, build_c_fmu

C_SOURCE = r"""
#include <stdlib.h>
#include <string.h>
#include <stdio.h>
#include "fmi2Functions.h"

#define NV 8
typedef struct {
    double r[NV]; int i[NV]; int b[NV];
    fmi2CallbackFunctions cb; char name[64]; int initialized;
} Model;

static void log_error(Model *m, const char *msg) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "error", msg);
}

static void compute(Model *m) {      /* outputs that depend on inputs directly */
#ifdef MODEL_GAIN
    m->r[1] = m->r[2] * m->r[0];
#endif
    (void)m;
}

static void start_values(Model *m) {
#ifdef MODEL_GAIN
    m->r[2] = 2.0;
#endif
#ifdef MODEL_INTEGRATOR
    m->r[2] = 1.0; m->r[1] = 1.0;
#endif
#ifdef MODEL_COUNTER
    m->i[3] = 1;
#endif
    (void)m;
}

static void do_step(Model *m, double t, double h) {
#ifdef MODEL_INTEGRATOR
    m->r[1] = m->r[1] + h * m->r[0];
    m->i[4] = m->i[3];
    m->b[6] = m->b[5];
#endif
#ifdef MODEL_COUNTER
    m->i[0] += m->i[3];
    m->r[1] = 0.5 * m->i[0];
    m->b[2] = (m->i[0] % 2) != 0;
    m->r[4] = t + h;
#endif
    (void)m; (void)t; (void)h;
}


fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)guid; (void)location; (void)visible; (void)loggingOn;
    if (type != fmi2CoSimulation) return NULL;
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (!m) return NULL;
    if (cb) m->cb = *cb;
    strncpy(m->name, name ? name : "?", sizeof(m->name) - 1);
    start_values(m);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real t0, fmi2Boolean stopDef, fmi2Real stop)
{ (void)c; (void)tolDef; (void)tol; (void)t0; (void)stopDef; (void)stop; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = (Model *)c;
#ifdef MODEL_INTEGRATOR
    m->r[1] = m->r[2];
#endif
    m->initialized = 1;
    compute(m);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = (Model *)c;
    memset(m->r, 0, sizeof m->r); memset(m->i, 0, sizeof m->i); memset(m->b, 0, sizeof m->b);
    start_values(m);
    return fmi2OK;
}

#define CHECK_VR(m, vr) if ((vr) >= NV) { log_error(m, "value reference out of range"); \
    return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Model *m = (Model *)c; compute(m);
    for (size_t k = 0; k < n; k++) { CHECK_VR(m, vr[k]); v[k] = m->r[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { CHECK_VR(m, vr[k]); v[k] = m->i[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { CHECK_VR(m, vr[k]); v[k] = m->b[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String v[]) {
    (void)vr; (void)v; if (n) { log_error((Model *)c, "no String variables"); return fmi2Error; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { CHECK_VR(m, vr[k]); m->r[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { CHECK_VR(m, vr[k]); m->i[vr[k]] = v[k]; }
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    Model *m = (Model *)c;
    for (size_t k = 0; k < n; k++) { CHECK_VR(m, vr[k]); m->b[vr[k]] = v[k] ? 1 : 0; }
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
    (void)vr; (void)v; if (n) { log_error((Model *)c, "no String variables"); return fmi2Error; }
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Model *m = (Model *)c; (void)noSetPrior;
    if (!(h > 0)) { log_error(m, "communication step must be > 0"); return fmi2Error; }
    do_step(m, t, h); compute(m);
    return fmi2OK;
}
""" + SHARED_FUNCTIONS


@dataclass(frozen=True)
class Var:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean
    causality: str
    start: str | None = None
    unit: str | None = None
    depends_on: tuple[str, ...] = ()


MODELS: dict[str, tuple[str, tuple[Var, ...]]] = {
    "CGain": ("MODEL_GAIN", (
        Var("u", 0, "Real", "input", "0.0", "m"),
        Var("y", 1, "Real", "output", None, "m", ("u",)),
        Var("k", 2, "Real", "parameter", "2.0"),
    )),
    "CIntegrator": ("MODEL_INTEGRATOR", (
        Var("u", 0, "Real", "input", "0.0"),
        Var("x", 1, "Real", "output", None, "m"),
        Var("x0", 2, "Real", "parameter", "1.0", "m"),
        Var("m", 3, "Integer", "input", "0"),
        Var("m_seen", 4, "Integer", "output"),
        Var("b", 5, "Boolean", "input", "false"),
        Var("b_seen", 6, "Boolean", "output"),
    )),
    "CCounter": ("MODEL_COUNTER", (
        Var("n", 0, "Integer", "output"),
        Var("y", 1, "Real", "output", None, "m"),
        Var("flag", 2, "Boolean", "output"),
        Var("increment", 3, "Integer", "parameter", "1"),
        Var("t", 4, "Real", "output", None, "s"),
    )),
}


def model_description(ident: str) -> str:
    """modelDescription.xml of one C model (FMI 2.0 CS, units, ModelStructure)."""
    _, variables = MODELS[ident]
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    units = sorted({v.unit for v in variables if v.unit})
    base = {"m": 'm="1"', "s": 's="1"'}
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{ident}" '
        f'guid="{{{uuid.uuid5(uuid.NAMESPACE_URL, "foilcosim-tests/" + ident)}}}" '
        'generationTool="foilcosim tests (C)" variableNamingConvention="flat" '
        'numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize="true"'
        '/>',
        "  <UnitDefinitions>",
        *[f'    <Unit name="{u}"><BaseUnit {base[u]}/></Unit>' for u in units],
        "  </UnitDefinitions>",
        "  <ModelVariables>",
    ]
    for v in variables:
        variability = "fixed" if v.causality == "parameter" else (
            "continuous" if v.type == "Real" else "discrete")
        initial = ' initial="calculated"' if v.causality == "output" else ""
        attrs = [f'unit="{v.unit}"'] if v.unit else []
        if v.start is not None:
            attrs.append(f'start="{v.start}"')
        lines.append(
            f'    <ScalarVariable name="{v.name}" valueReference="{v.vr}" '
            f'causality="{v.causality}" variability="{variability}"{initial}>'
            f'<{v.type} {" ".join(attrs)}/></ScalarVariable>'
        )
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>"]
    outputs = [v for v in variables if v.causality == "output"]
    for v in outputs:
        deps = " ".join(str(index[d]) for d in v.depends_on)
        lines.append(f'      <Unknown index="{index[v.name]}" dependencies="{deps}"/>')
    lines += ["    </Outputs>", "    <InitialUnknowns>"]
    for v in outputs:
        deps = " ".join(str(index[d]) for d in v.depends_on)
        lines.append(f'      <Unknown index="{index[v.name]}" dependencies="{deps}"/>')
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def build(ident: str, out_dir: Path) -> Path:
    """Compile and zip the C model `ident` into out_dir/<ident>.fmu (linux64 binary)."""
    define, _ = MODELS[ident]
    return build_c_fmu(out_dir, ident, C_SOURCE, model_description(ident), (f"-D{define}",))


def build_all(out_dir: Path) -> dict[str, Path]:
    """Model identifier -> built FMU, for every C model."""
    return {ident: build(ident, out_dir) for ident in MODELS}
