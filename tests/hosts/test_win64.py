"""The win64 loader (components/native/loader: loader.c, findpython.c, findpython_win.c), wine.

What runs: the loader DLL as ``nativebuild.build_win64`` cross-compiles it, loaded by a small
Windows FMI host (``win64/win64_host.c``, cross-compiled here) in a fresh wine prefix. No
Windows CPython can be had here, so the Python side is test doubles (``win64/fake_*.c``): a
``python.exe`` that answers the loader's question, a ``python312.dll`` with the five embedding
calls the loader makes, an empty ``python3.dll`` and a ``foilcosim-fmi2.abi3.dll`` with the
prefixed FMI functions. So these tests show the loader's search (each place, its order, its
refusals and messages), its CreateProcess/pipe question, its DLL loading and its forwarding;
they show nothing about a real CPython on Windows. The real FMI layer DLL (when
``build_win64`` can make it) is checked for what it imports (python3.dll, no other Python) and
exports (every function the loader resolves), and run under wine only up to its first Python
call (its binding, the model's name, the resources' Windows path). The core kernel for
Windows (``foilsim/_kernel.pyd``) is checked for what it imports and exports and that the FMUs
bundle it; it is never imported here. Also shown: pythonfmu's stock DLL, which the FMUs carry
in ``binaries/win64`` when our pair is not built, does not even load where no ``python3.dll``
is on the DLL search path.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from foilcosim.nativebuild import (
    BUILD_DIR,
    ROOT,
    WIN64_CC,
    WIN64_KERNEL_NAME,
    WIN64_LAYER_NAME,
    WIN64_LOADER_NAME,
    build_win64,
    selected_layer,
    stock_library,
    win64_compile_commands,
)

HERE = Path(__file__).resolve().parent / "win64"
CORE_KERNEL = ROOT / "components" / "foilsim" / WIN64_KERNEL_NAME
WINE = shutil.which("wine")
MINGW = shutil.which(WIN64_CC)
MODEL = "HydrofoilPlant"

pytestmark = [
    pytest.mark.fmu,
    pytest.mark.skipif(MINGW is None, reason=f"no {WIN64_CC} (apt-get install "
                       "gcc-mingw-w64-x86-64)"),
    pytest.mark.skipif(WINE is None, reason="no wine (apt-get install wine64 wine)"),
]


def winpath(path: Path) -> str:
    """The path as a Windows program under wine sees it (Z: is the Unix root)."""
    return "Z:" + str(path).replace("/", "\\")


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict[str, Path]:
    """The loader (nativebuild) and the host and test doubles (cross-compiled here)."""
    import fmpy

    build_win64()
    loader = BUILD_DIR / "win64" / WIN64_LOADER_NAME
    assert loader.exists(), "build_win64 did not cross-compile the loader"
    out = tmp_path_factory.mktemp("win64")
    fakes = out / "python"
    fakes.mkdir()
    fmi = Path(fmpy.__file__).parent / "c-code"
    targets = {
        "host": (out / "win64_host.exe", ["win64_host.c", f"-I{fmi}"]),
        "python": (fakes / "python.exe", ["fake_python.c"]),
        "pythondll": (fakes / "python312.dll", ["-shared", "fake_pythondll.c"]),
        "layer": (out / WIN64_LAYER_NAME, ["-shared", "fake_layer.c"]),
    }
    for exe, args in targets.values():
        subprocess.run([MINGW, "-O1", "-Wall", "-Werror", *args, "-o", str(exe)], cwd=HERE,
                       check=True)
    subprocess.run([MINGW, "-shared", "-x", "c", "-", "-o", str(fakes / "python3.dll")],
                   input="", text=True, check=True)  # the stable-ABI forwarder: just present
    return {"loader": loader, "fakes": fakes, **{k: exe for k, (exe, _) in targets.items()}}


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory):
    """A fresh wine prefix with its wineserver kept running (-p) while the tests use it, so
    that each host run does not start one; the server is ended (-k) and the prefix (some
    hundred MB) removed afterwards."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("FOILCOSIM_PYTHON", "DISPLAY", "WINEPATH", "PYTHONPATH", "VIRTUAL_ENV")}
    prefix = tmp_path_factory.mktemp("wineprefix")
    env.update(WINEPREFIX=str(prefix), WINEDEBUG="-all")
    wineserver = shutil.which("wineserver") or "wineserver"
    subprocess.run([wineserver, "-p"], env=env, check=True, timeout=60)
    try:
        subprocess.run([WINE, "cmd", "/c", "exit"], env=env, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, timeout=120)  # its daemons keep no pipe
        yield env
    finally:
        subprocess.run([wineserver, "-k"], env=env, timeout=60)
        shutil.rmtree(prefix, ignore_errors=True)


def unzipped(folder: Path, built, layer: bool = True) -> Path:
    """An FMU's folder as a host extracts it: our loader as binaries/win64/MODEL.dll, beside it
    the (stand-in) layer, and resources/."""
    binaries = folder / "binaries" / "win64"
    binaries.mkdir(parents=True)
    (folder / "resources").mkdir()
    shutil.copy(built["loader"], binaries / f"{MODEL}.dll")
    if layer:
        shutil.copy(built["layer"], binaries / WIN64_LAYER_NAME)
    return folder


def run_host(built, wine_env, folder: Path, scenario: str, *extra: str, dll: Path | None = None,
             **env: str) -> subprocess.CompletedProcess:
    dll = dll or folder / "binaries" / "win64" / f"{MODEL}.dll"
    uri = "file:///" + winpath(folder / "resources").replace("\\", "/")
    return subprocess.run([WINE, str(built["host"]), winpath(dll), uri, scenario, *extra],
                          capture_output=True, text=True, env={**wine_env, **env}, timeout=120)


def pe_tables(dll: Path) -> tuple[set[str], set[str]]:
    """(the DLLs it imports, the names it exports), from objdump -p."""
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    if objdump is None:
        pytest.skip("no x86_64-w64-mingw32-objdump")
    dump = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True,
                          check=True).stdout
    imports = {line.split(":", 1)[1].strip() for line in dump.splitlines()
               if "DLL Name:" in line}
    table = dump[dump.index("[Ordinal/Name Pointer] Table"):].split("\n\n")[0]
    return imports, {line.split("]")[-1].strip() for line in table.splitlines()[1:]}


def test_loader_imports_only_windows_dlls_exports_fmi2_and_names_no_build_path(built):
    imports, names = pe_tables(built["loader"])
    assert imports == {"KERNEL32.dll", "msvcrt.dll"}, imports
    assert "fmi2Instantiate" in names and "fmi2DoStep" in names and "fmi2GetVersion" in names
    assert not [n for n in names if not n.startswith(("fmi2", "foilcosim_native_layer",
                                                       "foilcosim_check_python"))], names
    data = built["loader"].read_bytes()
    assert str(ROOT).encode() not in data and b"python3" in data


def test_layer_imports_python3_dll_and_exports_what_the_loader_resolves(built):
    files, reason = build_win64()
    if not files:
        pytest.skip(reason)
    layer = dict(files)[WIN64_LAYER_NAME]
    imports, names = pe_tables(layer)
    assert imports == {"KERNEL32.dll", "msvcrt.dll", "python3.dll"}, imports
    _, loader_names = pe_tables(built["loader"])
    wanted = {f"foilcosim_{n}" for n in loader_names
              if n.startswith("fmi2") and n not in ("fmi2GetVersion", "fmi2GetTypesPlatform")}
    # the 34 functions of FMI 2.0 Co-Simulation but the two the loader answers itself
    assert len(wanted) == 32 and wanted | {"foilcosim_layer_bind"} <= names, wanted - names
    assert str(ROOT).encode() not in layer.read_bytes()
    kernel_imports, kernel_names = pe_tables(CORE_KERNEL)
    assert kernel_imports == {"KERNEL32.dll", "msvcrt.dll", "python3.dll"}, kernel_imports
    assert kernel_names == {"PyInit__kernel"}, kernel_names


def test_the_real_layer_is_bound_and_reads_its_resources_by_their_windows_path(
        built, wine_env, tmp_path):
    """Our layer DLL beside the loader, the stand-in Python found: the loader loads the layer and
    binds it, and the layer's fmi2Instantiate derives the model from the DLL's name and decodes
    the file URI with its drive letter, then stops at the missing resources/slavemodule.txt,
    before its first Python call. (Wine lets the layer load with the empty stand-in
    python3.dll, giving its Python imports stubs; Windows would refuse that load.)"""
    files, reason = build_win64()
    if not files:
        pytest.skip(reason)
    folder = unzipped(tmp_path, built, layer=False)
    shutil.copy(dict(files)[WIN64_LAYER_NAME], folder / "binaries" / "win64" / WIN64_LAYER_NAME)
    proc = run_host(built, wine_env, folder, "instantiate",
                    FOILCOSIM_PYTHON=winpath(built["python"]))
    assert proc.returncode == 3, proc.stdout
    resources = winpath(folder / "resources").replace("\\", "/")
    assert (f"{MODEL}: fmi2Instantiate: cannot read {resources}/slavemodule.txt"
            in proc.stdout), proc.stdout


def test_fmus_carry_the_win64_pair_and_kernel_or_the_stock_dll(fmu_dir):
    layer = selected_layer()
    with zipfile.ZipFile(fmu_dir / f"{MODEL}.fmu") as fmu:
        win64 = {n for n in fmu.namelist() if n.startswith("binaries/win64/")}
        kernels = [n for n in fmu.namelist() if n.endswith(f"/foilsim/{WIN64_KERNEL_NAME}")]
        if layer.win64:
            assert win64 == {f"binaries/win64/{MODEL}.dll", f"binaries/win64/{WIN64_LAYER_NAME}"}
            assert fmu.read(f"binaries/win64/{MODEL}.dll") == built_loader().read_bytes()
            assert len(kernels) == 1 and fmu.read(kernels[0]) == CORE_KERNEL.read_bytes()
        else:
            assert win64 == {f"binaries/win64/{MODEL}.dll"}, (win64, layer.win64_reason)
            assert fmu.read(f"binaries/win64/{MODEL}.dll") == stock_library("win64").read_bytes()
            assert kernels == [], "a Windows kernel without our win64 binaries"


def built_loader() -> Path:
    return BUILD_DIR / "win64" / WIN64_LOADER_NAME


def test_the_dlls_are_the_same_bytes_from_another_folder(built, tmp_path):
    cmds, _ = win64_compile_commands(tmp_path)
    for name, cmd in cmds.items():
        subprocess.run(cmd, check=True)
        assert (tmp_path / name).read_bytes() == (BUILD_DIR / "win64" / name).read_bytes(), name


def test_version_without_python(built, wine_env, tmp_path):
    proc = run_host(built, wine_env, unzipped(tmp_path, built), "version")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "fmi2GetVersion: 2.0" in proc.stdout


def test_no_python_at_all_gives_the_places_tried(built, wine_env, tmp_path):
    proc = run_host(built, wine_env, unzipped(tmp_path, built), "instantiate")
    assert proc.returncode == 3 and "fmi2Instantiate returned NULL" in proc.stdout, proc.stdout
    for text in (f"{MODEL}: fmi2Instantiate: no usable Python found",
                 "(a) an interpreter in this process: none", "(b) FOILCOSIM_PYTHON: not set",
                 "foilcosim-python.txt: none",
                 "(d) python.exe or python3.exe on PATH: not found (PATH=",
                 "FOILCOSIM_PYTHON=C:\\path\\to\\python.exe", "foilcosim deploy"):
        assert text in proc.stdout, (text, proc.stdout)


def test_a_named_python_that_cannot_be_used_is_an_error(built, wine_env, tmp_path):
    missing = winpath(tmp_path / "nowhere" / "python.exe")
    proc = run_host(built, wine_env, unzipped(tmp_path / "fmu", built), "instantiate",
                    FOILCOSIM_PYTHON=missing)
    assert proc.returncode == 3, proc.stdout
    assert f"FOILCOSIM_PYTHON={missing} cannot be used" in proc.stdout, proc.stdout
    assert "is not an executable file" in proc.stdout


@pytest.mark.parametrize("fake_env, message", [
    ({"FAKE_PY_VERSION": "3.9"}, "it is Python 3.9; the FMU needs CPython 3.10 or newer"),
    ({"FAKE_PY_GIL_DISABLED": "1"}, "it is a free-threaded build of Python 3.12 (no GIL)"),
    ({"FAKE_PY_EXIT": "1"}, "failed (exit code 1): some start-up noise"),
    ({"FAKE_PY_DLL_VERSION": "3.9.18"}, "python312.dll: it is Python 3.9"),
    ({"FAKE_PY_DLL": "Z:\\nowhere\\python312.dll"},
     "FOILCOSIM_PYTHON: opening Z:\\nowhere\\python312.dll failed"),
], ids=["old", "free-threaded", "failing", "old-dll", "no-dll"])
def test_a_python_that_cannot_be_used_is_refused_with_the_reason(built, wine_env, tmp_path,
                                                                   fake_env, message):
    proc = run_host(built, wine_env, unzipped(tmp_path, built), "instantiate",
                    FOILCOSIM_PYTHON=winpath(built["python"]), **fake_env)
    assert proc.returncode == 3, proc.stdout
    assert message in proc.stdout, proc.stdout
    assert "fake layer" not in proc.stdout


def _started(proc, source: str) -> None:
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "fake python312.dll: Py_InitializeEx(0)" in proc.stdout
    assert "fake python312.dll: PyEval_SaveThread" in proc.stdout
    assert "interpreter started by the FMU: Python 3.12 of " in proc.stdout
    assert f"{source}), " in proc.stdout, proc.stdout
    for text in ("fake layer: instantiate win64", "fake layer: setupExperiment 1",
                 "fake layer: doStep 1 t=0 h=0.01", "fake layer: free 1", "freed"):
        assert text in proc.stdout, (text, proc.stdout)


def test_named_python_is_started_and_the_layer_gets_every_call(built, wine_env, tmp_path):
    folder = unzipped(tmp_path, built)
    python = winpath(built["python"])
    proc = run_host(built, wine_env, folder, "instantiate", FOILCOSIM_PYTHON=python)
    _started(proc, "FOILCOSIM_PYTHON")
    assert f"Py_SetProgramName({python})" in proc.stdout, proc.stdout
    assert f"fake layer: bound to {winpath(folder)}\\binaries\\win64\\{MODEL}.dll" in proc.stdout
    assert f"{python} (FOILCOSIM_PYTHON), {winpath(built['fakes'])}\\python312.dll" in proc.stdout
    by_dll = run_host(built, wine_env, folder, "instantiate",
                      FOILCOSIM_PYTHON=winpath(built["pythondll"]))
    _started(by_dll, "FOILCOSIM_PYTHON")


def test_python_from_the_deploy_hint_and_from_path(built, wine_env, tmp_path):
    hinted = unzipped(tmp_path / "hinted", built)
    hint = hinted / "resources" / "foilcosim-python.txt"
    hint.write_text(winpath(built["python"]) + "\n")
    _started(run_host(built, wine_env, hinted, "instantiate"), "foilcosim-python.txt")
    on_path = unzipped(tmp_path / "path", built)
    proc = run_host(built, wine_env, on_path, "instantiate", WINEPATH=winpath(built["fakes"]))
    _started(proc, "python.exe on PATH")


def test_python_already_in_the_process(built, wine_env, tmp_path):
    folder = unzipped(tmp_path, built)
    dll = winpath(built["pythondll"])
    proc = run_host(built, wine_env, folder, "preloaded", dll)
    assert proc.returncode == 0, proc.stdout
    assert "python: the interpreter of the host process (Python 3.12.7 (fake), " in proc.stdout
    assert "Py_SetProgramName" not in proc.stdout  # not started a second time
    cold = run_host(built, wine_env, folder, "preloaded-cold", dll)
    assert cold.returncode == 3, cold.stdout
    assert "python312.dll) is loaded in this process but not initialized" in cold.stdout


def test_a_missing_layer_is_reported(built, wine_env, tmp_path):
    proc = run_host(built, wine_env, unzipped(tmp_path, built, layer=False), "instantiate",
                    FOILCOSIM_PYTHON=winpath(built["python"]))
    assert proc.returncode == 3, proc.stdout
    assert f"loading the FMI layer failed: {winpath(tmp_path)}" in proc.stdout, proc.stdout
    assert f"binaries\\win64\\{WIN64_LAYER_NAME}: Windows error 126" in proc.stdout


def test_the_stock_dll_needs_a_python3_dll_on_the_search_path(built, wine_env, tmp_path):
    """pythonfmu 0.7.0's DLL imports python3.dll: without a Python's folder on the DLL search
    path no host can even load it (wine error 126, module not found)."""
    folder = unzipped(tmp_path, built)
    stock = folder / "binaries" / "win64" / "stock.dll"
    shutil.copy(stock_library("win64"), stock)
    proc = run_host(built, wine_env, folder, "version", dll=stock)
    assert proc.returncode == 4 and "Windows error 126" in proc.stdout, proc.stdout
