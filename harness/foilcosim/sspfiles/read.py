"""Reading SSP 1.0: an archive, folder or ``.ssd`` file -> typed records (:mod:`.records`).

What is read (SSP 1.0; anything else is an error naming the element, never silently ignored):

- one flat ``ssd:System`` of ``ssd:Component`` elements (FMUs; ``implementation`` any or
  CoSimulation), connectors of kind input/output/parameter/calculatedParameter typed
  ``ssc:Real`` (with ``unit``), ``ssc:Integer``, ``ssc:Boolean`` or ``ssc:String``;
- ``ssd:Connection`` between component connectors, with ``suppressUnitConversion`` and an
  optional ``ssc:LinearTransformation``, ``ssc:BooleanMappingTransformation`` or
  ``ssc:IntegerMappingTransformation``;
- per component any number of ``ssd:ParameterBinding``: ``source="X.ssv"`` (relative to the
  SSD) or inline ``ssd:ParameterValues/ssv:ParameterSet``; every set validated against the SSV
  schema;
- ``ssd:Units`` (``ssc:Unit``/``ssc:BaseUnit``), ``ssd:DefaultExperiment`` startTime/stopTime
  and the OSP ``FixedStepAlgorithm baseStepSize`` annotation (the step; optional here).

Parameter-set selection (``read_ssp(path, parameter_set=...)``):

- None (the default): every binding of every component is applied, in document order, a later
  binding's value overriding an earlier one's (SSP 1.0 lists bindings in application order).
  For archives with one binding per component (ours, libcosim's examples) this is what
  libcosim does too (libcosim applies the first binding of each component).
- a name: only the bindings whose ``ssv:ParameterSet name`` equals it (ecos' selection,
  ``--parameterSet``); components without such a binding keep their FMU start values. A name
  that no binding carries is an error listing the names the archive has.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any

from lxml import etree

from .records import (
    CONNECTOR_KINDS,
    FMU_MIME,
    SSC_NS,
    SSD_FILENAME,
    SSD_NS,
    SSV_NS,
    VALUE_TYPES,
    Component,
    Connection,
    Connector,
    DefaultExperiment,
    LinearTransformation,
    MappingTransformation,
    ParameterBinding,
    ParameterSet,
    SspError,
    System,
    Unit,
)
from .units import _BASE_ORDER
from .validate import _describe, _osp_step, check_system, validate_ssd, validate_ssv

_TYPE_TAGS = {f"{{{SSC_NS}}}{t}": t for t in VALUE_TYPES}
_SSV_TYPE_TAGS = {f"{{{SSV_NS}}}{t}": t for t in VALUE_TYPES}
_NS = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS}
_SET_MIME = "application/x-ssp-parameter-set"
_TRUE, _FALSE = ("true", "1"), ("false", "0")


def _bool(text: str | None, default: bool = False) -> bool:
    if text is None:
        return default
    return text.strip() in _TRUE


def _connectors(comp: etree._Element, problems: list[str]) -> list[Connector]:
    connectors = []
    for conn in comp.iterfind("ssd:Connectors/ssd:Connector", _NS):
        typed = [c for c in conn if c.tag in _TYPE_TAGS]
        kind = conn.get("kind")
        where = f"component {comp.get('name')!r}: connector {conn.get('name')!r}"
        if not typed:
            other = [etree.QName(c).localname for c in conn if etree.QName(c).namespace == SSC_NS]
            what = f"unsupported type {other[0]}" if other else "no type child"
            problems.append(
                f"{where} has {what}; one of "
                f"{', '.join('<ssc:' + t + '/>' for t in VALUE_TYPES)} is required"
            )
            continue
        if kind not in CONNECTOR_KINDS:
            problems.append(
                f"{where} has kind {kind!r}; supported kinds: {', '.join(CONNECTOR_KINDS)}"
            )
            continue
        vtype = _TYPE_TAGS[typed[0].tag]
        unit = typed[0].get("unit") if vtype == "Real" else None
        connectors.append(Connector(conn.get("name"), kind, vtype, unit))
    return connectors


def _transformation(c: etree._Element, label: str, problems: list[str]):
    children = [x for x in c if isinstance(x.tag, str)]
    if not children:
        return None
    kinds = {etree.QName(x).localname: x for x in children if etree.QName(x).namespace == SSC_NS}
    if "LinearTransformation" in kinds:
        x = kinds["LinearTransformation"]
        return LinearTransformation(float(x.get("factor", 1.0)), float(x.get("offset", 0.0)))
    for vtype in ("Boolean", "Integer"):
        x = kinds.get(f"{vtype}MappingTransformation")
        if x is None:
            continue
        parse = _bool if vtype == "Boolean" else int
        entries = [(parse(e.get("source")), parse(e.get("target")))
                   for e in x.iterfind("ssc:MapEntry", _NS)]
        try:
            return MappingTransformation(vtype, tuple(entries))
        except ValueError as e:
            problems.append(f"connection {label}: {e}")
            return None
    names = [etree.QName(x).localname for x in children]
    problems.append(
        f"connection {label}: {', '.join(names)} not supported; SSP 1.0 transformations read: "
        "LinearTransformation, BooleanMappingTransformation, IntegerMappingTransformation"
    )
    return None


def _units(root: etree._Element) -> dict[str, Unit]:
    units = {}
    for u in root.iterfind("ssd:Units/ssc:Unit", _NS):
        base = u.find("ssc:BaseUnit", _NS)
        exps = tuple((b, int(base.get(b))) for b in _BASE_ORDER
                     if base.get(b) is not None and int(base.get(b)) != 0)
        units[u.get("name")] = Unit(u.get("name"), float(base.get("factor", 1.0)),
                                    float(base.get("offset", 0.0)), exps)
    return units


def _parse_system(root: etree._Element, name: str) -> tuple[System, list[str]]:
    """Records (without parameter values) from a schema-valid SSD root, and the problems."""
    system, _raw, problems = _parse(root)
    return system, problems


def _parse(root: etree._Element):
    """(system without parameter values, raw bindings, problems) of a schema-valid SSD root.

    Raw bindings: component -> [(source or None, inline ssv:ParameterSet element or None)].
    """
    problems: list[str] = []
    sys_el = root.find("ssd:System", _NS)
    if sys_el.find("ssd:ParameterBindings", _NS) is not None:
        problems.append(
            f"{_describe(sys_el)}: system-level ParameterBindings are not supported; bind the "
            "values to the components"
        )
    if sys_el.find("ssd:Connectors/ssd:Connector", _NS) is not None:
        problems.append(f"{_describe(sys_el)}: system-level connectors are not supported")
    components, raw_bindings = [], {}
    for comp in sys_el.iterfind("ssd:Elements/*", _NS):
        tag = etree.QName(comp).localname
        if tag != "Component":
            problems.append(f"{_describe(comp)}: nested {tag} elements are not supported")
            continue
        cname = comp.get("name")
        if comp.get("type", FMU_MIME) != FMU_MIME:
            problems.append(
                f"component {cname!r}: type {comp.get('type')!r} is not an FMU ({FMU_MIME})"
            )
        if comp.get("implementation", "any") not in ("any", "CoSimulation"):
            problems.append(
                f"component {cname!r}: implementation {comp.get('implementation')!r}; only "
                "FMI 2.0 Co-Simulation is run"
            )
        connectors = _connectors(comp, problems)
        raw = []
        for b in comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", _NS):
            where = f"component {cname!r}: {_describe(b)}"
            if b.get("type", _SET_MIME) != _SET_MIME:
                problems.append(f"{where}: type {b.get('type')!r} is not {_SET_MIME}")
            if b.get("sourceBase", "SSD") != "SSD":
                problems.append(f"{where}: sourceBase {b.get('sourceBase')!r} not supported "
                                "(sources relative to the SSD only)")
            if b.get("prefix"):
                problems.append(f"{where}: prefix {b.get('prefix')!r} not supported")
            if b.find("ssd:ParameterMapping", _NS) is not None:
                problems.append(f"{where}: ssd:ParameterMapping is not supported")
            inline = b.find("ssd:ParameterValues/ssv:ParameterSet", _NS)
            if b.get("source") is None and inline is None:
                problems.append(f"{where}: neither a source nor inline "
                                "ssd:ParameterValues/ssv:ParameterSet")
                continue
            if b.get("source") is not None and inline is not None:
                problems.append(f"{where}: both a source and inline ParameterValues")
                continue
            raw.append((b.get("source"), inline))
        psource = raw[0][0] if raw else None  # the first binding's .ssv (None: inline)
        try:
            components.append(Component(cname, comp.get("source"), connectors, psource))
        except ValueError as e:
            problems.append(str(e))
            continue
        if raw:
            raw_bindings[cname] = raw
    connections = []
    for c in sys_el.iterfind("ssd:Connections/ssd:Connection", _NS):
        if c.get("startElement") is None or c.get("endElement") is None:
            problems.append(
                f"{_describe(c)}: connections to system-level connectors are not supported "
                "(startElement and endElement are required)"
            )
            continue
        label = (f"{c.get('startElement')}.{c.get('startConnector')} -> "
                 f"{c.get('endElement')}.{c.get('endConnector')} (line {c.sourceline})")
        connections.append(Connection(
            c.get("startElement"), c.get("startConnector"),
            c.get("endElement"), c.get("endConnector"),
            _transformation(c, label, problems), _bool(c.get("suppressUnitConversion")),
        ))
    exp_el = root.find("ssd:DefaultExperiment", _NS)
    step = _osp_step(root)
    if isinstance(step, str):
        problems.append(step)
    experiment = DefaultExperiment(
        start_time=float(exp_el.get("startTime", 0.0)) if exp_el is not None else 0.0,
        stop_time=(
            float(exp_el.get("stopTime"))
            if exp_el is not None and exp_el.get("stopTime") is not None
            else None
        ),
        step_size=step if isinstance(step, float) else None,
    )
    system = System(root.get("name"), components, connections, experiment, units=_units(root))
    return system, raw_bindings, problems


def _ssv_from_root(root: etree._Element, name: str) -> ParameterSet:
    values: dict[str, tuple[str, Any]] = {}
    units: dict[str, str] = {}
    problems = []
    for p in root.iterfind("ssv:Parameters/ssv:Parameter", _NS):
        pname = p.get("name")
        typed = [c for c in p if c.tag in _SSV_TYPE_TAGS]
        if not typed:
            kinds = [etree.QName(c).localname for c in p]
            problems.append(
                f"parameter {pname!r} (line {p.sourceline}): unsupported value {kinds}; "
                f"supported: {', '.join(VALUE_TYPES)}"
            )
            continue
        vtype = _SSV_TYPE_TAGS[typed[0].tag]
        text = typed[0].get("value")
        try:
            if vtype == "Real":
                value: Any = float(text)
                if typed[0].get("unit") is not None:
                    units[pname] = typed[0].get("unit")
            elif vtype == "Integer":
                value = int(text)
            elif vtype == "Boolean":
                value = text.strip() in _TRUE
            else:
                value = text
        except (TypeError, ValueError):
            problems.append(f"parameter {pname!r} (line {p.sourceline}): {vtype} value "
                            f"{text!r} is not valid")
            continue
        if pname in values:
            problems.append(f"parameter {pname!r} (line {p.sourceline}) is given twice")
        values[pname] = (vtype, value)
    if problems:
        raise SspError(problems, name)
    try:
        return ParameterSet(root.get("name"), values, units)
    except ValueError as e:
        raise SspError(str(e), name) from None


def read_ssv(path_or_bytes, *, file: str | None = None) -> ParameterSet:
    """Read (and validate against the SSV schema) one ``.ssv`` parameter set.

    Parameters
    ----------
    path_or_bytes : str, os.PathLike or bytes
    file : str, optional
        Name used in messages when bytes are given.

    Returns
    -------
    ParameterSet
    """
    if file is not None:
        name = file
    elif isinstance(path_or_bytes, bytes | bytearray):
        name = "<bytes>"
    else:
        name = str(path_or_bytes)
    root = validate_ssv(path_or_bytes, file=name, interop=False)
    return _ssv_from_root(root, name)


def _safe_member(source: str, what: str, file: str) -> str:
    """Normalise a relative URI inside the SSP; reject absolute ones and '..'."""
    p = PurePosixPath(source)
    if p.is_absolute() or ".." in p.parts or ":" in source.split("/")[0]:
        raise SspError(f"{what} {source!r}: only relative URIs inside the SSP are supported", file)
    return str(p)


MAX_XML_MEMBER = 16 * 2**20
"""[bytes] largest uncompressed SSD/SSV archive member read (ours are < 100 KiB). A 1.9 MB
.ssp holding a 500 MB SSD reached 1.06 GB RSS before libxml2 refused it."""


def read_limited_member(zf: zipfile.ZipFile, member: str, file: str,
                        limit: int = MAX_XML_MEMBER) -> bytes:
    """Read an archive member, refusing (SspError) one whose uncompressed size exceeds `limit`
    before anything is decompressed. The declared size is enforced by zipfile (it stops there
    and checks the CRC), so a lying header cannot get more through."""
    size = zf.getinfo(member).file_size
    if size > limit:
        raise SspError(f"archive member {member!r} is {size:,} bytes uncompressed, more than "
                       f"the limit of {limit:,} for an XML file (refused unread)", file)
    return zf.read(member)


def read_ssp(path: str | os.PathLike, *, parameter_set: str | None = None) -> System:
    """Read an SSP system into records.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.ssp`` zip archive, a folder holding ``SystemStructure.ssd`` or an ``.ssd`` file. The
        ``.ssv`` parameter bindings are read from the same archive or folder.
    parameter_set : str, optional
        Apply only the bindings whose parameter set has this name (module docstring); default
        every binding, in document order.

    Returns
    -------
    System
        With ``origin`` set to `path`, ``bindings`` every binding as read and
        ``parameter_sets`` the values applied per component.

    Raises
    ------
    SspError
        If a file is missing or fails schema validation, an element is not supported, the
        system is inconsistent (:func:`check_system`), or `parameter_set` names no set.
    """
    path = Path(path)
    if path.is_file() and zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            if SSD_FILENAME not in names:
                raise SspError(f"no {SSD_FILENAME} at the archive root", path)

            def read_member(member: str) -> bytes | None:
                return read_limited_member(zf, member, str(path)) if member in names else None

            return _read_from(read_member, str(path), f"{path}!", parameter_set=parameter_set)
    if path.is_dir():
        base, ssd_name = path, SSD_FILENAME
    elif path.is_file():
        base, ssd_name = path.parent, path.name
    else:
        raise SspError("no such file or folder", path)

    def read_file(member: str) -> bytes | None:
        f = base / member
        return f.read_bytes() if f.is_file() else None

    if read_file(ssd_name) is None:
        raise SspError(f"no {ssd_name} in the folder", path)
    return _read_from(read_file, str(path), f"{base}{os.sep}", ssd_name, parameter_set)


def _read_from(read, origin: str, label: str, ssd_name: str = SSD_FILENAME,
               parameter_set: str | None = None) -> System:
    ssd_file = label + ssd_name
    root = validate_ssd(read(ssd_name), file=ssd_file, interop=False)
    system, raw_bindings, problems = _parse(root)
    if problems:
        raise SspError(problems, ssd_file)
    bindings: dict[str, tuple[ParameterBinding, ...]] = {}
    for cname, raw in raw_bindings.items():
        resolved = []
        for i, (source, inline) in enumerate(raw):
            if source is not None:
                member = _safe_member(source, f"component {cname!r}: binding", ssd_file)
                data = read(member)
                if data is None:
                    raise SspError(
                        f"component {cname!r}: parameter binding source {source!r} not found",
                        ssd_file,
                    )
                pset = read_ssv(data, file=label + member)
            else:
                where = f"{ssd_file} (component {cname!r}, inline ParameterValues {i + 1})"
                pset = read_ssv(etree.tostring(inline), file=where)
            resolved.append(ParameterBinding(pset, source))
        bindings[cname] = tuple(resolved)
    system = System(
        system.name, system.components, system.connections, system.experiment,
        select_parameters(bindings, parameter_set, ssd_file), origin=origin,
        bindings=bindings, units=system.units, selected_set=parameter_set,
    )
    check_system(system, file=ssd_file)
    return system


def select_parameters(
    bindings: dict[str, tuple[ParameterBinding, ...]], name: str | None, file: str | None = None,
) -> dict[str, ParameterSet]:
    """Per component, the values of the selected bindings merged in document order.

    Parameters
    ----------
    bindings : dict
        Component -> its bindings (``System.bindings``).
    name : str or None
        Parameter-set name to select; None: every binding.

    Raises
    ------
    SspError
        If `name` is not the name of any binding's parameter set.
    """
    if name is not None:
        known = []
        for bs in bindings.values():
            known += [b.parameter_set.name for b in bs if b.parameter_set.name not in known]
        if name not in known:
            have = ", ".join(repr(k) for k in known) or "none"
            raise SspError(f"parameter set {name!r} not found; the archive's parameter sets: "
                           f"{have}", file)
    merged = {}
    for cname, bs in bindings.items():
        chosen = [b.parameter_set for b in bs if name is None or b.parameter_set.name == name]
        if not chosen:
            continue
        if len(chosen) == 1:
            merged[cname] = chosen[0]
            continue
        values: dict[str, tuple[str, Any]] = {}
        units: dict[str, str] = {}
        for ps in chosen:
            for k, v in ps.values.items():
                values[k] = v
                units.pop(k, None)
            units.update(ps.units)
        label = "+".join(dict.fromkeys(ps.name for ps in chosen))
        merged[cname] = ParameterSet(label, values, units)
    return merged
