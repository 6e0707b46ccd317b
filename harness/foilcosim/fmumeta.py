"""What every built FMU says about itself (``make fmus``, after the pythonfmu build).

An FMU gets, from one declaration each:

- ``resources/requirements.txt``: the third-party distributions its bundled Python code imports
  at run time (read ``pythonfmu deploy``), found by scanning the imports of every ``.py`` under
  ``resources/`` (module and function level, :func:`third_party_imports`): standard-library
  modules and modules the FMU bundles itself (``foilsim``, ``fmu_base``, ``pythonfmu``, the
  script) are not requirements. Each has a minimum version: the ``>=`` bound of
  ``pyproject.toml``'s ``[project] dependencies`` where it states one, else the version the
  build runs, as ``>=``;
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
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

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
            license=project["license"]["text"],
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


def _finding_python(layer_name: str) -> list[str]:
    """How the FMU's binary finds Python today (``components/native/pyhost.c``)."""
    from foilcosim.nativebuild import recorded_python

    if layer_name != "foilcosim":
        return [
            "The binary is pythonfmu 0.7.0's stock library: in a Python host (fmpy) it runs in",
            "the host's interpreter and environment; a C host must load libpython itself first",
            "(LD_PRELOAD=libpython3.X.so.1.0, pythonfmu issue #202).",
        ]
    home, site_packages, libpython = recorded_python()
    return [
        "- In a Python host (fmpy, or any process that already runs CPython): the FMU runs in",
        "  that interpreter with its sys.path; the packages above must be importable there.",
        "  Any other minor version is refused at fmi2Instantiate with a message.",
        f"- In a C host (libcosim, ecos, a C program): the binary links {libpython.name}",
        f"  (RUNPATH {libpython.parent}; LD_LIBRARY_PATH is searched first), and the first",
        "  fmi2Instantiate starts that interpreter once per process:",
        f"  PYTHONHOME, when unset, defaults to the build's prefix {home} if its",
        f"  lib/python{sys.version_info[0]}.{sys.version_info[1]} still exists; PYTHONPATH "
        "is honoured;",
        f"  then sys.path gets $VIRTUAL_ENV/lib/python{sys.version_info[0]}."
        f"{sys.version_info[1]}/site-packages (if VIRTUAL_ENV is set",
        f"  and the folder exists) and the build's site-packages {site_packages}",
        "  (if it exists), with site.addsitedir (.pth files included).",
    ]


def external_dependencies(model: str, reqs: list[str], layer_name: str) -> str:
    """The text of ``documentation/externalDependencies.txt`` for ``model``."""
    minor = f"{sys.version_info[0]}.{sys.version_info[1]}"
    modules = ", ".join(["sys", *(re.split(r"[<>=!~ ]", r)[0] for r in reqs)])
    lines = [
        f"{model}.fmu: external dependencies (FMI 2.0.x section 2.3)",
        "",
        "The FMU's model is Python code under resources/ (with pythonfmu's slave API bundled);",
        "its binary runs that code in a CPython interpreter, which the FMU does not contain.",
        "",
        "Install:",
        f"  CPython {minor} (x86-64 Linux, the default GIL build) with the packages of",
        "  resources/requirements.txt:",
        *(f"    {r}" for r in reqs),
        "  pip install -r requirements.txt  (or: pythonfmu deploy " + model + ".fmu)",
        "",
        "Python versions supported today:",
        f"  CPython {minor} only. binaries/linux64/{model}.so is built for the build's CPython",
        f"  minor version ({minor}); {_refusal(layer_name)} The compiled kernel",
        f"  resources/foilsim/{_kernel_name()} is built on the stable ABI (CPython 3.10 and",
        "  later).",
        "",
        "How the FMU finds Python:",
        *(f"  {line}" for line in _finding_python(layer_name)),
        "",
        "One-line check (in the Python that will run the FMU):",
        f"  python3 -c \"import {modules}; assert sys.version_info[:2] == "
        f"({sys.version_info[0]}, {sys.version_info[1]}), sys.version; print('ok')\"",
        "",
    ]
    return "\n".join(lines)


def _refusal(layer_name: str) -> str:
    """What happens in another CPython minor version."""
    if layer_name == "foilcosim":
        return "the binary refuses other minors at fmi2Instantiate with a message."
    return "pythonfmu's stock binary is not tested here in other minors."


def _kernel_name() -> str:
    from foilcosim.nativebuild import plant_kernel_path

    return plant_kernel_path().name


def python_sources(archive: zipfile.ZipFile) -> dict[str, str]:
    """Every ``.py`` the FMU bundles under ``resources/`` (archive name -> text)."""
    return {
        name: archive.read(name).decode("utf-8") for name in archive.namelist()
        if name.startswith("resources/") and name.endswith(".py")
    }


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
            EXTERNAL_DEPENDENCIES: external_dependencies(model, reqs, layer_name).encode(),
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
