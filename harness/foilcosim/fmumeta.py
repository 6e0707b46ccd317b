"""What every built FMU says about itself (``make fmus``, after the pythonfmu build).

An FMU gets, from one declaration each:

- ``resources/requirements.txt``: the third-party distributions its bundled Python code imports
  at run time (read ``pythonfmu deploy``), found by scanning the imports of every ``.py`` under
  ``resources/`` (module and function level, :func:`third_party_imports`): standard-library
  modules and the package the FMU bundles itself (``foilcosim_<model>_<h>``: ``foilsim``,
  ``fmu_base``, ``pythonfmu``, the script; foilcosim.fmubundle) are not requirements. Each
  has a minimum version: the ``>=`` bound of ``pyproject.toml``'s ``[project] dependencies``
  where it states one, else the version the build runs, as ``>=``;
- ``documentation/externalDependencies.txt`` (FMI 2.0.x section 2.3: "If the FMU depends on
  external resources ... to be loaded or simulated"): what to install, the CPython version the
  binary and the compiled kernel are built for, how the native layer finds Python (as
  ``components/native/pyhost.c`` does it), a one-line check;
- modelDescription attributes ``version`` (pyproject's version, ``+<build hash>`` when the build
  has one), ``author``, ``license``, ``copyright`` (pyproject: ``[project] authors``, ``license``
  and ``[tool.foilcosim] copyright``) and ``generationTool`` ("foilcosim V (pythonfmu V)").
  ``needsExecutionTool`` stays ``false`` (docs/decisions.md, "needsExecutionTool").
"""

from __future__ import annotations

import ast
import importlib.metadata
import os
import re
import sys
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from foilcosim.nativebuild import WIN64_LAYER_NAME

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
PYPROJECT = ROOT / "pyproject.toml"
REQUIREMENTS = "resources/requirements.txt"
EXTERNAL_DEPENDENCIES = "documentation/externalDependencies.txt"
MODEL_DESCRIPTION = "modelDescription.xml"


@dataclass(frozen=True)
class ProjectInfo:
    """The project's metadata as ``pyproject.toml`` states it."""

    version: str
    author: str
    license: str
    copyright: str
    dependencies: tuple[str, ...]

    @classmethod
    def read(cls, path: Path = PYPROJECT) -> ProjectInfo:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        project = data["project"]
        return cls(
            version=project["version"],
            author=", ".join(a["name"] for a in project["authors"]),
            license=project["license"],  # an SPDX expression (PEP 639)
            copyright=data["tool"]["foilcosim"]["copyright"],
            dependencies=tuple(project.get("dependencies", ())),
        )


def bundled_modules(names) -> set[str]:
    """Top-level module names the FMU carries under ``resources/`` (``foilsim/x.py`` ->
    ``foilsim``, ``fmu_base.py`` -> ``fmu_base``, ``foilsim/_kernel.abi3.so`` too)."""
    found = set()
    for name in names:
        parts = PurePosixPath(name).parts
        if len(parts) >= 2 and parts[0] == "resources":
            found.add(parts[1].split(".")[0])
    return found


def imported_modules(source: str) -> set[str]:
    """Top-level names of every absolute import in ``source`` (module or function level)."""
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def third_party_imports(sources: dict[str, str]) -> set[str]:
    """The top-level modules imported by ``sources`` (archive name -> text) that are neither
    in the standard library nor bundled in ``resources/``."""
    imported = set().union(*(imported_modules(text) for text in sources.values()))
    return imported - set(sys.stdlib_module_names) - bundled_modules(sources)


def distribution_of(module: str) -> str:
    """The installed distribution that provides the top-level ``module``."""
    dists = importlib.metadata.packages_distributions().get(module)
    if not dists:
        raise LookupError(f"FMU code imports {module!r}, which no installed distribution provides")
    return dists[0]


_REQUIREMENT = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(\[[^\]]*\])?\s*([^;]*)")


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def minimum_version(distribution: str, dependencies) -> str:
    """The ``>=`` bound pyproject states for ``distribution``, else the installed version."""
    for line in dependencies:
        match = _REQUIREMENT.match(line)
        if match and _canonical(match[1]) == _canonical(distribution):
            bound = re.search(r">=\s*([^,\s]+)", match[3])
            if bound:
                return bound[1]
    return importlib.metadata.version(distribution)


def requirements(sources: dict[str, str], project: ProjectInfo) -> list[str]:
    """``name>=minimum`` lines, sorted, for the third-party imports of ``sources``."""
    dists = sorted({distribution_of(m) for m in third_party_imports(sources)}, key=_canonical)
    return [f"{d}>={minimum_version(d, project.dependencies)}" for d in dists]


def fmu_version(project: ProjectInfo, build_hash: str | None = None) -> str:
    """The FMU's ``version``: the package version, ``+<build hash>`` when one is given."""
    return f"{project.version}+{build_hash}" if build_hash else project.version


def generation_tool(project: ProjectInfo) -> str:
    return f"foilcosim {project.version} (pythonfmu {importlib.metadata.version('pythonfmu')})"


MIN_PYTHON = (3, 10)
"""The oldest CPython the FMUs run in: the FMI layer is built on its stable ABI (Py_LIMITED_API
0x030A0000, foilcosim.nativebuild.LIMITED_API); the loader refuses older ones
(components/native/loader/findpython_platform.h, FP_MIN_MINOR)."""

TESTED_PYTHONS = "3.10, 3.11, 3.12 and 3.13"
"""The CPython minors the test suite runs the FMUs in (tests/hosts/test_other_pythons.py)."""


def _finding_python(layer_name: str) -> list[str]:
    """How the FMU's binary finds Python (``components/native/loader/findpython.h``)."""
    if layer_name != "foilcosim":
        return [
            "The binary is pythonfmu 0.7.0's stock library: in a Python host (fmpy) it runs in",
            "the host's interpreter and environment; a C host must load libpython itself first",
            "(LD_PRELOAD=libpython3.X.so.1.0, pythonfmu issue #202).",
        ]
    return [
        "binaries/linux64/{model}.so is a loader without Python symbols; at the first",
        "fmi2Instantiate it looks, in this order, for:",
        "  (a) an interpreter already in the process (fmpy or any Python host; a libpython",
        "      loaded RTLD_LOCAL by another component is re-opened RTLD_GLOBAL);",
        "  (b) $FOILCOSIM_PYTHON: a python executable, or a libpython3.X.so.1.0 with its",
        "      python3.X in ../bin;",
        "  (c) resources/foilcosim-python.txt (one line, a path as in (b)), written only by",
        "      `foilcosim deploy FMU.fmu --python PATH` (or add that file to the archive);",
        "  (d) python3 on PATH (so an activated virtual environment is used).",
        "A named Python ((b) or (c)) that cannot be used is an error, not a reason to look on.",
        "The loader asks that python for its libpython (sysconfig) and starts it with the",
        "python's own paths: a virtual environment's site-packages and PYTHONPATH are found",
        "as by the python command. Then it loads binaries/linux64/foilcosim-fmi2.abi3.so, the",
        "FMI layer on CPython's stable ABI. Refused with a message at fmi2Instantiate: no",
        f"Python found (each place and why), CPython older than {MIN_PYTHON[0]}.{MIN_PYTHON[1]}, "
        "a free-threaded",
        "build, a Python without a shared libpython, a missing or too old requirement.",
    ]


WIN64_LAYER = f"binaries/win64/{WIN64_LAYER_NAME}"
"""Our win64 FMI layer in an FMU."""


def _windows(win64_ours: bool) -> list[str]:
    """What binaries/win64 is and what of it was tested (tests/hosts/test_win64.py)."""
    if not win64_ours:
        return ["binaries/win64/{model}.dll is pythonfmu 0.7.0's stock DLL, not tested by this",
                "project; it imports python3.dll, so a host can load it only with a 64-bit",
                "CPython's folder on the DLL search path."]
    return ["binaries/win64/{model}.dll is the same loader for Windows (cross-compiled with",
            "mingw-w64), with the FMI layer foilcosim-fmi2.abi3.dll beside it and the core",
            "kernel foilsim/_kernel.pyd under resources/ (both import python3.dll, the stable",
            "ABI). It looks for a python3XY.dll already in the process,",
            "then FOILCOSIM_PYTHON (python.exe or its python3XY.dll), then",
            "resources/foilcosim-python.txt, then python.exe or python3.exe on PATH; it needs a",
            f"64-bit CPython {MIN_PYTHON[0]}.{MIN_PYTHON[1]} or newer for Windows with the same "
            "packages.",
            "Tested only under wine on Linux, with stand-ins for python.exe, the Python DLL and",
            "the layer: the search, its messages and the forwarding of FMI calls. Never run on",
            "Windows or with a Windows CPython."]


def external_dependencies(model: str, reqs: list[str], layer_name: str,
                          win64_ours: bool = False) -> str:
    """The text of ``documentation/externalDependencies.txt`` for ``model``."""
    modules = ", ".join(["sys", *(re.split(r"[<>=!~ ]", r)[0] for r in reqs)])
    oldest = f"{MIN_PYTHON[0]}.{MIN_PYTHON[1]}"
    pip = " ".join(f"'{r}'" for r in reqs)
    lines = [
        f"{model}.fmu: external dependencies (FMI 2.0.x section 2.3)",
        "",
        "The FMU's model is Python code under resources/ (with pythonfmu's slave API bundled);",
        "its binary runs that code in a CPython interpreter, which the FMU does not contain.",
        "",
        "Install:",
        f"  CPython {oldest} or newer (x86-64 Linux, the standard GIL build, with its shared",
        "  libpython3.X.so.1.0) and the packages of resources/requirements.txt:",
        *(f"    {r}" for r in reqs),
        f"  python3 -m pip install {pip}",
        "",
        "Python versions:",
        *_versions(layer_name, oldest),
        "",
        "How the FMU finds Python:",
        *(f"  {line.format(model=model)}" for line in _finding_python(layer_name)),
        "",
        "Windows:",
        *(f"  {line.format(model=model)}" for line in _windows(win64_ours)),
        "",
        "One-line check (in the Python that will run the FMU):",
        f"  python3 -c \"import {modules}; assert sys.version_info[:2] >= "
        f"{MIN_PYTHON}, sys.version; print('ok')\"",
        "",
    ]
    return "\n".join(lines)


def _versions(layer_name: str, oldest: str) -> list[str]:
    if layer_name == "foilcosim":
        return [f"  One build for CPython {oldest} and newer: the FMI layer and the compiled",
                "  kernel (resources/*/foilsim/_kernel.abi3.so) use the stable ABI (abi3).",
                f"  Tested with CPython {TESTED_PYTHONS}."]
    return ["  pythonfmu's stock binary runs in the host's Python; the compiled kernel",
            "  foilsim/_kernel.abi3.so needs CPython 3.10 or newer."]


def python_sources(archive: zipfile.ZipFile) -> dict[str, str]:
    """Every ``.py`` the FMU bundles under ``resources/`` (archive name -> text)."""
    return {
        name: archive.read(name).decode("utf-8") for name in archive.namelist()
        if name.startswith("resources/") and name.endswith(".py")
    }


def model_identifier_in(archive: zipfile.ZipFile) -> str:
    """The FMU's ``CoSimulation`` ``modelIdentifier`` (its binaries' file name), or its
    ``modelName`` when it declares no CoSimulation."""
    root = ET.fromstring(archive.read(MODEL_DESCRIPTION))
    cosim = root.find("CoSimulation")
    return cosim.get("modelIdentifier") if cosim is not None else root.get("modelName")


def _set_attributes(xml: bytes, attributes: dict[str, str]) -> bytes:
    """``xml`` with the root element's ``attributes`` set (added or replaced), the rest of the
    document byte for byte: pythonfmu's layout and every other attribute stay as written."""
    from xml.sax.saxutils import quoteattr

    text = xml.decode("utf-8")
    start = text.index("<fmiModelDescription")
    end = text.index(">", start)
    head = text[start:end]
    for key, value in attributes.items():
        head = re.sub(rf'\s{key}="[^"]*"', "", head)
        head += f" {key}={quoteattr(value)}"
    return (text[:start] + head + text[end:]).encode("utf-8")


def describe(fmu: Path, model: str, layer_name: str, project: ProjectInfo | None = None,
             build_hash: str | None = None) -> bool:
    """Give ``fmu`` its requirements, external-dependency text and modelDescription attributes;
    rewrite the archive only when something differs; return True when it was rewritten."""
    project = project or ProjectInfo.read()
    with zipfile.ZipFile(fmu) as archive:
        reqs = requirements(python_sources(archive), project)
        members = {
            REQUIREMENTS: "".join(f"{r}\n" for r in reqs).encode(),
            EXTERNAL_DEPENDENCIES: external_dependencies(
                model, reqs, layer_name, WIN64_LAYER in archive.namelist()).encode(),
            MODEL_DESCRIPTION: _set_attributes(archive.read(MODEL_DESCRIPTION), {
                "version": fmu_version(project, build_hash),
                "author": project.author,
                "license": project.license,
                "copyright": project.copyright,
                "generationTool": generation_tool(project),
            }),
        }
        names = set(archive.namelist())
        if all(n in names and archive.read(n) == data for n, data in members.items()):
            return False
        partial = fmu.with_name(fmu.name + ".partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
            for info in archive.infolist():
                if info.filename not in members:
                    dst.writestr(info, archive.read(info.filename))
            for name, data in members.items():
                info = zipfile.ZipInfo(name, date_time=archive.getinfo(MODEL_DESCRIPTION)
                                       .date_time)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                dst.writestr(info, data)
    os.replace(partial, fmu)
    return True
