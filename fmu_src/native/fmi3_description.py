"""The FMI 3.0 side of the native build: modelDescription.xml, sources/buildDescription.xml.

Both FMUs' FMI 3.0 variables are those of the FMI 2.0 native FMUs (same names, value
references, defaults, ranges, units and descriptions, all from :mod:`fiac.core.parameters`
through the native variable table), plus what FMI 3.0 adds: the ``independent`` variable
``time`` and, in the controller, the 81 network weights as one Float64 array output
``theta_hat``. Nothing here is specific to a platform; the binaries are built elsewhere.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence
from xml.etree import ElementTree as ET

from generate import MODELS, Variable, guid, variables

from fiac.core.parameters import CONTROLLER, signals
from fiac.core.rbfnn import NODES

#: FMI 2.0 type names of fiac.core.parameters -> FMI 3.0 element names.
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

#: The controller's array output (FMI 3.0 only): name, field of the core struct, length.
THETA_HAT = ("theta_hat", "theta_hat", NODES)
THETA_HAT_DESCRIPTION = "The 81 weights Θ̂ of the BIAS-RBFNN (33), node by node"

#: The sources' C dialect (buildDescription's SourceFileSet language).
LANGUAGE = "C99"


def time_value_reference(fmu: str) -> int:
    """The value reference of ``time``: the first after the FMI 2.0 variables."""
    return len(variables(fmu))


def arrays(fmu: str) -> list[tuple[str, int, str, int]]:
    """The array variables of ``fmu``: (name, value reference, core field, length)."""
    if fmu != CONTROLLER:
        return []
    name, field, length = THETA_HAT
    return [(name, time_value_reference(fmu) + 1, field, length)]


def instantiation_token(fmu: str) -> str:
    """The FMI 3.0 instantiationToken: derived from the FMI 2.0 GUID (which hashes the shared
    variable table) and the variables FMI 3.0 adds."""
    extra = repr((time_value_reference(fmu), arrays(fmu)))
    return "{" + str(uuid.uuid5(uuid.UUID(guid(fmu).strip("{}")), "fmi3:" + extra)) + "}"


def fmi3_variables(fmu: str) -> list[tuple[Variable, int | None]]:
    """Every FMI 3.0 variable of ``fmu`` with its array length (None for a scalar): the FMI
    2.0 variables, ``time``, and the arrays."""
    table: list[tuple[Variable, int | None]] = [(v, None) for v in variables(fmu)]
    table.append((Variable("time", time_value_reference(fmu), "Real", "independent",
                           "continuous", None, None, None, "s", "Simulation time"), None))
    for name, value_reference, _, length in arrays(fmu):
        table.append((Variable(name, value_reference, "Real", "output", "continuous", None,
                               None, None, "", THETA_HAT_DESCRIPTION), length))
    return table


def _text(value: float | int | bool, kind: str) -> str:
    if kind == "Boolean":
        return "true" if value else "false"
    return str(int(value)) if kind == "Integer" else repr(float(value))


def _variable_element(variable: Variable, length: int | None) -> ET.Element:
    element = ET.Element(FMI3_TYPES[variable.kind], name=variable.name,
                         valueReference=str(variable.value_reference))
    if variable.description:
        element.set("description", variable.description)
    element.set("causality", variable.causality)
    element.set("variability", variable.variability)
    if variable.unit:
        element.set("unit", variable.unit)
    if variable.start is not None and variable.causality in ("input", "parameter"):
        element.set("start", _text(variable.start, variable.kind))
    if variable.kind != "Boolean":
        for attribute, bound in (("min", variable.minimum), ("max", variable.maximum)):
            if bound is not None:
                element.set(attribute, _text(bound, variable.kind))
    if length is not None:
        ET.SubElement(element, "Dimension", start=str(length))
    return element


def model_description(fmu: str, description: str, version: str,
                      base_units: Callable[[str], dict[str, int]],
                      default_experiment: dict[str, float]) -> bytes:
    """The FMI 3.0 modelDescription.xml of the native ``fmu``: co-simulation without event
    mode or early return; ``base_units(unit)`` gives the exponents of a unit's base units."""
    identifier = MODELS[fmu][0]
    table = fmi3_variables(fmu)
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=identifier,
                      description=description, instantiationToken=instantiation_token(fmu),
                      generationTool="fiac build_fmu.py (fmu_src/native)", version=version,
                      variableNamingConvention="flat")
    ET.SubElement(root, "CoSimulation", modelIdentifier=identifier,
                  needsExecutionTool="false", canBeInstantiatedOnlyOncePerProcess="false",
                  canGetAndSetFMUState="true", canSerializeFMUState="true",
                  canHandleVariableCommunicationStepSize="true", hasEventMode="false",
                  providesIntermediateUpdate="false",
                  canReturnEarlyAfterIntermediateUpdate="false")
    units = sorted({v.unit for v, _ in table if v.unit})
    if units:
        definitions = ET.SubElement(root, "UnitDefinitions")
        for name in units:
            unit = ET.SubElement(definitions, "Unit", name=name)
            exponents = base_units(name)
            if exponents:
                ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    categories = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusError", "Invalid values and calls (fmi3Error)"),
                       ("logStatusDiscard", "Steps that cannot be taken (fmi3Discard)"),
                       ("logStatusWarning", "Valid but doubtful parameter values")):
        ET.SubElement(categories, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment",
                  {k: repr(float(v)) for k, v in default_experiment.items()})
    model_variables = ET.SubElement(root, "ModelVariables")
    for variable, length in table:
        model_variables.append(_variable_element(variable, length))

    # The controller's outputs depend on its inputs at the same instant (direct feedthrough);
    # the plant's do not. Initial values depend on those and on every parameter.
    names = {s.name for s in signals(fmu, "input")}
    inputs = [v.value_reference for v, _ in table if v.causality == "input"] \
        if fmu == CONTROLLER else []
    parameters = [v.value_reference for v, _ in table if v.causality == "parameter"]
    assert fmu != CONTROLLER or {v.name for v, _ in table if v.causality == "input"} == names
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v, _ in table if v.causality == "output"]
    for tag, dependencies in (("Output", inputs), ("InitialUnknown", inputs + parameters)):
        for variable in outputs:
            ET.SubElement(structure, tag, valueReference=str(variable.value_reference),
                          dependencies=" ".join(map(str, dependencies)))
    ET.indent(root, space="  ")
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + ET.tostring(root, encoding="unicode").encode("utf-8") + b"\n")


def c_source(fmu: str) -> str:
    """``fmi3_variables.c`` of ``fmu``: what fmi3_cs.c adds to the shared variable table (the
    instantiation token, the value reference of time, the array variables)."""
    _, prefix, _, core = MODELS[fmu]
    rows = [f'    {{"{name}", {vr}, offsetof({core}, {field}), {length}}},'
            for name, vr, field, length in arrays(fmu)]
    return "\n".join([
        "/* Generated by fmu_src/native/fmi3_description.py: do not edit. */",
        "#include <stddef.h>", "", f'#include "{prefix}.h"', '#include "fmi3_model.h"', "",
        *(["static const Fmi3Array ARRAYS[] = {", *rows, "};", ""] if rows else []),
        "const Fmi3Model FMI3_MODEL = {",
        f'    "{instantiation_token(fmu)}", {time_value_reference(fmu)},',
        f"    {'ARRAYS' if rows else 'NULL'}, {len(rows)}}};", ""])


def build_description(model_identifier: str, source_files: Sequence[str]) -> bytes:
    """sources/buildDescription.xml (FMI 3.0, section 2.5.2): one build configuration of the
    model identifier compiling ``source_files`` (paths relative to ``sources/``) as C99."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier,
                                  description="The FMI 3.0 co-simulation binary; link with the "
                                  "C math library (-lm) where it is a library of its own")
    file_set = ET.SubElement(configuration, "SourceFileSet", language=LANGUAGE)
    for name in source_files:
        ET.SubElement(file_set, "SourceFile", name=name)
    ET.SubElement(configuration, "Library", name="m", external="true",
                  description="The C math library (libm on Linux, part of the C runtime on "
                  "Windows and macOS)")
    ET.indent(root, space="  ")
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + ET.tostring(root, encoding="unicode").encode("utf-8") + b"\n")
