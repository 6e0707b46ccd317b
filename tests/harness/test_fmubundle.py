"""The build's import rewrite (foilcosim.fmubundle) on small sources and a toy archive."""

import zipfile

import pytest

from foilcosim.fmubundle import (
    PACKAGE_PREFIX,
    SLAVE_MODULE,
    BundleError,
    bare_imports,
    bundle,
    rewrite_imports,
    source_hash,
)

NAMES = {"foilsim", "fmu_base", "pythonfmu", "model"}


def test_every_import_form_is_qualified_and_lines_stay():
    source = (
        "import os, foilsim\n"
        "import foilsim as fs\n"
        "from foilsim.plant import (A,\n"
        "    B)\n"
        "def f():\n"
        "    from  fmu_base import X  # \u00e9 before: ast columns are UTF-8 bytes\n"
        "    import pythonfmu.variables as v\n"
        "if True: import fmu_base; from .local import y\n"
        "s = '\u03b8'; from pythonfmu import Real\n"
        "import numpy\n"
    ).encode()
    out = rewrite_imports(source, NAMES, "P")
    assert out.decode() == (
        "import os, P.foilsim as foilsim\n"
        "import P.foilsim as fs\n"
        "from P.foilsim.plant import (A,\n"
        "    B)\n"
        "def f():\n"
        "    from  P.fmu_base import X  # \u00e9 before: ast columns are UTF-8 bytes\n"
        "    import P.pythonfmu.variables as v\n"
        "if True: import P.fmu_base as fmu_base; from .local import y\n"
        "s = '\u03b8'; from P.pythonfmu import Real\n"
        "import numpy\n"
    )
    assert bare_imports(out, NAMES) == []
    assert bare_imports(source, NAMES)  # the scan sees what the rewrite fixed


def test_the_scan_refuses_importer_strings_and_the_rewrite_unqualifiable_forms():
    source = b"import importlib\nm = importlib.import_module('foilsim.waves')\n"
    assert bare_imports(rewrite_imports(source, NAMES, "P"), NAMES) == [
        "line 2: 'foilsim.waves' (a string passed to an importer)"]
    with pytest.raises(BundleError, match="'import foilsim.plant' binds 'foilsim'"):
        rewrite_imports(b"import foilsim.plant\n", NAMES, "P")


def _toy_fmu(path, model_source: bytes):
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(SLAVE_MODULE, "model")
        archive.writestr("resources/model.py", model_source)
        archive.writestr("resources/foilsim/__init__.py", b"from foilsim.plant import X\n")
        archive.writestr("resources/foilsim/plant.py", b"X = 1\n")
        archive.writestr("modelDescription.xml", b"<fmiModelDescription/>")
    return path


def test_bundle_names_the_package_by_the_sources_and_refuses_leftovers(tmp_path):
    fmu = _toy_fmu(tmp_path / "Toy.fmu", b"from foilsim import X\nclass Toy: pass\n")
    before = fmu.read_bytes()
    with zipfile.ZipFile(fmu) as archive:
        digest = source_hash({n[len("resources/"):]: archive.read(n)
                              for n in archive.namelist() if n.startswith("resources/")
                              and n != SLAVE_MODULE})
    package = bundle(fmu, "Toy")
    assert package == f"{PACKAGE_PREFIX}Toy_{digest}"
    with zipfile.ZipFile(fmu) as archive:
        assert archive.read(SLAVE_MODULE) == f"{package}.model".encode()
        assert archive.read(f"resources/{package}/foilsim/__init__.py") == (
            f"from {package}.foilsim.plant import X\n".encode())
        assert archive.read(f"resources/{package}.model.py").startswith(
            f"from {package}.model import Toy".encode())
    again = _toy_fmu(tmp_path / "Again.fmu", b"from foilsim import X\nclass Toy: pass\n")
    other = _toy_fmu(tmp_path / "Other.fmu", b"from foilsim import X\nclass Toy: 1\n")
    assert bundle(again, "Toy") == package and bundle(other, "Toy") != package

    bad = _toy_fmu(tmp_path / "Bad.fmu", b"import importlib\nimportlib.import_module('foilsim')\n")
    untouched = bad.read_bytes()
    with pytest.raises(BundleError, match=r"model\.py line 2: 'foilsim'"):
        bundle(bad, "Toy")
    assert bad.read_bytes() == untouched and before != fmu.read_bytes()


def test_in_process_code_is_the_source_build():
    import fmu_base

    assert fmu_base.BUILD_ID == fmu_base.SOURCE_BUILD == "source"
    assert fmu_base.BUNDLE_PREFIX == PACKAGE_PREFIX  # the build's names and the runtime's ids
    assert fmu_base.build_id(f"{PACKAGE_PREFIX}HydrofoilPlant_0123456789ab") == (
        "HydrofoilPlant_0123456789ab")
