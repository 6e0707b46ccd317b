"""The modelDescription.xml of every FMU of the component set (FMI 2.0 Co-Simulation).

pythonfmu writes the variables and a ModelStructure; this module completes what it leaves out:

- ``unit``/``displayUnit``/``min``/``max`` on every Real (:class:`_UnitReal`; pythonfmu's
  ``Real`` has none of them) and the start value written as the shortest exact round trip;
- a ``<UnitDefinitions>`` block: every unit used with its SI base-unit exponents
  (:data:`BASE_UNITS`) and display unit (:data:`DISPLAY_UNITS`);
- ``ModelStructure`` rewritten with ``Outputs`` dependencies (empty = no direct feedthrough) and
  ``InitialUnknowns``, so ``fmpy validate`` reports no problem;
- ``canHandleVariableCommunicationStepSize="false"``: a communication step must be an integer
  multiple of the internal step (the fixed-step guard of :class:`fmu_base.FoilSlave`).

:class:`ModelDescription` is the mixin of :class:`fmu_base.FoilSlave` that writes it.
"""

from __future__ import annotations

import math
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Real

# Unit name -> SI base-unit exponents (FMI 2.0 BaseUnit attributes).
BASE_UNITS = {
    "1": {},
    "m": {"m": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "m/s": {"m": 1, "s": -1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad/s2": {"rad": 1, "s": -2},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/m": {"m": -1},
    "rad/m": {"rad": 1, "m": -1},
    "m/s3": {"m": 1, "s": -3},
    "rad/s3": {"rad": 1, "s": -3},
    "m.s": {"m": 1, "s": 1},
    # fractional orders: non-integer exponents (alpha is a parameter), so no BaseUnit element
    "m/s^alpha": None,
    "rad/s^alpha": None,
    "m/s^(1+alpha)": None,
}
# Display units: unit -> (display unit, factor) with display = factor * value.
DISPLAY_UNITS = {
    "rad": ("deg", 180.0 / math.pi),
    "rad/s": ("deg/s", 180.0 / math.pi),
}


class _UnitReal(Real):
    """pythonfmu Real with unit, displayUnit, min and max attributes."""

    def __init__(self, name, unit, low, high, **kwargs):
        super().__init__(name, **kwargs)
        self._unit = unit
        self._low = low
        self._high = high

    def to_xml(self) -> Element:
        node = super().to_xml()
        real = node.find("Real")
        if self.start is not None:  # repr: shortest exact round trip (pythonfmu writes %.16g)
            real.set("start", repr(float(self.start)))
        if self._unit != "1":
            real.set("unit", self._unit)
            if self._unit in DISPLAY_UNITS:
                real.set("displayUnit", DISPLAY_UNITS[self._unit][0])
        if self._low is not None and math.isfinite(self._low):
            real.set("min", f"{self._low:.16g}")
        if self._high is not None and math.isfinite(self._high):
            real.set("max", f"{self._high:.16g}")
        return node


class ModelDescription:
    """Mixin of :class:`fmu_base.FoilSlave`: its modelDescription from pythonfmu's, completed.

    Uses the slave's ``VARIABLES`` (fmu_variables.Var records) and pythonfmu's ``vars`` (the
    registered variables in value-reference order, which gives the 1-based indices)."""

    def to_xml(self, model_options=None) -> Element:
        root = super().to_xml(model_options or {})
        # communication steps must be integer multiples of the internal step (_check_step)
        root.find("CoSimulation").set("canHandleVariableCommunicationStepSize", "false")
        self._add_unit_definitions(root)
        self._rewrite_model_structure(root)
        return root

    def _add_unit_definitions(self, root: Element) -> None:
        used = sorted({v.unit for v in self.VARIABLES if v.fmi_type == "Real" and v.unit != "1"})
        if not used:
            return
        units = Element("UnitDefinitions")
        for name in used:
            unit = SubElement(units, "Unit", {"name": name})
            if BASE_UNITS[name] is not None:
                SubElement(unit, "BaseUnit", {k: str(e) for k, e in BASE_UNITS[name].items()})
            if name in DISPLAY_UNITS:
                display, factor = DISPLAY_UNITS[name]
                SubElement(unit, "DisplayUnit", {"name": display, "factor": f"{factor:.16g}"})
        position = list(root).index(root.find("CoSimulation")) + 1
        root.insert(position, units)

    def _rewrite_model_structure(self, root: Element) -> None:
        index = {var.name: i + 1 for i, var in enumerate(self.vars.values())}
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = [v for v in self.VARIABLES if v.causality == "output"]
        if not outputs:
            return
        out_node = SubElement(structure, "Outputs")
        init_node = SubElement(structure, "InitialUnknowns")
        for var in outputs:
            deps = " ".join(str(index[d]) for d in var.depends)
            attrib = {"index": str(index[var.name]), "dependencies": deps}
            if deps:
                attrib["dependenciesKind"] = " ".join("dependent" for _ in var.depends)
            SubElement(out_node, "Unknown", attrib)
            SubElement(init_node, "Unknown", {"index": str(index[var.name])})
