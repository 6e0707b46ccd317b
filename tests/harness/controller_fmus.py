"""Third-party controller FMUs built in the tests: one in C, one with stock pythonfmu.

``CPdController`` (C, against the FMI 2.0 headers fmpy ships in ``fmpy/c-code``, zipped with a
modelDescription written here): a state feedback on the heave and pitch errors,

    [cmd_fore, cmd_aft] = G [z - z_ref, theta - theta_ref, z_dot, theta_dot]

with the 2 x 4 gain G of :data:`GAINS`, computed outside the FMU's arithmetic and fixed here:
G = -B^-1 (F + [Kp Kd]), the feedback-linearising PD on the nominal linear model
(``foilsim.plant.linearize``: y_ddot = F s + B u for y = (z, theta), s = the four states), with
Kp = 25 1/s2 and Kd = 10 1/s on both channels (all four closed-loop poles at -5 1/s). The
commands are computed in doStep from the inputs set before it (no direct feedthrough), as our
controllers do. Variants for the refusal tests: without ``cmd_aft``, with ``cmd_fore`` as an
input, with ``z`` declared in rad, with the commands in deg (convertible).

``PyPdController`` (stock pythonfmu, ``pythonfmu build``, not our fmu_base): the same law in a
30-line Fmi2Slave.
"""

from __future__ import annotations

import subprocess
import sys
import uuid
from pathlib import Path

from fmi2_c_stubs import SHARED_FUNCTIONS, build_c_fmu

GAINS = ((0.070194, -6.522914, -0.006129, -0.361778),
         (0.33461, -2.835357, 0.067657, -0.242741))
INPUTS = (("z", "m"), ("theta", "rad"), ("z_dot", "m/s"), ("theta_dot", "rad/s"),
          ("z_ref", "m"), ("theta_ref", "rad"))

C_SOURCE = r"""
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

/* value references: inputs 0-5 (z, theta, z_dot, theta_dot, z_ref, theta_ref), outputs 6-7
   (cmd_fore, cmd_aft), parameters 8-15 (the gain G row by row) */
#define NV 16
typedef struct { double r[NV]; } Model;
static const double G0[8] = { GAINS };

static void law(Model *m) {
    double s[4] = {m->r[0] - m->r[4], m->r[1] - m->r[5], m->r[2], m->r[3]};
    for (int i = 0; i < 2; i++) {
        double u = 0.0;
        for (int j = 0; j < 4; j++) u += m->r[8 + 4 * i + j] * s[j];
        m->r[6 + i] = u * SCALE;
    }
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)name; (void)guid; (void)location; (void)cb; (void)visible; (void)loggingOn;
    if (type != fmi2CoSimulation) return NULL;
    Model *m = (Model *)calloc(1, sizeof(Model));
    if (m) memcpy(m->r + 8, G0, sizeof G0);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real t0,
                               fmi2Boolean d, fmi2Real e)
{ (void)c; (void)a; (void)b; (void)t0; (void)d; (void)e; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { law((Model *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) { if (vr[k] >= NV) return fmi2Error;
                                     v[k] = ((Model *)c)->r[vr[k]]; }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) { if (vr[k] >= NV) return fmi2Error;
                                     ((Model *)c)->r[vr[k]] = v[k]; }
    return fmi2OK;
}
#define NONE(T, N) fmi2Status N(fmi2Component c, const fmi2ValueReference vr[], size_t n, T v) \
{ (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
NONE(fmi2Integer *, fmi2GetInteger) NONE(fmi2Boolean *, fmi2GetBoolean)
NONE(fmi2String *, fmi2GetString) NONE(const fmi2Integer *, fmi2SetInteger)
NONE(const fmi2Boolean *, fmi2SetBoolean) NONE(const fmi2String *, fmi2SetString)
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{ (void)t; (void)noSetPrior; if (!(h > 0)) return fmi2Error; law((Model *)c); return fmi2OK; }
""" + SHARED_FUNCTIONS


def model_description(ident: str, variant: str = "") -> str:
    """The modelDescription.xml of the C controller; ``variant``: 'no_cmd_aft',
    'cmd_fore_input', 'z_in_rad' (a unit mismatch), 'deg' (commands in deg) or ''."""
    cmd_unit = "deg" if variant == "deg" else "rad"
    variables = [(n, "input", "rad" if (variant == "z_in_rad" and n == "z") else u, "0.0")
                 for n, u in INPUTS]
    variables += [("cmd_fore", "input" if variant == "cmd_fore_input" else "output", cmd_unit,
                   "0.0" if variant == "cmd_fore_input" else None),
                  ("cmd_aft", "output", cmd_unit, None)]
    variables += [(f"g{i}{j}", "parameter", None, repr(GAINS[i][j]))
                  for i in range(2) for j in range(4)]
    if variant == "no_cmd_aft":
        variables = [v if v[0] != "cmd_aft" else ("unused", "local", None, None)
                     for v in variables]
    units = sorted({v[2] for v in variables if v[2]})
    base = {"m": 'm="1"', "rad": 'rad="1"', "m/s": 'm="1" s="-1"', "rad/s": 'rad="1" s="-1"',
            "deg": 'rad="1" factor="0.017453292519943295"'}
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{ident}" '
        f'guid="{{{uuid.uuid5(uuid.NAMESPACE_URL, "foilcosim-tests/" + ident + variant)}}}" '
        'generationTool="foilcosim tests (C)" variableNamingConvention="flat" '
        'numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier="{ident}" canHandleVariableCommunicationStepSize='
        '"true"/>',
        "  <UnitDefinitions>",
        *[f'    <Unit name="{u}"><BaseUnit {base[u]}/></Unit>' for u in units],
        "  </UnitDefinitions>",
        "  <ModelVariables>",
    ]
    outputs = []
    for vr, (name, causality, unit, start) in enumerate(variables):
        variability = {"parameter": "fixed", "local": "continuous"}.get(causality, "continuous")
        attrs = ([f'unit="{unit}"'] if unit else []) + (
            [f'start="{start}"'] if start is not None else [])
        initial = ' initial="calculated"' if causality == "output" else ""
        if causality == "output":
            outputs.append(vr + 1)
        lines.append(f'    <ScalarVariable name="{name}" valueReference="{vr}" causality='
                     f'"{causality}" variability="{variability}"{initial}><Real '
                     f'{" ".join(attrs)}/></ScalarVariable>')
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>",
              *[f'      <Unknown index="{i}" dependencies=""/>' for i in outputs],
              "    </Outputs>", "    <InitialUnknowns>",
              *[f'      <Unknown index="{i}" dependencies=""/>' for i in outputs],
              "    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def build_c_controller(out_dir: Path, ident: str = "CPdController", variant: str = "") -> Path:
    """Compile the C controller and zip it with its modelDescription: out_dir/<ident>.fmu."""
    gains = ", ".join(repr(g) for row in GAINS for g in row)
    scale = "57.29577951308232" if variant == "deg" else "1.0"  # rad -> deg for 'deg'
    source = C_SOURCE.replace(" GAINS ", gains).replace("SCALE", scale)
    return build_c_fmu(out_dir, ident, source, model_description(ident, variant),
                       ("-ffp-contract=off",))


PY_SOURCE = '''"""A third-party controller (stock pythonfmu): state feedback on heave and pitch."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

GAINS = {gains!r}


class PyPdController(Fmi2Slave):
    """[cmd_fore, cmd_aft] = G [z - z_ref, theta - theta_ref, z_dot, theta_dot] [rad]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.z = self.theta = self.z_dot = self.theta_dot = 0.0
        self.z_ref = self.theta_ref = 0.0
        self.cmd_fore = self.cmd_aft = 0.0
        for name in ("z", "theta", "z_dot", "theta_dot", "z_ref", "theta_ref"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("cmd_fore", "cmd_aft"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        s = (self.z - self.z_ref, self.theta - self.theta_ref, self.z_dot, self.theta_dot)
        self.cmd_fore = sum(g * x for g, x in zip(GAINS[0], s))
        self.cmd_aft = sum(g * x for g, x in zip(GAINS[1], s))
        return True
'''


def build_pythonfmu_controller(out_dir: Path) -> Path:
    """``pythonfmu build`` of :data:`PY_SOURCE` (stock pythonfmu): out_dir/PyPdController.fmu."""
    out_dir = Path(out_dir)
    script = out_dir / "py_pd_controller.py"
    script.write_text(PY_SOURCE.format(gains=GAINS))
    cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "--no-external-tool",
           "-d", str(out_dir)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    fmu = out_dir / "PyPdController.fmu"
    if proc.returncode != 0 or not fmu.is_file():
        raise RuntimeError(f"pythonfmu build failed:\n{proc.stdout}\n{proc.stderr}")
    return fmu
