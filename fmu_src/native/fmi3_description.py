"""The FMI 3.0 side of the native build: modelDescription.xml, sources/buildDescription.xml.

Both FMUs' FMI 3.0 variables are those of the FMI 2.0 native FMUs (same names, value
references, defaults, ranges, units and descriptions, all from :mod:`fiac.core.parameters`
through the native variable table), plus what FMI 3.0 adds: the ``independent`` variable
``time`` and, in the controller, the 81 network weights as one Float64 array output
``theta_hat``. Nothing here is specific to a platform; the binaries are built elsewhere.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from xml.etree import ElementTree as ET

#: FMI 2.0 type names of fiac.core.parameters -> FMI 3.0 element names.
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

#: Value reference of the independent variable (every FMU), and of theta_hat (controller).
TIME_VR = 0
THETA_HAT = "theta_hat"
THETA_HAT_DESCRIPTION = "The 81 weights Θ̂ of the BIAS-RBFNN (33), node by node"

#: The sources' C dialect (buildDescription's SourceFileSet language).
LANGUAGE = "C99"


@dataclass(frozen=True)
class Variable:
    """One FMI variable of a native FMU, as both FMI versions describe it."""

    name: str
    value_reference: int
    kind: str  # Real, Integer or Boolean (the declaration's FMI 2.0 type)
    causality: str  # parameter, input, output or independent
    variability: str  # fixed, tunable or continuous
    description: str
    unit: str = ""
    start: float | int | bool | None = None
    minimum: float | None = None
    maximum: float | None = None
    dimension: int | None = None  # an array's length (theta_hat)


def _text(value: float | int | bool, kind: str) -> str:
    if kind == "Boolean":
        return "true" if value else "false"
    return str(int(value)) if kind == "Integer" else repr(float(value))


def _variable_element(variable: Variable) -> ET.Element:
    element = ET.Element(FMI3_TYPES[variable.kind], name=variable.name,
                         valueReference=str(variable.value_reference))
    if variable.description:
        element.set("description", variable.description)
    element.set("causality", variable.causality)
    element.set("variability", variable.variability)
    if variable.unit:
        element.set("unit", variable.unit)
    if variable.start is not None:
        element.set("start", _text(variable.start, variable.kind))
    if variable.kind != "Boolean":
        for attribute, bound in (("min", variable.minimum), ("max", variable.maximum)):
            if bound is not None:
                element.set(attribute, _text(bound, variable.kind))
    if variable.dimension is not None:
        ET.SubElement(element, "Dimension", start=str(variable.dimension))
    return element


def model_description(model_name: str, description: str, token: str, version: str,
                      variables: Sequence[Variable], feedthrough: bool,
                      units: Iterable[tuple[str, dict[str, int]]],
                      default_experiment: dict[str, float]) -> bytes:
    """The FMI 3.0 modelDescription.xml of a co-simulation FMU without event mode.

    ``units`` gives each unit with the exponents of its base units; ``feedthrough`` says
    whether the outputs depend on the inputs at the same instant (the controller).
    """
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=model_name,
                      description=description, instantiationToken=token,
                      generationTool="fiac build_fmu.py (fmu_src/native)", version=version,
                      variableNamingConvention="flat")
    ET.SubElement(root, "CoSimulation", modelIdentifier=model_name,
                  needsExecutionTool="false", canBeInstantiatedOnlyOncePerProcess="false",
                  canGetAndSetFMUState="true", canSerializeFMUState="true",
                  canHandleVariableCommunicationStepSize="true", hasEventMode="false",
                  providesIntermediateUpdate="false",
                  canReturnEarlyAfterIntermediateUpdate="false")
    units = list(units)
    if units:
        definitions = ET.SubElement(root, "UnitDefinitions")
        for name, exponents in units:
            unit = ET.SubElement(definitions, "Unit", name=name)
            if exponents:
                ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    categories = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusError", "Invalid values and failed calls (fmi3Error)"),
                       ("logStatusDiscard", "Steps that cannot be taken (fmi3Discard)")):
        ET.SubElement(categories, "Category", name=name, description=text)
    ET.SubElement(root, "DefaultExperiment",
                  {k: repr(float(v)) for k, v in default_experiment.items()})
    model_variables = ET.SubElement(root, "ModelVariables")
    for variable in variables:
        model_variables.append(_variable_element(variable))

    inputs = [v.value_reference for v in variables if v.causality == "input"]
    knowns = [v.value_reference for v in variables if v.causality == "parameter"]
    output_dependencies = " ".join(map(str, inputs if feedthrough else []))
    initial_dependencies = " ".join(map(str, (inputs if feedthrough else []) + knowns))
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    for tag, dependencies in (("Output", output_dependencies),
                              ("InitialUnknown", initial_dependencies)):
        for variable in outputs:
            ET.SubElement(structure, tag, valueReference=str(variable.value_reference),
                          dependencies=dependencies)
    ET.indent(root, space="  ")
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + ET.tostring(root, encoding="unicode").encode("utf-8") + b"\n")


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
