"""One Python package per FMU build: an FMU's code loads under a name unique to its sources.

All FMUs in one process share one interpreter and one ``sys.modules``; under the names pythonfmu
bundles them (``foilsim``, ``fmu_base`` and its parts ``fmu_*``, ``controller_slave``, the
script, ``pythonfmu``) the first FMU loaded would run its code for every later one. So
:func:`bundle` moves every file under the built FMU's ``resources/`` (the core ``foilsim/`` with
its compiled kernel ``_kernel*.so``, whose init function does not depend on the package,
``fmu_base.py`` and ``fmu_*.py``, ``controller_slave.py``, the script and ``pythonfmu/``) into
one package ``resources/foilcosim_<modelIdentifier>_<h>/``, where ``<h>`` is the first 12 hex
digits of the sha256 over the bundled files (each: its path under ``resources/``, NUL, its
size, NUL, its bytes; sorted by path), so the same sources give the same name and any other byte
another one.

Every absolute import of a bundled top-level name is rewritten
(``from foilsim.plant import X`` -> ``from foilcosim_HydrofoilPlant_<h>.foilsim.plant import
X``), the statements found with ``ast``; relative imports stay. Then :func:`bare_imports` scans
every bundled module again and the build fails on any import of a bundled name left over:
statements, and constant strings passed to ``importlib.import_module`` or ``__import__``.
Each module's bytecode for the building interpreter goes beside it (:func:`bytecode`).
``resources/slavemodule.txt`` names the qualified script module, from which our FMI layer
(components/native) takes the package of its ``pythonfmu.variables``; fmu_base derives the build
id ``<modelIdentifier>_<h>`` from its package and writes it into every FMU state.

pythonfmu 0.7.0's stock binary takes the slave class from the file
``resources/<slavemodule>.py`` (PySlaveInstance.cpp, findClass: it imports the module by the
name in slavemodule.txt, dotted names included, executes that file in the module's namespace and
takes the Fmi2Slave subclass it binds), so the bundle has that file too: one line importing the
class (:data:`STOCK_SHIM`).
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import marshal
import os
import sys
import zipfile
from pathlib import Path, PurePosixPath

PACKAGE_PREFIX = "foilcosim_"
"""Prefix of every bundle package; ``components/fmu_base.py`` strips it to get the build id."""
HASH_DIGITS = 12
RESOURCES = "resources/"
SLAVE_MODULE = "resources/slavemodule.txt"
GENERATED = (SLAVE_MODULE, "resources/requirements.txt")  # written by the build, not bundled
STOCK_SHIM = "from {package}.{script} import {model}  # noqa: F401  (pythonfmu's stock binary)\n"
_IMPORTERS = ("import_module", "__import__")


class BundleError(RuntimeError):
    """The FMU's code cannot be bundled under its own package (the reason names file and line)."""


def source_hash(files: dict[str, bytes]) -> str:
    """First :data:`HASH_DIGITS` hex digits of the sha256 over ``files`` (path -> bytes)."""
    digest = hashlib.sha256()
    for path in sorted(files):
        data = files[path]
        digest.update(path.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return digest.hexdigest()[:HASH_DIGITS]


def package_name(model: str, digest: str) -> str:
    return f"{PACKAGE_PREFIX}{model}_{digest}"


def top_level_names(paths) -> set[str]:
    """Importable top-level names among bundle paths: ``foilsim/x.py`` -> ``foilsim``,
    ``fmu_base.py`` -> ``fmu_base``."""
    names = set()
    for path in paths:
        parts = PurePosixPath(path).parts
        if len(parts) > 1:
            names.add(parts[0])
        elif parts and parts[0].endswith(".py"):
            names.add(parts[0][:-3])
    return names


def _top(module: str | None) -> str:
    return (module or "").split(".")[0]


def _importer_string(node: ast.AST) -> str | None:
    """The constant module name of ``importlib.import_module("m")`` / ``__import__("m")``."""
    if not isinstance(node, ast.Call) or not node.args:
        return None
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    arg = node.args[0]
    if name in _IMPORTERS and isinstance(arg, ast.Constant) and isinstance(arg.value, str):
        return arg.value
    return None


def bare_imports(source: bytes, names: set[str]) -> list[str]:
    """Every import in ``source`` of a top-level name in ``names``, as ``line N: text``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            hits = [a.name for a in node.names if _top(a.name) in names]
        elif isinstance(node, ast.ImportFrom):
            hits = [node.module] if node.level == 0 and _top(node.module) in names else []
        else:
            string = _importer_string(node)
            hits = [f"{string!r} (a string passed to an importer)"] if (
                string is not None and _top(string) in names) else []
        found += [f"line {node.lineno}: {hit}" for hit in hits]
    return found


def _line_starts(source: bytes) -> list[int]:
    starts = [0]
    for line in source.splitlines(keepends=True):
        starts.append(starts[-1] + len(line))
    return starts


def _edits(source: bytes, names: set[str], package: str) -> list[tuple[int, int, bytes]]:
    """(start, end, replacement) byte spans that qualify each import of ``names``.

    ast columns are UTF-8 byte offsets, so the spans are taken on the bytes."""
    starts = _line_starts(source)
    prefix = package.encode() + b"."
    edits = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and _top(node.module) in names:
            at = starts[node.lineno - 1] + node.col_offset
            keyword = source[at:at + 4]
            gap = len(source[at + 4:]) - len(source[at + 4:].lstrip(b" \t"))
            module_at = at + 4 + gap
            if keyword != b"from" or gap == 0 or not source.startswith(
                    node.module.encode(), module_at):
                raise BundleError(f"line {node.lineno}: cannot locate the module of "
                                  f"'from {node.module} import ...' (write it on one line)")
            edits.append((module_at, module_at, prefix))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if _top(alias.name) not in names:
                    continue
                if alias.asname is None and "." in alias.name:
                    raise BundleError(f"line {node.lineno}: 'import {alias.name}' binds "
                                      f"{_top(alias.name)!r} and cannot be qualified; write "
                                      f"'from {alias.name.rpartition('.')[0]} import "
                                      f"{alias.name.rpartition('.')[2]}'")
                at = starts[alias.lineno - 1] + alias.col_offset
                end = starts[alias.end_lineno - 1] + alias.end_col_offset
                text = prefix + source[at:end]
                if alias.asname is None:
                    text += b" as " + alias.name.encode()
                edits.append((at, end, text))
    return sorted(edits)


def rewrite_imports(source: bytes, names: set[str], package: str) -> bytes:
    """``source`` with every absolute import of a top-level name in ``names`` moved under
    ``package`` (``import foilsim`` -> ``import P.foilsim as foilsim``); every other byte,
    and so every line number, unchanged."""
    out, pos = [], 0
    for start, end, text in _edits(source, names, package):
        out += [source[pos:start], text]
        pos = end
    return b"".join(out) + source[pos:]


def bytecode_path(path: str) -> str:
    """Where the import system looks for ``path``'s bytecode (``a/b.py`` ->
    ``a/__pycache__/b.cpython-311.pyc``: this interpreter's tag; other versions compile)."""
    parent, _, name = path.rpartition("/")
    cached = f"__pycache__/{name[:-3]}.{sys.implementation.cache_tag}.pyc"
    return f"{parent}/{cached}" if parent else cached


def bytecode(source: bytes, path: str) -> bytes:
    """A checked hash-based .pyc of ``source`` (PEP 552: magic, flags 0b11, the source's
    siphash, the marshalled code): valid whatever the extracted file's mtime, and ignored
    (the source compiled) if the source differs. Every FMU compiles its own copy of the code,
    so shipping it saves each one the compile at its first instantiation."""
    code = compile(source, path, "exec", dont_inherit=True)
    return (importlib.util.MAGIC_NUMBER + (0b11).to_bytes(4, "little")
            + importlib.util.source_hash(source) + marshal.dumps(code))


def bundle_package(fmu: Path) -> str | None:
    """The package of ``fmu``'s bundle (slavemodule.txt's package part), None if it has none."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            module = archive.read(SLAVE_MODULE).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    package, dot, _ = module.rpartition(".")
    return package if dot and package.startswith(PACKAGE_PREFIX) else None


def build_hash(package: str | None) -> str | None:
    """The ``<h>`` of a bundle package name (None for None)."""
    return package.rpartition("_")[2] if package else None


def _bundled_members(members: dict[str, bytes], model: str) -> tuple[dict, str]:
    """(new archive name -> (bytes, the pythonfmu member it comes from or None), the package)
    from pythonfmu's archive members."""
    script = members[SLAVE_MODULE].decode().strip()
    if "." in script:
        raise BundleError(f"{model}: already bundled (slavemodule.txt names {script!r})")
    code = {name[len(RESOURCES):]: data for name, data in members.items()
            if name.startswith(RESOURCES) and name not in GENERATED and not name.endswith("/")}
    package = package_name(model, source_hash(code))
    names = top_level_names(code)
    out, problems = {}, []
    for name, data in members.items():
        path = name[len(RESOURCES):]
        if path not in code:
            out[name] = (data, name)
            continue
        if path.endswith(".py"):
            try:
                data = rewrite_imports(data, names, package)
                problems += [f"{path} {hit}" for hit in bare_imports(data, names)]
                out[f"{RESOURCES}{package}/{bytecode_path(path)}"] = (bytecode(data, path), name)
            except (BundleError, SyntaxError) as exc:
                problems.append(f"{path} {exc}")
        out[f"{RESOURCES}{package}/{path}"] = (data, name)
    if problems:
        raise BundleError(f"{model}: imports of bundled modules left after the rewrite (the "
                          f"FMU would share them with other builds): " + "; ".join(problems))
    out[SLAVE_MODULE] = (f"{package}.{script}".encode(), SLAVE_MODULE)
    init = (f'"""FMU {model}, build {model}_{build_hash(package)}: its Python code under one '
            f'name (foilcosim.fmubundle)."""\n').encode()
    out[f"{RESOURCES}{package}/__init__.py"] = (init, None)
    out[f"{RESOURCES}{package}/{bytecode_path('__init__.py')}"] = (
        bytecode(init, "__init__.py"), None)
    out[f"{RESOURCES}{package}.{script}.py"] = (
        STOCK_SHIM.format(package=package, script=script, model=model).encode(), None)
    return out, package


def bundle(fmu: Path, model: str) -> str:
    """Rewrite ``fmu`` (as pythonfmu built it) with its code in one package; return the package.

    Raise BundleError (nothing written) when an import of a bundled name would be left."""
    with zipfile.ZipFile(fmu) as src:
        infos = {i.filename: i for i in src.infolist()}
        members, package = _bundled_members({n: src.read(n) for n in infos}, model)
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as dst:
        for name, (data, origin) in members.items():
            old = infos[origin or SLAVE_MODULE]
            info = zipfile.ZipInfo(name, date_time=old.date_time)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (old.external_attr if origin else 0) or 0o644 << 16
            dst.writestr(info, data)
    os.replace(partial, fmu)
    return package
