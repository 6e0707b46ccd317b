"""The FMUs' native layer: our FMI 2.0 Co-Simulation library, or pythonfmu's stock binary.

``make fmus`` compiles, once, two libraries into ``build/native/`` (with a C compiler, the
Python headers of the building interpreter and the FMI 2.0 headers that ship in fmpy's
``c-code/`` folder) and puts both in every FMU's ``binaries/linux64/``, in place of pythonfmu
0.7.0's ``libpythonfmu-export.so``:

- ``<modelIdentifier>.so``: the loader (``components/native/loader/``, no Python header, no
  Python symbol), which finds or starts CPython at the first fmi2Instantiate
  (``findpython.h``) and loads
- ``foilcosim-fmi2.abi3.so``: the FMI layer (``components/native/*.c``) on the limited API of
  CPython 3.10 (:data:`LIMITED_API`), linked to no libpython, exporting only its
  ``foilcosim_``-prefixed FMI functions (``layer.map``).

Neither records a path of the build machine (no -g; ``-ffile-prefix-map``), so one build runs
in every CPython >= 3.10 and in C hosts (docs/model.md section 11). Without a compiler or the
headers, or with ``python -m foilcosim.fmubuild --layer pythonfmu``, the FMUs keep pythonfmu's
binary; the build prints which one it used.

``make venv`` (``python -m foilcosim.nativebuild``) and ``make fmus`` compile the core's C
kernel (``components/foilsim/_kernel.c``, the CPython extension ``foilsim._kernel``: the plant's
RK4 and the wave sums, :func:`build_plant_kernel`) on the stable ABI into the core package
(``_kernel.abi3.so``), so that the in-process loop and the FMUs (which bundle ``foilsim/``) use
it in any CPython >= 3.10; foilsim cannot be imported without it.

``binaries/win64/`` gets the same pair (:func:`build_win64`), cross-compiled with
``x86_64-w64-mingw32-gcc``: the loader (``components/native/loader/loader.c`` +
``findpython.c`` + ``findpython_win.c``) as ``<modelIdentifier>.dll`` and the layer as
``foilcosim-fmi2.abi3.dll``,
which imports its Python symbols from ``python3.dll`` (the stable-ABI forwarder of every Windows
CPython) and is compiled against a Windows CPython's ``include/`` and ``libs/python3.lib``
(:func:`win64_python`; ``python -m foilcosim.win64kit`` makes them from CPython's source).
Without the cross-compiler or those files the FMUs keep pythonfmu 0.7.0's stock
``pythonfmu-export.dll``, and the build says why.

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
LOADER_SOURCES = NATIVE_SOURCES / "loader"
BUILD_DIR = ROOT / "build" / "native"
LAYER_NAME = "foilcosim-fmi2.abi3.so"
LOADER_NAME = "libfoilcosim-loader.so"
LAYER_MAP = NATIVE_SOURCES / "layer.map"
LOADER_FILES = (LOADER_SOURCES / "loader.c", LOADER_SOURCES / "findpython.c",
                NATIVE_SOURCES / "fileuri.c")
"""The loader's sources common to every platform (beside findpython_posix.c / _win.c);
fileuri.c, which includes no Python header, is compiled into the layer too."""
LIMITED_API = "0x030A0000"
"""The FMI layer's Python C API: the stable ABI of CPython 3.10 (Py_LIMITED_API)."""
CFLAGS = ("-O2", "-std=gnu11", "-Wall", "-Wextra", "-fPIC", "-fvisibility=hidden", "-DNDEBUG",
          f"-ffile-prefix-map={ROOT}=.")
"""No -g: debug information would carry the build machine's paths into the FMUs."""


WIN64_CC = "x86_64-w64-mingw32-gcc"
WIN64_LAYER_NAME = "foilcosim-fmi2.abi3.dll"
WIN64_LOADER_NAME = "foilcosim-loader.dll"
WIN64_KERNEL_NAME = "_kernel.pyd"
"""The core kernel for Windows CPython (any >= 3.10: abi3 extensions are plain ``.pyd``)."""
WIN64_CFLAGS = ("-O2", "-std=gnu11", "-Wall", "-Wextra", "-Werror=implicit-function-declaration",
                "-DNDEBUG", f"-ffile-prefix-map={ROOT}=.")
"""An undeclared function (a POSIX call Windows lacks) fails the build, not the link."""
WIN64_LDFLAGS = ("-shared", "-static-libgcc", "-s", "-Wl,--no-insert-timestamp",
                 "-Wl,--disable-auto-image-base",
                 "-Wl,--no-undefined")
"""Stripped, no link timestamp, a fixed image base (not one hashed from the output path): the
same sources give the same bytes in any folder; libgcc linked in, so the DLLs need only
Windows' own KERNEL32.dll and msvcrt.dll (the layer also python3.dll)."""
PLATFORMS = ("linux64", "win64")
WIN64_PYTHON = ROOT / "build" / "win64-python"
"""Where foilcosim.win64kit writes a Windows CPython's include/ and libs/python3.lib."""


@dataclass(frozen=True)
class NativeLayer:
    """The files an FMU gets in ``binaries/linux64/`` (``files``: ``{model}.so``, the FMU's
    binary: our loader, or pythonfmu's stock library; for ours, the FMI layer it loads) and in
    ``binaries/win64/`` (``win64``: our loader and layer DLLs, or pythonfmu's stock DLL)."""

    name: str  # "foilcosim" (ours) or "pythonfmu" (stock fallback)
    files: tuple[tuple[str, Path], ...]  # (member name, "{model}" for the identifier; file)
    reason: str  # one line: why this layer
    win64: tuple[tuple[str, Path], ...] = ()  # as files; () = pythonfmu's stock DLL
    win64_reason: str = "pythonfmu's stock DLL"

    @property
    def library(self) -> Path:
        """The FMU's binary itself (``binaries/linux64/<modelIdentifier>.so``)."""
        return self.files[0][1]

    @property
    def win64_ours(self) -> bool:
        return bool(self.win64)

    def members(self, model_identifier: str) -> dict[str, Path]:
        win64 = self.win64 or (("{model}.dll", stock_library("win64")),)
        return {f"binaries/{platform}/{name.format(model=model_identifier)}": path
                for platform, files in (("linux64", self.files), ("win64", win64))
                for name, path in files}

    def describe(self) -> str:
        return f"native layer: {self.name} ({self.reason}); win64: {self.win64_reason}"


def stock_library(platform: str = "linux64") -> Path:
    """pythonfmu 0.7.0's binary for ``platform``, as its builder copies it into every FMU."""
    import pythonfmu

    name = {"linux64": "libpythonfmu-export.so", "win64": "pythonfmu-export.dll"}[platform]
    return Path(pythonfmu.__file__).parent / "resources" / "binaries" / platform / name


def sources() -> list[Path]:
    """Every file the linux64 and win64 binaries are compiled from."""
    return (sorted(NATIVE_SOURCES.glob("*.[ch]")) + sorted(LOADER_SOURCES.glob("*.[ch]"))
            + [LAYER_MAP])


def _fmi_headers() -> Path | None:
    try:
        import fmpy
    except ImportError:
        return None
    folder = Path(fmpy.__file__).parent / "c-code"
    return folder if (folder / "fmi2Functions.h").exists() else None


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


def compile_commands(build_dir: Path) -> tuple[dict[str, list[str]] | None, str]:
    """{library name: compiler command} for the loader and the FMI layer, or None and the reason
    they cannot be built here. The loader sees no Python header; the layer is compiled on the
    3.10 stable ABI, exports only its ``foilcosim_``-prefixed FMI functions (``layer.map``) and
    links no libpython (its Python symbols resolve against the interpreter the loader made
    global)."""
    cc, include = _compiler()
    if cc is None:
        return None, include
    fmi = _fmi_headers()
    if fmi is None:
        return None, "no FMI 2.0 headers (fmpy's c-code folder) found"
    loader = [cc, *CFLAGS, "-shared", f"-I{LOADER_SOURCES}", f"-I{NATIVE_SOURCES}", f"-I{fmi}",
              *(str(p) for p in LOADER_FILES), str(LOADER_SOURCES / "findpython_posix.c"),
              "-o", str(build_dir / LOADER_NAME), "-Wl,-z,nodelete", "-Wl,--no-undefined",
              "-ldl", "-lpthread"]
    layer = [cc, *(f for f in CFLAGS if f != "-fvisibility=hidden"), "-shared",
             f"-DPy_LIMITED_API={LIMITED_API}", f"-I{NATIVE_SOURCES}", f"-I{fmi}",
             f"-I{include}", *(str(p) for p in sorted(NATIVE_SOURCES.glob("*.c"))),
             "-o", str(build_dir / LAYER_NAME), f"-Wl,--version-script={LAYER_MAP}",
             "-Wl,-Bsymbolic", "-Wl,-z,nodelete", "-ldl", "-lpthread"]
    return {LOADER_NAME: loader, LAYER_NAME: layer}, f"compiled with {Path(cc).name}"


def _fingerprint(cmds: dict[str, list[str]]) -> str:
    digest = hashlib.sha256("\0".join(a for cmd in cmds.values() for a in cmd).encode())
    for path in sources():
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _ours(build_dir: Path, reason: str) -> NativeLayer:
    return NativeLayer("foilcosim", (("{model}.so", build_dir / LOADER_NAME),
                                     (LAYER_NAME, build_dir / LAYER_NAME)), reason)


def build_library(build_dir: Path = BUILD_DIR) -> NativeLayer:
    """Compile the loader and the layer into ``build_dir`` (only when a source or a command
    changed)."""
    build_dir.mkdir(parents=True, exist_ok=True)
    cmds, reason = compile_commands(build_dir)
    if cmds is None:
        return stock_layer(f"stock binary: {reason}")
    error = _compile(cmds, build_dir, build_dir / (LAYER_NAME + ".sha256"))
    if error:
        return stock_layer(f"stock binary: compiling components/native failed: {error}")
    return _ours(build_dir, reason)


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


def win64_python() -> tuple[Path | None, str]:
    """A Windows CPython's folder with ``include/`` (its ``pyconfig.h``) and
    ``libs/python3.lib``: ``$FOILCOSIM_WIN64_PYTHON`` or :data:`WIN64_PYTHON`; else None and
    why."""
    folder = Path(os.environ.get("FOILCOSIM_WIN64_PYTHON") or WIN64_PYTHON)
    config = folder / "include" / "pyconfig.h"
    if not (config.exists() and (folder / "libs" / "python3.lib").exists()):
        return None, (f"no Windows CPython include/ and libs/python3.lib in {folder} "
                      "(python -m foilcosim.win64kit makes them)")
    if b"MS_WIN64" not in config.read_bytes():
        return None, f"{config} is not a Windows CPython's pyconfig.h"
    return folder, ""


def win64_compile_commands(build_dir: Path) -> tuple[dict[str, list[str]] | None, str]:
    """{DLL name: cross-compiler command} for the win64 loader and, with :func:`win64_python`'s
    files, the win64 layer and the core kernel (``_kernel.pyd``, as ``build_plant_kernel``
    builds ``_kernel.abi3.so``); or None and the reason the loader cannot be built here. Both
    link python3.lib with --no-undefined: a call outside the stable ABI fails the build. (It
    exports all its global functions: on Windows a DLL's exports are reached only through its
    handle, so nothing else in the process can bind to them.)"""
    cc = shutil.which(WIN64_CC)
    if cc is None:
        return None, f"no {WIN64_CC} (Debian: apt-get install gcc-mingw-w64-x86-64)"
    fmi = _fmi_headers()
    if fmi is None:
        return None, "no FMI 2.0 headers (fmpy's c-code folder) found"
    loader = [cc, *WIN64_CFLAGS, f"-I{LOADER_SOURCES}", f"-I{NATIVE_SOURCES}", f"-I{fmi}",
              *(str(p) for p in LOADER_FILES), str(LOADER_SOURCES / "findpython_win.c"),
              "-o", str(build_dir / WIN64_LOADER_NAME), *WIN64_LDFLAGS, "-lpsapi"]
    python, why = win64_python()
    if python is None:
        return {WIN64_LOADER_NAME: loader}, why
    layer = [cc, *WIN64_CFLAGS, "-D__USE_MINGW_ANSI_STDIO=1", f"-DPy_LIMITED_API={LIMITED_API}",
             f"-I{NATIVE_SOURCES}", f"-I{fmi}", f"-I{python / 'include'}",
             *(str(p) for p in sorted(NATIVE_SOURCES.glob("*.c"))),
             "-o", str(build_dir / WIN64_LAYER_NAME), *WIN64_LDFLAGS,
             str(python / "libs" / "python3.lib")]
    source_hash = hashlib.sha256(PLANT_KERNEL_SOURCE.read_bytes()).hexdigest()
    kernel = [cc, *(f for f in PLANT_KERNEL_CFLAGS if f not in ("-fPIC", "-fvisibility=hidden")),
              "-Werror=implicit-function-declaration", f"-DPy_LIMITED_API={LIMITED_API}",
              f'-DKERNEL_SOURCE_SHA256="{source_hash}"', f"-I{python / 'include'}",
              str(PLANT_KERNEL_SOURCE), "-o", str(build_dir / WIN64_KERNEL_NAME),
              *WIN64_LDFLAGS, str(python / "libs" / "python3.lib")]
    return ({WIN64_LOADER_NAME: loader, WIN64_LAYER_NAME: layer, WIN64_KERNEL_NAME: kernel},
            f"cross-compiled with {WIN64_CC} against {python.name}/include (stable ABI)")


def build_win64(build_dir: Path = BUILD_DIR / "win64") -> tuple[tuple[tuple[str, Path], ...], str]:
    """Cross-compile the win64 loader, layer and kernel into ``build_dir`` (only when a source
    or the command changed); (the FMU's win64 files, reason) when all three exist, the kernel
    then copied to ``components/foilsim/_kernel.pyd`` (bundled with the core, like
    ``_kernel.abi3.so``); else ((), one line: why the FMUs keep pythonfmu's stock DLL), and no
    ``_kernel.pyd`` stays in the core. The loader alone is ``build_dir/foilcosim-loader.dll``
    (tests/hosts/test_win64.py runs it under wine)."""
    core_kernel = PLANT_KERNEL_SOURCE.with_name(WIN64_KERNEL_NAME)
    cmds, reason = win64_compile_commands(build_dir)
    if cmds is None:
        core_kernel.unlink(missing_ok=True)
        return (), f"pythonfmu's stock DLL: {reason}"
    build_dir.mkdir(parents=True, exist_ok=True)
    for name, cmd in cmds.items():  # the loader stays built when the layer fails
        error = _compile({name: cmd}, build_dir, build_dir / (name + ".sha256"))
        if error:
            core_kernel.unlink(missing_ok=True)
            return (), f"pythonfmu's stock DLL: cross-compiling {name} failed: {error}"
    if WIN64_LAYER_NAME not in cmds:
        core_kernel.unlink(missing_ok=True)
        return (), f"pythonfmu's stock DLL (our loader builds, not the layer: {reason})"
    built = (build_dir / WIN64_KERNEL_NAME).read_bytes()
    if not core_kernel.exists() or core_kernel.read_bytes() != built:  # mtime: FMUs' staleness
        partial = core_kernel.with_name(core_kernel.name + ".partial")
        partial.write_bytes(built)
        os.replace(partial, core_kernel)
    return (("{model}.dll", build_dir / WIN64_LOADER_NAME),
            (WIN64_LAYER_NAME, build_dir / WIN64_LAYER_NAME)), f"foilcosim ({reason})"


def _compile(cmds: dict[str, list[str]], build_dir: Path, stamp: Path) -> str:
    """Run cmds into build_dir unless their fingerprint is stamp's: "" or the first error."""
    fingerprint = _fingerprint(cmds)
    if (all((build_dir / n).exists() for n in cmds) and stamp.exists()
            and stamp.read_text() == fingerprint):
        return ""
    with tempfile.TemporaryDirectory(dir=build_dir) as tmp:
        for name, cmd in cmds.items():
            partial = Path(tmp) / name
            proc = subprocess.run([str(partial) if a == str(build_dir / name) else a
                                   for a in cmd], capture_output=True, text=True)
            if proc.returncode != 0:
                lines = proc.stderr.strip().splitlines() or ["?"]
                return next((line for line in lines if "error" in line), lines[0])
        for name in cmds:  # atomic: parallel builds never see a partial file
            os.replace(Path(tmp) / name, build_dir / name)
    stamp.write_text(fingerprint)
    return ""


@functools.lru_cache(maxsize=1)
def selected_layer() -> NativeLayer:
    """Our layer where it can be built, else pythonfmu's (``make fmus``'s default; the stock
    binary on request: ``python -m foilcosim.fmubuild --layer pythonfmu``); win64 likewise."""
    linux = build_library()
    if linux.name != "foilcosim":
        return linux
    win64, reason = build_win64()
    return NativeLayer(linux.name, linux.files, linux.reason, win64, reason)


def stock_layer(reason: str) -> NativeLayer:
    """pythonfmu 0.7.0's stock binary as the FMUs' native layer."""
    return NativeLayer("pythonfmu", (("{model}.so", stock_library()),), reason)


def _native(name: str) -> bool:
    return any(name.startswith(f"binaries/{platform}/") for platform in PLATFORMS)


def has_layer(fmu: Path, model_identifier: str, layer: NativeLayer) -> bool:
    """True when the FMU's linux64 and win64 files are exactly ``layer``'s, byte for byte."""
    wanted = layer.members(model_identifier)
    try:
        with zipfile.ZipFile(fmu) as archive:
            present = {n for n in archive.namelist() if _native(n)}
            return present == set(wanted) and all(
                archive.read(member) == path.read_bytes() for member, path in wanted.items())
    except (OSError, KeyError, zipfile.BadZipFile):
        return False


def install(fmu: Path, model_identifier: str, layer: NativeLayer) -> None:
    """Rewrite ``fmu`` with ``layer``'s files as its linux64 and win64 binaries (other members
    unchanged)."""
    if has_layer(fmu, model_identifier, layer):
        return
    wanted = layer.members(model_identifier)
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        date_time = src.getinfo(f"binaries/linux64/{model_identifier}.so").date_time
        for info in src.infolist():
            if not _native(info.filename):
                dst.writestr(info, src.read(info.filename))
        for member, path in wanted.items():
            info = zipfile.ZipInfo(member, date_time=date_time)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o755 << 16  # executable, as extracted by hosts that honour modes
            dst.writestr(info, path.read_bytes())
    os.replace(partial, fmu)


if __name__ == "__main__":
    sys.exit(main_kernel())
