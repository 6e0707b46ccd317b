"""Build every FMU script in ``components/`` into ``fmus/`` (``make fmus``).

Mechanical naming: ``components/hydrofoil_plant.py`` -> class ``HydrofoilPlant`` ->
``fmus/HydrofoilPlant.fmu``. Every FMU carries the same support files (``fmu_base.py`` and its parts
``fmu_variables.py``, ``fmu_description.py``, ``fmu_state.py``; ``controller_slave.py``; the core
package ``foilsim/``) with its script and pythonfmu's slave API, all in one package named after the
model and the sources' hash (``resources/foilcosim_<modelIdentifier>_<h>/``, imports rewritten:
``foilcosim.fmubundle``), so that FMUs of different builds in one process, which share one
interpreter and one ``sys.modules``, each run their own code. Each FMU is built in its own
subprocess (``python -m pythonfmu build ... --handle-state --serialize-state --no-external-tool``),
and only when the FMU is older than its script, a support file or any file of the core package (its
sources and the core's C kernel ``foilsim/_kernel*.so``, compiled first), or when its native binary
is not the selected layer (``foilcosim.nativebuild``: our FMI 2.0 layer compiled from
``components/native/`` where a C compiler and the Python headers exist, else pythonfmu's stock
binary), and then gets its self-description (``foilcosim.fmumeta``: requirements.txt,
externalDependencies.txt, version, author, license, copyright, generationTool; rewritten in every
FMU whenever it differs). ``--no-variable-step``: communication steps must be integer multiples of
the internal step, so ``canHandleVariableCommunicationStepSize="false"``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from foilcosim.fmubundle import build_hash, bundle, bundle_package
from foilcosim.fmumeta import describe
from foilcosim.nativebuild import (
    NativeLayer,
    build_plant_kernel,
    has_layer,
    install,
    selected_layer,
    stock_layer,
)

ROOT = Path(__file__).resolve().parents[2]
COMPONENTS = ROOT / "components"
CORE_PACKAGE = COMPONENTS / "foilsim"
SUPPORT_MODULES = (
    "fmu_base.py", "fmu_variables.py", "fmu_description.py", "fmu_state.py", "controller_slave.py",
)
BUILD_OPTIONS = ("--no-external-tool", "--handle-state", "--serialize-state", "--no-variable-step")


def model_identifier(script: Path) -> str:
    """``hydrofoil_plant.py`` -> ``HydrofoilPlant`` (the class name and FMU file name)."""
    return "".join(part.capitalize() for part in script.stem.split("_"))


def fmu_scripts(components: Path = COMPONENTS) -> list[Path]:
    """All FMU scripts: every ``components/*.py`` except the support modules."""
    return sorted(
        p for p in components.glob("*.py")
        if p.name not in SUPPORT_MODULES and not p.name.startswith("_")
    )


def support_files(components: Path = COMPONENTS) -> list[Path]:
    return [components / name for name in SUPPORT_MODULES] + [components / "foilsim"]


def _newest_mtime(paths) -> float:
    newest = 0.0
    for path in paths:
        files = [path] if path.is_file() else [  # the sources and the plant's C kernel
            f for f in path.rglob("*") if f.suffix in (".py", ".so", ".pyd", ".c")
            and "__pycache__" not in f.parts
        ]
        newest = max([newest] + [f.stat().st_mtime for f in files])
    return newest


def is_stale(script: Path, fmu: Path, layer: NativeLayer | None = None) -> bool:
    """True when ``fmu`` is missing, older than the script or any support file, not bundled
    under its own package, or its native binary is not ``layer`` (default: the selected one)."""
    if not fmu.exists() or bundle_package(fmu) is None:
        return True
    if fmu.stat().st_mtime < _newest_mtime([script, *support_files(script.parent)]):
        return True
    return not has_layer(fmu, model_identifier(script), layer or selected_layer())


def build_fmu(script: Path, dest: Path, layer: NativeLayer | None = None) -> Path:
    """Build one FMU in a subprocess with ``layer`` (default: the selected one) as its linux64
    binary; raise RuntimeError with the builder's output on failure."""
    dest = Path(dest).resolve()  # the builder runs in the script folder
    dest.mkdir(parents=True, exist_ok=True)
    cmd = [
        sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(dest),
        *BUILD_OPTIONS, *(str(p) for p in support_files(script.parent)),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=script.parent)
    fmu = dest / f"{model_identifier(script)}.fmu"
    if proc.returncode != 0 or not fmu.exists():
        raise RuntimeError(
            f"building {script.name} failed (exit {proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
        )
    layer = layer or selected_layer()
    package = bundle(fmu, model_identifier(script))
    install(fmu, model_identifier(script), layer)
    describe(fmu, model_identifier(script), layer.name, build_hash=build_hash(package))
    return fmu


def build_all(dest: Path, force: bool = False, jobs: int = 2,
              layer: NativeLayer | None = None) -> list[Path]:
    """Build the stale FMUs (all with ``force``) in parallel with ``layer`` (default: the
    selected one) as their native binary; return the FMUs rebuilt."""
    dest = Path(dest).resolve()
    build_plant_kernel()  # into components/foilsim/, which every FMU bundles
    layer = layer or selected_layer()  # compiled once, copied into every FMU
    todo = [
        s for s in fmu_scripts()
        if force or is_stale(s, dest / f"{model_identifier(s)}.fmu", layer)
    ]
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        built = list(pool.map(lambda s: build_fmu(s, dest, layer), todo))
    for script in fmu_scripts():  # the others too: pyproject's metadata may have changed
        fmu = dest / f"{model_identifier(script)}.fmu"
        if fmu.exists() and script not in todo:
            describe(fmu, model_identifier(script), layer.name,
                     build_hash=build_hash(bundle_package(fmu)))
    return built


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=ROOT / "fmus", help="output folder")
    parser.add_argument("--force", action="store_true", help="rebuild every FMU")
    parser.add_argument("-j", "--jobs", type=int, default=2, help="parallel builds")
    parser.add_argument("--layer", choices=("foilcosim", "pythonfmu"), default="foilcosim",
                        help="native binary of the FMUs: ours (default, where it can be built) "
                             "or pythonfmu 0.7.0's stock binary")
    args = parser.parse_args(argv)
    layer = (stock_layer("stock binary: --layer pythonfmu") if args.layer == "pythonfmu"
             else selected_layer())
    print(layer.describe())
    kernel, reason = build_plant_kernel()
    print(f"core kernel: {'foilsim._kernel' if kernel else 'NOT BUILT'} ({reason})")
    built = build_all(args.dest, force=args.force, jobs=args.jobs, layer=layer)
    for fmu in built:
        print(f"built {fmu.relative_to(ROOT) if fmu.is_relative_to(ROOT) else fmu}")
    if not built:
        print("all FMUs up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
