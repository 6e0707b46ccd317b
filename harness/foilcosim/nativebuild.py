"""The FMUs' native layer: our FMI 2.0 Co-Simulation library, or pythonfmu's stock binary.

``make fmus`` compiles ``components/native/*.c`` once into ``build/native/libfoilcosim-fmi2.so``
(with a C compiler, the Python headers of the building interpreter and the FMI 2.0 headers that
ship in fmpy's ``c-code/`` folder) and puts it in every FMU as
``binaries/linux64/<modelIdentifier>.so``, in place of pythonfmu 0.7.0's
``libpythonfmu-export.so``. Without a compiler or the headers, or with ``python -m
foilcosim.fmubuild --layer pythonfmu``, the FMUs keep pythonfmu's binary; the build prints
which one it used.

Our library links the build's libpython (DT_NEEDED on its soname, RUNPATH its folder), so a C
host can ``dlopen`` the FMU without ``LD_PRELOAD``. It records two paths of the building
interpreter for C hosts (docs/model.md section 11): the Python prefix (default PYTHONHOME) and
its ``site-packages`` (added to ``sys.path`` with ``site.addsitedir``, after PYTHONPATH and
``$VIRTUAL_ENV``'s site-packages).

Every file of the layer but ``pyhost_start.c`` (the interpreter start, PyConfig) uses only
the limited API of CPython 3.10 (``-DPy_LIMITED_API=0x030A0000``, :data:`LIMITED_API`).

``make venv`` (``python -m foilcosim.nativebuild``) and ``make fmus`` compile the core's C
kernel (``components/foilsim/_kernel.c``, the CPython extension ``foilsim._kernel``: the plant's
RK4 and the wave sums, :func:`build_plant_kernel`) on the stable ABI into the core package
(``_kernel.abi3.so``), so that the in-process loop and the FMUs (which bundle ``foilsim/``) use
it in any CPython >= 3.10; foilsim cannot be imported without it.

It also builds, on first use, the master's round of FMI calls
(``components/native/round/gsround.c`` -> ``build/native/libfoilcosim-round.so``, plain C, no
Python; foilcosim.master.fmiround), which is no part of any FMU; the master has no other round.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NATIVE_SOURCES = ROOT / "components" / "native"
BUILD_DIR = ROOT / "build" / "native"
LIBRARY_NAME = "libfoilcosim-fmi2.so"
CFLAGS = ("-O2", "-g", "-std=gnu11", "-Wall", "-Wextra", "-fPIC", "-fvisibility=hidden")
LIMITED_API = "0x030A0000"
"""Py_LIMITED_API of the layer and the plant kernel: the stable ABI of CPython 3.10."""


@dataclass(frozen=True)
class NativeLayer:
    """The library an FMU gets as ``binaries/linux64/<modelIdentifier>.so``."""

    name: str  # "foilcosim" (ours) or "pythonfmu" (stock fallback)
    library: Path
    reason: str  # one line: why this layer

    def describe(self) -> str:
        return f"native layer: {self.name} ({self.reason})"


def stock_library() -> Path:
    """pythonfmu 0.7.0's binary, as its builder copies it into every FMU."""
    import pythonfmu

    return Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"


def sources() -> list[Path]:
    return sorted(NATIVE_SOURCES.glob("*.c")) + sorted(NATIVE_SOURCES.glob("*.h"))


def _fmi_headers() -> Path | None:
    try:
        import fmpy
    except ImportError:
        return None
    folder = Path(fmpy.__file__).parent / "c-code"
    return folder if (folder / "fmi2Functions.h").exists() else None


def _libpython() -> Path | None:
    """The shared libpython of this interpreter (None for a static-only build)."""
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and ".so" in name and (Path(libdir) / name).exists():
            return Path(libdir) / name
    return None


def recorded_python() -> tuple[str, str, Path | None]:
    """What our layer records of the building interpreter: (the Python prefix, the default
    PYTHONHOME of a C host; its ``site-packages``; the libpython it links, None if static)."""
    return sys.base_prefix, sysconfig.get_paths()["purelib"], _libpython()


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _compiler():
    """(cc, Python include folder), or (None, the reason nothing can be compiled here)."""
    if sys.platform != "linux":
        return None, f"platform {sys.platform}: only linux64 is built"
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return None, "no C compiler (cc/gcc) found"
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").exists():
        return None, f"no Python headers ({include}/Python.h missing)"
    return cc, include


def compile_command(output: Path) -> tuple[list[str] | None, str]:
    """The compiler command for ``output``, or None and the reason it cannot be built here."""
    cc, include = _compiler()
    if cc is None:
        return None, include
    fmi = _fmi_headers()
    if fmi is None:
        return None, "no FMI 2.0 headers (fmpy's c-code folder) found"
    home, site_packages, libpython = recorded_python()
    if libpython is None:
        return None, "this Python has no shared libpython to link against"
    cmd = [
        cc, *CFLAGS, "-shared", f"-I{NATIVE_SOURCES}", f"-I{fmi}", f"-I{include}",
        f"-DPy_LIMITED_API={LIMITED_API}",  # pyhost_start.c alone undefines it (PyConfig)
        f"-DFOIL_PYTHON_HOME={_c_string(home)}",
        f"-DFOIL_SITE_PACKAGES={_c_string(site_packages)}",
        *(str(p) for p in sorted(NATIVE_SOURCES.glob("*.c"))),
        "-o", str(output), str(libpython), f"-Wl,-rpath,{libpython.parent}",
        "-Wl,-z,nodelete", "-Wl,--no-undefined", "-ldl", "-lpthread",
    ]
    return cmd, f"compiled with {Path(cc).name}, links {libpython.name} from {libpython.parent}"


def _fingerprint(cmd: list[str]) -> str:
    digest = hashlib.sha256("\0".join(cmd).encode())
    for path in sources():
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def build_library(build_dir: Path = BUILD_DIR) -> NativeLayer:
    """Compile our layer into ``build_dir`` (only when its sources or command changed)."""
    build_dir.mkdir(parents=True, exist_ok=True)
    library = build_dir / LIBRARY_NAME
    cmd, reason = compile_command(library)
    if cmd is None:
        return NativeLayer("pythonfmu", stock_library(), f"stock binary: {reason}")
    stamp = build_dir / (LIBRARY_NAME + ".sha256")
    fingerprint = _fingerprint(cmd)
    if library.exists() and stamp.exists() and stamp.read_text() == fingerprint:
        return NativeLayer("foilcosim", library, reason)
    with tempfile.TemporaryDirectory(dir=build_dir) as tmp:
        partial = Path(tmp) / LIBRARY_NAME
        tmp_cmd = [str(partial) if arg == str(library) else arg for arg in cmd]
        proc = subprocess.run(tmp_cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            first = (proc.stderr.strip().splitlines() or ["?"])[0]
            return NativeLayer("pythonfmu", stock_library(),
                               f"stock binary: compiling components/native failed: {first}")
        os.replace(partial, library)  # atomic: parallel builds never see a partial file
    stamp.write_text(fingerprint)
    return NativeLayer("foilcosim", library, reason)


ROUND_SOURCE = NATIVE_SOURCES / "round" / "gsround.c"
ROUND_LIBRARY = "libfoilcosim-round.so"


ROUND_CFLAGS = (*CFLAGS, "-ffp-contract=off", "-fno-fast-math")
"""No fused multiply-add: a connection's factor x + offset rounds twice, in the stated order."""


def build_round_library(build_dir: Path = BUILD_DIR) -> tuple[Path | None, str]:
    """Compile the master's round (``components/native/round/gsround.c``, plain C, no Python)
    into ``build_dir`` (only when it changed); (library, "") or (None, reason).

    Used by foilcosim.master.fmiround; not part of any FMU."""
    if sys.platform != "linux":
        return None, f"platform {sys.platform}"
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return None, "no C compiler (cc/gcc) found"
    library = build_dir / ROUND_LIBRARY
    cmd = [cc, *ROUND_CFLAGS, "-shared", str(ROUND_SOURCE), "-o", str(library)]
    digest = hashlib.sha256("\0".join(cmd).encode() + ROUND_SOURCE.read_bytes()).hexdigest()
    stamp = build_dir / (ROUND_LIBRARY + ".sha256")
    try:
        if library.exists() and stamp.exists() and stamp.read_text() == digest:
            return library, ""
        build_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=build_dir) as tmp:
            partial = Path(tmp) / ROUND_LIBRARY
            proc = subprocess.run([str(partial) if a == str(library) else a for a in cmd],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                return None, (proc.stderr.strip().splitlines() or ["compiler failed"])[0]
            os.replace(partial, library)  # atomic: parallel builds never see a partial file
        stamp.write_text(digest)
    except OSError as exc:  # a read-only checkout: the master reports it
        return None, f"cannot build in {build_dir}: {exc}"
    return library, ""


PLANT_KERNEL_SOURCE = ROOT / "components" / "foilsim" / "_kernel.c"
PLANT_KERNEL_CFLAGS = ("-O2", "-std=gnu11", "-Wall", "-Wextra", "-fPIC", "-fvisibility=hidden",
                       "-ffp-contract=off", "-fno-fast-math", "-fno-builtin-sin",
                       "-fno-builtin-cos")
"""IEEE double arithmetic in the source's order: no fused multiply-add (-ffp-contract=off), no
reassociation (no -ffast-math), sin/cos from the C library as Python's math calls them."""


def plant_kernel_path() -> Path:
    """Where the core's C kernel goes: ``components/foilsim/_kernel.abi3.so`` (built on the
    stable ABI of CPython 3.10, imported by every CPython >= 3.10), inside the core package, so
    that the FMUs (which bundle ``foilsim/``) carry it."""
    return PLANT_KERNEL_SOURCE.with_name("_kernel.abi3.so")


def _remove_other_kernels(module: Path) -> None:
    """Delete other builds of the kernel next to ``module`` (``_kernel.cpython-3XX-....so``):
    the import system prefers a version-tagged file to ``.abi3.so``, and the FMUs would bundle
    it too."""
    for other in module.parent.glob("_kernel.*.so"):
        if other != module:
            other.unlink(missing_ok=True)


def plant_kernel_command(output: Path) -> tuple[list[str] | None, str]:
    """The compiler command of the core's C kernel into ``output``, or None and the reason it
    cannot be built here."""
    cc, include = _compiler()
    if cc is None:
        return None, include
    source_hash = hashlib.sha256(PLANT_KERNEL_SOURCE.read_bytes()).hexdigest()
    return [cc, *PLANT_KERNEL_CFLAGS, f"-DPy_LIMITED_API={LIMITED_API}",
            f'-DKERNEL_SOURCE_SHA256="{source_hash}"', "-shared", f"-I{include}",
            str(PLANT_KERNEL_SOURCE), "-o", str(output), "-lm"], ""


def build_plant_kernel() -> tuple[Path | None, str]:
    """Compile the core's C kernel (``components/foilsim/_kernel.c``, the CPython extension
    module ``foilsim._kernel``: the plant's RK4 and the wave sums) on the stable ABI
    (``Py_LIMITED_API`` 3.10, with this interpreter's headers), only when its source or command
    changed; (module, reason) or (None, reason). The module records the sha256 of its source
    (``SOURCE_SHA256``), which ``foilsim.kernel`` checks at import."""
    module = plant_kernel_path()
    cmd, reason = plant_kernel_command(module)
    if cmd is None:
        return None, reason
    cc = cmd[0]
    digest = hashlib.sha256("\0".join(cmd).encode()).hexdigest()
    stamp = BUILD_DIR / (module.name + ".sha256")
    try:
        _remove_other_kernels(module)
        if module.exists() and stamp.exists() and stamp.read_text() == digest:
            return module, f"up to date ({Path(cc).name})"
        BUILD_DIR.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=BUILD_DIR) as tmp:
            partial = Path(tmp) / module.name
            proc = subprocess.run([str(partial) if a == str(module) else a for a in cmd],
                                  capture_output=True, text=True)
            if proc.returncode != 0:  # no stale kernel of an older source stays behind
                module.unlink(missing_ok=True)
                stamp.unlink(missing_ok=True)
                return None, (proc.stderr.strip().splitlines() or ["compiler failed"])[0]
            os.replace(partial, module)  # atomic: a running process keeps the old inode
        stamp.write_text(digest)
    except OSError as exc:
        return None, f"cannot build {module}: {exc}"
    return module, f"compiled with {Path(cc).name}"


def main_kernel(argv=None) -> int:
    """``python -m foilcosim.nativebuild``: build the core's C kernel (``make venv`` runs it);
    exit 1 with the reason when it cannot be built (foilsim needs it)."""
    module, reason = build_plant_kernel()
    if module is None:
        print(f"foilsim._kernel NOT built: {reason}", file=sys.stderr)
        return 1
    print(f"foilsim._kernel: {module} ({reason})")
    return 0


@functools.lru_cache(maxsize=1)
def selected_layer() -> NativeLayer:
    """Our layer where it can be built, else pythonfmu's (``make fmus``'s default; the stock
    binary on request: ``python -m foilcosim.fmubuild --layer pythonfmu``)."""
    return build_library()


def stock_layer(reason: str) -> NativeLayer:
    """pythonfmu 0.7.0's stock binary as the FMUs' native layer."""
    return NativeLayer("pythonfmu", stock_library(), reason)


def _member(model_identifier: str) -> str:
    return f"binaries/linux64/{model_identifier}.so"


def has_layer(fmu: Path, model_identifier: str, layer: NativeLayer) -> bool:
    """True when the FMU's linux64 binary is byte-for-byte ``layer.library``."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            member = archive.read(_member(model_identifier))
    except (OSError, KeyError, zipfile.BadZipFile):
        return False
    return member == layer.library.read_bytes()


def install(fmu: Path, model_identifier: str, layer: NativeLayer) -> None:
    """Rewrite ``fmu`` with ``layer.library`` as its linux64 binary (other members unchanged)."""
    if has_layer(fmu, model_identifier, layer):
        return
    member = _member(model_identifier)
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename != member:
                dst.writestr(info, src.read(info.filename))
        info = zipfile.ZipInfo(member, date_time=src.getinfo(member).date_time)
        info.compress_type = zipfile.ZIP_DEFLATED
        info.external_attr = 0o755 << 16  # executable, as extracted by hosts that honour modes
        dst.writestr(info, layer.library.read_bytes())
    os.replace(partial, fmu)


if __name__ == "__main__":
    sys.exit(main_kernel())
