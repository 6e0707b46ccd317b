"""The tool users' README of ``make dist``, generated from the FMUs themselves.

:func:`fmu_facts` reads one FMU: its modelDescription (description = the FMU's role, variables
by causality, units from ``unit`` or the declared type), the dynamic section of its linux64
binary (DT_NEEDED, DT_RUNPATH), whether it is our loader (the FMI layer
``foilcosim-fmi2.abi3.so`` beside it) or pythonfmu's stock binary, the ABI tag of the bundled core
kernel (``_kernel.<tag>.so``), and
``resources/requirements.txt`` / ``documentation/externalDependencies.txt`` when present;
:func:`ssp_facts` reads an SSP archive's system, components and connections.
:func:`render_readme` writes the Markdown; the text on how the native layer finds Python states
the FMU's own ``externalDependencies.txt`` (one description, written by
:mod:`foilcosim.fmumeta`).
"""

from __future__ import annotations

import re
import struct
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from foilcosim.fmumeta import model_identifier_in
from foilcosim.nativebuild import LAYER_NAME

DT_NEEDED, DT_RUNPATH, SHT_DYNAMIC = 1, 29, 6


@dataclass(frozen=True)
class Port:
    name: str
    unit: str  # "" when dimensionless or not Real


@dataclass
class FmuFacts:
    file: str
    model: str
    role: str
    version: str
    inputs: list[Port]
    outputs: list[Port]
    parameters: int
    platforms: list[str]
    needed: list[str] = field(default_factory=list)
    runpath: str = ""
    loader: bool = False  # our loader: binaries/linux64/foilcosim-fmi2.abi3.so beside it
    kernel_tag: str = ""
    requirements: str = ""
    external: str = ""
    linux64_stock: bool | None = None  # None: no such binary, or pythonfmu not installed
    win64_stock: bool | None = None


def elf_dynamic(data: bytes) -> tuple[list[str], str]:
    """(DT_NEEDED names, DT_RUNPATH) of an ELF64 little-endian shared library."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return [], ""
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]
    needed, runpath = [], ""
    for sec in sections:
        if sec[1] != SHT_DYNAMIC:
            continue
        strtab = sections[sec[6]][4]
        for off in range(sec[4], sec[4] + sec[5], 16):
            tag, val = struct.unpack_from("<qQ", data, off)
            if tag not in (DT_NEEDED, DT_RUNPATH):
                continue
            text = data[strtab + val: data.index(b"\0", strtab + val)].decode()
            if tag == DT_NEEDED:
                needed.append(text)
            else:
                runpath = text
    return needed, runpath


def _ports(root: ET.Element, causality: str) -> list[Port]:
    types = {t.get("name"): t for t in root.iter("SimpleType")}
    ports = []
    for var in root.iter("ScalarVariable"):
        if var.get("causality") != causality:
            continue
        kind = var[0]
        unit = kind.get("unit") or ""
        if not unit and kind.get("declaredType") in types:
            unit = types[kind.get("declaredType")][0].get("unit") or ""
        ports.append(Port(var.get("name"), unit))
    return ports


STOCK_BINARIES = {"linux64": "libpythonfmu-export.so", "win64": "pythonfmu-export.dll"}


def _stock(platform: str) -> bytes | None:
    """pythonfmu's stock binary for ``platform`` (None without pythonfmu)."""
    try:
        import pythonfmu
    except ImportError:
        return None
    path = (Path(pythonfmu.__file__).parent / "resources/binaries" / platform
            / STOCK_BINARIES[platform])
    return path.read_bytes() if path.exists() else None


def fmu_facts(fmu: Path) -> FmuFacts:
    with zipfile.ZipFile(fmu) as z:
        names = set(z.namelist())
        root = ET.fromstring(z.read("modelDescription.xml"))
        model = model_identifier_in(z)
        platforms = sorted({n.split("/")[1] for n in names
                            if n.startswith("binaries/") and n.count("/") == 2})
        facts = FmuFacts(
            file=fmu.name, model=model, role=root.get("description") or "(no description)",
            version=root.get("version") or "", inputs=_ports(root, "input"),
            outputs=_ports(root, "output"), parameters=len(_ports(root, "parameter")),
            platforms=platforms)
        linux = f"binaries/linux64/{model}.so"
        if linux in names:
            binary = z.read(linux)
            facts.needed, facts.runpath = elf_dynamic(binary)
            facts.loader = f"binaries/linux64/{LAYER_NAME}" in names
            stock = _stock("linux64")
            facts.linux64_stock = None if stock is None else binary == stock
        for name in sorted(names):
            tag = re.fullmatch(r"resources/(?:[^/]+/)?foilsim/_kernel\.(.+)\.so", name)
            facts.kernel_tag = tag.group(1) if tag else facts.kernel_tag
        for attr, member in (("requirements", "resources/requirements.txt"),
                             ("external", "documentation/externalDependencies.txt")):
            if member in names:
                setattr(facts, attr, z.read(member).decode("utf-8").strip())
        win = f"binaries/win64/{model}.dll"
        stock = _stock("win64") if win in names else None
        facts.win64_stock = None if stock is None else z.read(win) == stock
    return facts


SSD = "{http://ssp-standard.org/SSP1/SystemStructureDescription}"


@dataclass(frozen=True)
class SspFacts:
    file: str
    system: str
    components: list[tuple[str, str]]  # (component name, FMU file name)
    connections: int


def ssp_facts(ssp: Path) -> SspFacts:
    """The system's name, components (name, FMU) and number of connections of an SSP archive."""
    with zipfile.ZipFile(ssp) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    system = root.find(f"{SSD}System")
    components = [(c.get("name"), c.get("source", "").rsplit("/", 1)[-1])
                  for c in system.iter(f"{SSD}Component")]
    return SspFacts(ssp.name, system.get("name"), components,
                    len(list(system.iter(f"{SSD}Connection"))))


def _port_list(ports: list[Port]) -> str:
    if not ports:
        return "none"
    return ", ".join(f"`{p.name}` [{p.unit}]" if p.unit else f"`{p.name}`" for p in ports)


def _fmu_section(facts: list[FmuFacts]) -> list[str]:
    lines = ["## The FMUs (`fmus/`)", "",
             "| FMU | role | inputs | outputs | parameters |", "|---|---|---|---|---|"]
    for f in facts:
        lines.append(f"| `{f.file}` | {f.role} | {len(f.inputs)} | {len(f.outputs)} | "
                     f"{f.parameters} |")
    lines.append("")
    for f in facts:
        lines += [f"### {f.model}", "", f.role, "",
                  f"- inputs ({len(f.inputs)}): {_port_list(f.inputs)}",
                  f"- outputs ({len(f.outputs)}): {_port_list(f.outputs)}",
                  f"- parameters: {f.parameters} (names, units, ranges: `fmpy info {f.file}`)",
                  f"- binaries: {', '.join(f.platforms) or 'none'}", ""]
    return lines


def _python_section(facts: list[FmuFacts]) -> list[str]:
    first = facts[0]
    lines = ["## The Python the FMUs need", "",
             "The FMUs contain Python code (pythonfmu slaves over the `foilsim` core, in each "
             "FMU's `resources/`) and run it in a CPython interpreter of the host process.", ""]
    if first.loader:
        lines += [f"The linux64 binary is foilcosim's loader: it links no libpython (DT_NEEDED: "
                  f"{', '.join(first.needed) or 'none'}; RUNPATH: {first.runpath or 'none'}), "
                  "finds or starts a CPython 3.10 or newer at the first `fmi2Instantiate` and "
                  f"loads the FMI layer `binaries/linux64/{LAYER_NAME}` (CPython's stable ABI) "
                  "beside it. Where it looks, in which order, and what it refuses: each FMU's "
                  "`documentation/externalDependencies.txt`, quoted below."]
    elif first.linux64_stock:
        lines += ["The linux64 binary is pythonfmu 0.7.0's stock binary: it uses the interpreter "
                  "of the host process and leaves the `Py*` symbols to it, so a Python host "
                  "(fmpy, libcosimpy, ecospy) runs it with its own `sys.path`, and a C host must "
                  "preload a libpython (`LD_PRELOAD=/path/to/libpython3.X.so.1.0`, with "
                  "`PYTHONPATH` naming the site-packages that hold the packages below)."]
    else:
        lines += [f"The linux64 binary does not link libpython (DT_NEEDED: "
                  f"{', '.join(first.needed) or 'none'}); how it finds Python is stated in each "
                  "FMU's `documentation/externalDependencies.txt` (below, when present)."]
    if first.kernel_tag:
        abi = ("the stable ABI of CPython 3.10: it imports in CPython 3.10 and later"
               if first.kernel_tag == "abi3" else "that ABI tag")
        lines += ["", f"The core's compiled plant kernel is `_kernel.{first.kernel_tag}.so` "
                  f"(a CPython extension of {abi})."]
    if first.requirements:
        lines += ["", "Packages (`resources/requirements.txt`):", "", "```",
                  first.requirements, "```"]
    else:
        lines += ["", "Packages: numpy and scipy importable by that interpreter."]
    if first.external:
        lines += ["", "`documentation/externalDependencies.txt`:", "", "```", first.external,
                  "```"]
    if first.win64_stock is not None:
        lines += ["", "The win64 binary is "
                  + ("pythonfmu 0.7.0's stock DLL; this project tests none for Windows."
                     if first.win64_stock else
                     "this project's loader and FMI layer for Windows, tested only under wine "
                     "with stand-ins for Python (the `Windows:` part of externalDependencies.txt "
                     "above).")]
    return lines


def _ssp_section(ssps: list[SspFacts]) -> list[str]:
    lines = ["## The SSP archives (`ssp/`)", "",
             "SSP 1.0 systems; each holds its FMUs (`resources/`), byte for byte the files of "
             "`fmus/`, and their parameter sets:", ""]
    for s in ssps:
        parts = ", ".join(f"`{name}` ({fmu})" for name, fmu in s.components)
        lines.append(f"- `{s.file}`: system `{s.system}`, {len(s.components)} components "
                     f"({parts}), {s.connections} connections")
    return lines + [""]


def render_readme(facts: list[FmuFacts], ssps: list[SspFacts], release: str) -> str:
    """The Markdown README of the distribution folder."""
    check = next((f for f in facts if f.model == "HydrofoilPlant"), facts[0])
    lines = [f"# foilcosim {release}: FMUs and SSP archives", "",
             "FMI 2.0 Co-Simulation FMUs of the longitudinal control of a fully submerged "
             "hydrofoil craft (FNDOB observer, TSMC / FOTSMC / AFONTSMC controllers), and SSP 1.0 "
             "archives of the closed loop. Generated by `make dist` from the FMUs' "
             "modelDescription.xml and binaries. SI units, angles in rad.", "",
             "Check the files and one FMU (needs the Python below and fmpy):", "", "```sh",
             "sha256sum -c SHA256SUMS",
             f"fmpy simulate fmus/{check.file} --stop-time 1", "```", ""]
    lines += _fmu_section(facts)
    lines += _ssp_section(ssps)
    lines += _python_section(facts) + [""]
    return "\n".join(lines)
