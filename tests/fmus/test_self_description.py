"""Every built FMU describes itself: resources/requirements.txt, documentation/
externalDependencies.txt and the modelDescription attributes (foilcosim.fmumeta)."""

import importlib.metadata
import re
import subprocess
import sys
import zipfile
from xml.etree import ElementTree

import pytest

from foilcosim.fmubuild import fmu_scripts, model_identifier
from foilcosim.fmumeta import (
    EXTERNAL_DEPENDENCIES,
    REQUIREMENTS,
    ProjectInfo,
    distribution_of,
    python_sources,
    third_party_imports,
)
from foilcosim.nativebuild import selected_layer

pytestmark = pytest.mark.fmu
NAMES = [model_identifier(s) for s in fmu_scripts()]
PROJECT = ProjectInfo.read()


@pytest.fixture(params=NAMES)
def fmu(request, fmu_dir):
    return fmu_dir / f"{request.param}.fmu"


def read(fmu, member):
    with zipfile.ZipFile(fmu) as archive:
        return archive.read(member).decode("utf-8")


def requirement_names(fmu):
    return {re.split(r"[<>=!~ ]", line)[0] for line in read(fmu, REQUIREMENTS).splitlines()}


def test_model_description_attributes(fmu):
    root = ElementTree.fromstring(read(fmu, "modelDescription.xml"))
    assert root.get("version") == PROJECT.version or root.get("version").startswith(
        PROJECT.version + "+")
    assert root.get("author") == PROJECT.author
    assert root.get("license") == PROJECT.license == "MIT"
    assert root.get("copyright") == PROJECT.copyright
    assert root.get("generationTool") == (
        f"foilcosim {PROJECT.version} (pythonfmu {importlib.metadata.version('pythonfmu')})")
    # the model and its solver are in the FMU; Python is an external dependency, not a tool
    # the FMU talks to (docs/decisions.md, "needsExecutionTool")
    assert root.find("CoSimulation").get("needsExecutionTool") == "false"


def test_requirements_are_exactly_the_third_party_imports(fmu):
    with zipfile.ZipFile(fmu) as archive:
        imported = third_party_imports(python_sources(archive))
    assert imported, "the FMU code imports numpy at least"
    assert requirement_names(fmu) == {distribution_of(m) for m in imported}
    for line in read(fmu, REQUIREMENTS).splitlines():
        name, minimum = line.split(">=")
        installed = importlib.metadata.version(name)
        assert tuple(map(int, minimum.split(".")[:2])) <= tuple(
            map(int, installed.split(".")[:2])), f"the build's {name} {installed} < {minimum}"


def test_modules_loaded_at_run_time_are_required(fmu, tmp_path):
    """Importing every bundled module from the unpacked resources loads no third-party module
    that requirements.txt does not list (function-level imports are the scan's business)."""
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path)
    resources = tmp_path / "resources"
    modules = sorted(
        ".".join(p.relative_to(resources).with_suffix("").parts).removesuffix(".__init__")
        for p in resources.rglob("*.py")
        if "pythonfmu" not in p.relative_to(resources).parts and p.name != "__main__.py"
    )
    probe = (
        "import sys, importlib, sysconfig\n"
        "before = set(sys.modules)\n"  # the interpreter's start-up (site, editable finders)
        f"sys.path.insert(0, {str(resources)!r})\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        "site = sysconfig.get_paths()['purelib']\n"
        "print(' '.join(sorted({n.split('.')[0] for n, mod in list(sys.modules.items())\n"
        "    if n not in before and (getattr(mod, '__file__', None) or '').startswith(site)})))\n"
    )
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    loaded = set(proc.stdout.split())
    assert "numpy" in loaded
    assert {distribution_of(m) for m in loaded} <= requirement_names(fmu)


def test_import_scan_sees_function_level_imports_and_skips_bundled_ones():
    sources = {
        "resources/model.py": "import numpy.linalg\nimport json\nfrom foilsim import plant\n"
                              "from . import local\ndef f():\n    from scipy.signal import x\n",
        "resources/foilsim/__init__.py": "from __future__ import annotations\n",
    }
    assert third_party_imports(sources) == {"numpy", "scipy"}


def test_external_dependencies_state_python_and_a_check_that_passes(fmu):
    text = read(fmu, EXTERNAL_DEPENDENCIES)
    assert "CPython 3.10 or newer" in text
    if selected_layer().name == "foilcosim":  # the loader's search order (findpython.h)
        for place in ("(a) an interpreter already in the process", "(b) $FOILCOSIM_PYTHON",
                      "(c) resources/foilcosim-python.txt", "(d) python3 on PATH"):
            assert place in text
    for line in read(fmu, REQUIREMENTS).splitlines():
        assert line in text
    check = next(line.strip() for line in text.splitlines()
                 if line.strip().startswith("python3 -c"))
    code = check.removeprefix("python3 -c ").strip('"')
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr
