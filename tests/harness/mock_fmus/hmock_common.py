"""Shared helper of the harness mock FMUs: declare output dependencies in modelDescription.xml.

pythonfmu 0.7.0 writes ``ModelStructure/Outputs`` without ``dependencies`` (meaning "may depend
on every input") and no ``InitialUnknowns``; the master orders components from the
dependencies, so each mock states them. This file is packed byte-identical into every mock FMU.
"""

from xml.etree.ElementTree import SubElement


def set_dependencies(root, slave, deps):
    """Rewrite ModelStructure: deps maps output name -> list of input names it depends on."""
    index = {v.name: i + 1 for i, v in enumerate(slave.vars.values())}
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = SubElement(structure, "Outputs")
    initial = SubElement(structure, "InitialUnknowns")
    for name, inputs in deps.items():
        deps_text = " ".join(str(index[i]) for i in inputs)
        attrib = {"index": str(index[name]), "dependencies": deps_text}
        SubElement(outputs, "Unknown", attrib)
        SubElement(initial, "Unknown", dict(attrib))
    return root
