"""The Windows CPython files the win64 FMI layer is compiled against, made from CPython's source.

``python -m foilcosim.win64kit [--dest build/win64-python]`` writes the folder that
:func:`foilcosim.nativebuild.win64_python` looks for, laid out as a Windows CPython installation:

- ``include/``: CPython's ``Include/`` and ``PC/pyconfig.h``, the ``pyconfig.h`` that the Windows
  installers of CPython 3.11 ship as ``include\\pyconfig.h`` (not written here);
- ``libs/python3.lib``: an import library of ``python3.dll`` (the stable-ABI forwarder of every
  Windows CPython), made by ``x86_64-w64-mingw32-dlltool`` from the export list in
  ``PC/python3dll.c``, the source ``python3.dll`` itself is built from (``EXPORT_DATA`` names
  are data imports);
- ``SOURCE.txt``: which source it came from.

The source is Debian's ``python3.11`` source package (CPython 3.11.2's release tarball),
fetched with ``apt-get source`` through a private package list in a temporary folder (the
system's apt configuration is not touched), or a CPython source tree given with ``--source``.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from foilcosim.nativebuild import WIN64_PYTHON

PACKAGE = "python3.11"
DEB_SRC = ("Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: bookworm\n"
           "Components: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n")
MEMBERS = ("Include/", "PC/pyconfig.h", "PC/python3dll.c", "LICENSE")


def python3_def(python3dll_c: str) -> str:
    """A module-definition file for python3.dll from PC/python3dll.c's EXPORT_FUNC(name) and
    EXPORT_DATA(name) lines."""
    exports = re.findall(r"^EXPORT_(FUNC|DATA)\((\w+)\)", python3dll_c, flags=re.M)
    if len(exports) < 100:
        raise RuntimeError("PC/python3dll.c lists no stable-ABI exports")
    lines = [f"{name} DATA" if kind == "DATA" else name for kind, name in sorted(
        exports, key=lambda e: e[1])]
    return "LIBRARY python3.dll\nEXPORTS\n" + "\n".join(lines) + "\n"


def from_source(source: Path, dest: Path, origin: str) -> Path:
    """Lay out ``dest`` (include/, libs/python3.lib, SOURCE.txt) from the CPython source tree
    ``source``."""
    dlltool = shutil.which("x86_64-w64-mingw32-dlltool")
    if dlltool is None:
        raise RuntimeError("no x86_64-w64-mingw32-dlltool (apt-get install binutils-mingw-w64)")
    partial = dest.with_name(dest.name + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    shutil.copytree(source / "Include", partial / "include")
    shutil.copy(source / "PC" / "pyconfig.h", partial / "include" / "pyconfig.h")
    (partial / "libs").mkdir()
    definition = partial / "libs" / "python3.def"
    definition.write_text(python3_def((source / "PC" / "python3dll.c").read_text()))
    subprocess.run([dlltool, "-d", str(definition), "-D", "python3.dll",
                    "-l", str(partial / "libs" / "python3.lib")], check=True)
    shutil.copy(source / "LICENSE", partial / "LICENSE")
    (partial / "SOURCE.txt").write_text(f"{origin}\n")
    shutil.rmtree(dest, ignore_errors=True)
    partial.rename(dest)
    return dest


def fetch_debian_source(work: Path) -> tuple[Path, str]:
    """Debian's python3.11 source package's CPython tree (only MEMBERS extracted) and its
    name-version."""
    (work / "parts").mkdir()
    (work / "parts" / "deb-src.sources").write_text(DEB_SRC)
    options = ["-oDir::Etc::SourceList=/dev/null", f"-oDir::Etc::SourceParts={work}/parts",
               f"-oDir::State::Lists={work}/lists", f"-oDir::Cache={work}/cache"]
    (work / "lists" / "partial").mkdir(parents=True)
    subprocess.run(["apt-get", *options, "update"], check=True, capture_output=True)
    subprocess.run(["apt-get", *options, "source", "--download-only", PACKAGE], cwd=work,
                   check=True, capture_output=True)
    tarball = next(work.glob(f"{PACKAGE}_*.orig.tar.*"))
    with tarfile.open(tarball) as tar:
        top = tar.getnames()[0].split("/")[0]
        members = [m for m in tar.getmembers()
                   if any(m.name.startswith(f"{top}/{p}") for p in MEMBERS)]
        safe = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
        tar.extractall(work, members=members, **safe)
    dsc = next(work.glob(f"{PACKAGE}_*.dsc")).stem
    return work / top, f"Debian source package {dsc} ({tarball.name}, CPython's release tarball)"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", type=Path, default=WIN64_PYTHON, help="folder to write")
    parser.add_argument("--source", type=Path, help="a CPython source tree (default: fetch "
                        f"Debian's {PACKAGE} source package)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        if args.source:
            source, origin = args.source, f"CPython source tree {args.source.name}"
        else:
            source, origin = fetch_debian_source(Path(tmp))
        dest = from_source(source, args.dest, origin)
    print(f"{dest}: include/ and libs/python3.lib from {origin}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
