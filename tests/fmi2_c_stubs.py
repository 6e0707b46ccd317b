"""The FMI 2.0 Co-Simulation functions every test C FMU has alike, as C source: the types
platform, the version and debug logging (accepted, ignored), and what they do not support: FMU
state, directional and input/output derivatives, cancelling a step (fmi2Error) and the
asynchronous status queries (fmi2Discard). Appended to each test FMU's own source (tests/harness/
controller_fmus.py, tests/system/cfmu_models.py); needs fmi2Functions.h included before it.
:func:`build_c_fmu` compiles such a source and zips it into an FMU."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

HEADERS = Path(fmpy.__file__).parent / "c-code"

SHARED_FUNCTIONS = r"""
const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char* fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{ (void)c; (void)on; (void)n; (void)cat; return fmi2OK; }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{ (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{ (void)c; (void)s; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{ (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer o[], const fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
    const fmi2Integer o[], fmi2Real v[])
{ (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
#define STATUS(T, N) fmi2Status N(fmi2Component c, const fmi2StatusKind k, T *v) \
{ (void)c; (void)k; (void)v; return fmi2Discard; }
STATUS(fmi2Status, fmi2GetStatus) STATUS(fmi2Real, fmi2GetRealStatus)
STATUS(fmi2Integer, fmi2GetIntegerStatus) STATUS(fmi2Boolean, fmi2GetBooleanStatus)
STATUS(fmi2String, fmi2GetStringStatus)
"""


def build_c_fmu(out_dir: Path, ident: str, source: str, description: str,
                flags: tuple[str, ...] = ()) -> Path:
    """Compile the C ``source`` (``cc -shared -fPIC -O2 -Wall -Werror`` + ``flags``, against the
    FMI 2.0 headers of fmpy, in out_dir/<ident>_build) and zip it with the modelDescription.xml
    text ``description``: out_dir/<ident>.fmu (linux64 binary). RuntimeError if it fails."""
    out_dir = Path(out_dir)
    work = out_dir / f"{ident}_build"
    work.mkdir(parents=True, exist_ok=True)
    src = work / f"{ident}.c"
    src.write_text(source)
    so = work / f"{ident}.so"
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler (cc/gcc) on PATH")
    cmd = [cc, "-shared", "-fPIC", "-O2", "-Wall", "-Werror", *flags, f"-I{HEADERS}",
           "-o", str(so), str(src)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"building {ident} failed: {' '.join(cmd)}\n{proc.stderr}")
    fmu = out_dir / f"{ident}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", description)
        zf.write(so, f"binaries/linux64/{ident}.so")
    return fmu
