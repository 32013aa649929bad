"""Build the FMI 2.0 co-simulation FMUs models/FIACController.fmu and models/FIACPlant.fmu,
and the SSP package models/FIACLoop.ssp of the closed loop.

Usage: ``python build_fmu.py [OUTPUT_DIR]`` (idempotent, no network). Each FMU is built by
pythonfmu from its script in ``fmu_src/python/`` and carries in ``resources/`` the shared wrapper
module ``fmu_src/python/fiac_fmi.py`` and the standard-library-only core, :mod:`fiac.core`
(:data:`SHIPPED_MODULES`; the build fails if one of them imports anything else). The
modelDescription.xml written by pythonfmu is then completed from :mod:`fiac.core.parameters`:
units and UnitDefinitions, min/max of the parameters, ModelStructure (output dependencies and
InitialUnknowns), DefaultExperiment and the FMU-state capabilities. The SSP package holds both
FMUs, their connections and one parameter set per case of Table 2 (:mod:`fiac.ssp`).

The native C FMUs go to ``native/2.0/`` (FMI 2.0, :mod:`fmu_src.native.build_native`) and
``native/3.0/`` (FMI 3.0, :mod:`fmu_src.native.fmi3_build`, which also adds the win64 binaries
to both when MinGW-w64 is installed).
"""

from __future__ import annotations

import ast
import re
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Iterable
from pathlib import Path
from xml.etree import ElementTree as ET

from fiac.core.parameters import for_fmu, signals
from fmu_src.native.build_native import NativeBuildError
from fmu_src.native.build_native import build as build_native
from fmu_src.native.fmi3_build import build as build_native_fmi3

ROOT = Path(__file__).resolve().parent
PACKAGE_DIR = ROOT / "fiac" / "core"
FMU_SRC = ROOT / "fmu_src" / "python"
SHARED_MODULE = FMU_SRC / "fiac_fmi.py"

#: The FMUs: component of :mod:`fiac.core.parameters` -> wrapper script.
SCRIPTS = {"controller": FMU_SRC / "FIACController.py", "plant": FMU_SRC / "FIACPlant.py"}

#: Modules of fiac/core/ shipped in the FMUs: the core, which uses the standard library only.
SHIPPED_MODULES = ("__init__", "errors", "parameters", "bounds", "transformation", "observer",
                   "rbfnn", "dynamic_signal", "controller", "plant", "disturbances")

#: Third-party packages the wrapper code (scripts and fiac_fmi) may import: pythonfmu itself is
#: copied into every FMU by its builder.
WRAPPER_PACKAGES = frozenset({"pythonfmu", "fiac_fmi"})

#: Attributes of CoSimulation (passed to pythonfmu and enforced afterwards).
CAPABILITIES = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}

DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": 20.0, "stepSize": 1e-3}

#: SI base units and the base units FMI 2.0's BaseUnit element knows.
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

# Order of the children of fmiModelDescription in the FMI 2.0 schema.
_ROOT_ORDER = ("ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions",
               "LogCategories", "DefaultExperiment", "VendorAnnotations", "ModelVariables",
               "ModelStructure")


class BuildError(RuntimeError):
    """The FMUs cannot be built as they are (a shipped module with a forbidden import, ...)."""


# --------------------------------------------------------------------------------------------
# What is shipped.

def imported_modules(source: Path) -> set[str]:
    """Dotted names ``source`` imports; ``from a import b`` gives ``a.b`` (b may be a module),
    relative imports are taken as imports from ``fiac.core``."""
    tree = ast.parse(source.read_text(encoding="utf-8"), filename=str(source))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            module = f"fiac.core.{node.module}" if node.level and node.module else \
                "fiac.core" if node.level else node.module or ""
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def check_imports(source: Path, allowed: Iterable[str] = (),
                  package_dir: Path = PACKAGE_DIR) -> None:
    """Raise BuildError unless ``source`` imports only the standard library, the shipped
    modules of fiac (in ``package_dir``) and the top-level packages in ``allowed``."""
    allowed = {"__future__", *allowed}
    for name in sorted(imported_modules(source)):
        parts = name.split(".")
        if parts[:2] == ["fiac", "core"]:
            if len(parts) == 2 or parts[2] in SHIPPED_MODULES:
                continue
            is_module = (package_dir / f"{parts[2]}.py").is_file() or \
                (package_dir / parts[2]).is_dir()
            if not is_module:  # a name defined in fiac/core/__init__.py
                continue
        elif parts[0] in sys.stdlib_module_names or parts[0] in allowed:
            continue
        raise BuildError(f"{source} imports {name!r}, which is not shipped in the FMUs "
                         "(only the standard library and the modules "
                         f"{', '.join(SHIPPED_MODULES)} of fiac.core are)")


def shipped_files() -> list[Path]:
    """The modules of fiac/core/ that go into the FMUs, each checked to import nothing else."""
    files = []
    for name in SHIPPED_MODULES:
        path = PACKAGE_DIR / f"{name}.py"
        if not path.is_file():
            raise BuildError(f"{path} is missing: the FMUs need it")
        check_imports(path)
        files.append(path)
    return files


# --------------------------------------------------------------------------------------------
# The modelDescription.xml.

def base_unit_exponents(unit: str) -> dict[str, int]:
    """Exponents of the base units of ``unit``, written as ``a*b/c`` (e.g. ``rad/s``, ``1/s``).

    Units that are not products and quotients of base units give an empty dict (then the
    UnitDefinition has no BaseUnit).
    """
    numerator, _, denominator = unit.partition("/")
    exponents: dict[str, int] = {}
    for part, sign in ((numerator, 1), (denominator, -1)):
        for factor in filter(None, re.split(r"[*.]", part)):
            name, _, power = factor.partition("^")
            if name == "1" and not power:
                continue
            if name not in _BASE_UNITS or (power and not power.lstrip("-").isdigit()):
                return {}
            exponents[name] = exponents.get(name, 0) + sign * int(power or 1)
    return {name: value for name, value in exponents.items() if value}


def _number(value: float, kind: str) -> str:
    return str(int(value)) if kind == "Integer" else repr(float(value))


def _insert_child(root: ET.Element, child: ET.Element) -> None:
    """Insert ``child`` into the model description where the FMI 2.0 schema puts it."""
    rank = _ROOT_ORDER.index(child.tag)
    position = len(root)
    for index, existing in enumerate(root):
        if existing.tag in _ROOT_ORDER and _ROOT_ORDER.index(existing.tag) > rank:
            position = index
            break
    root.insert(position, child)


def _replace_child(root: ET.Element, tag: str) -> ET.Element:
    for old in root.findall(tag):
        root.remove(old)
    new = ET.Element(tag)
    _insert_child(root, new)
    return new


def complete_model_description(xml: bytes, fmu: str) -> bytes:
    """pythonfmu's modelDescription.xml of ``fmu``, completed from :mod:`fiac.core.parameters`."""
    root = ET.fromstring(xml)
    declared = {p.name: p for p in for_fmu(fmu)}
    units = {s.name: s.unit for s in (*signals(fmu, "input"), *signals(fmu, "output"))}
    units.update({p.name: p.unit for p in declared.values()})

    cosimulation = root.find("CoSimulation")
    for name, value in CAPABILITIES.items():
        cosimulation.set(name, str(value).lower())

    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {v.get("name"): i + 1 for i, v in enumerate(variables)}
    for variable in variables:
        name = variable.get("name")
        kind = variable[0]
        if units.get(name):
            kind.set("unit", units[name])
        parameter = declared.get(name)
        if parameter is not None and parameter.kind != "Boolean":
            for attribute, bound in (("min", parameter.minimum), ("max", parameter.maximum)):
                if bound is not None:
                    kind.set(attribute, _number(bound, parameter.kind))
    unknown_names = set(index) - set(units)
    if unknown_names:
        raise BuildError(f"variables of the {fmu} FMU not declared in fiac.core.parameters: "
                         f"{sorted(unknown_names)}")

    used_units = sorted({unit for unit in units.values() if unit})
    if used_units:
        definitions = _replace_child(root, "UnitDefinitions")
        for unit in used_units:
            element = ET.SubElement(definitions, "Unit", name=unit)
            exponents = base_unit_exponents(unit)
            if exponents:
                ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in exponents.items()})

    experiment = _replace_child(root, "DefaultExperiment")
    for name, value in DEFAULT_EXPERIMENT.items():
        experiment.set(name, repr(value))

    # Outputs depend on the inputs at the same instant only where the FMU has a direct
    # feedthrough (the controller); initial values depend on the inputs there and on the
    # parameters (all initial="exact") in both.
    feedthrough = _wrapper_class(fmu).direct_feedthrough
    inputs = [str(index[s.name]) for s in signals(fmu, "input")] if feedthrough else []
    parameters = [str(index[p.name]) for p in declared.values()]
    structure = _replace_child(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for signal in signals(fmu, "output"):
        ET.SubElement(outputs, "Unknown", index=str(index[signal.name]),
                      dependencies=" ".join(inputs))
        ET.SubElement(initial, "Unknown", index=str(index[signal.name]),
                      dependencies=" ".join(inputs + parameters))

    ET.indent(root, space="  ")
    return (b'<?xml version="1.0" encoding="UTF-8"?>\n'
            + ET.tostring(root, encoding="unicode").encode("utf-8") + b"\n")


def _wrapper_class(fmu: str) -> type:
    """The wrapper class of ``fmu`` (imported from fmu_src/python/)."""
    import importlib

    if str(FMU_SRC) not in sys.path:
        sys.path.insert(0, str(FMU_SRC))
    script = SCRIPTS[fmu]
    return getattr(importlib.import_module(script.stem), script.stem)


def _rewrite_model_description(fmu_file: Path, fmu: str) -> None:
    """Replace modelDescription.xml inside ``fmu_file`` by its completed version."""
    temporary = fmu_file.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(fmu_file) as source, \
            zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = complete_model_description(data, fmu)
            target.writestr(item, data, compress_type=zipfile.ZIP_DEFLATED)
    temporary.replace(fmu_file)


# --------------------------------------------------------------------------------------------
# Building.

def build(output_dir: str | Path = "models") -> list[Path]:
    """Build both FMUs and the SSP package of the closed loop (:func:`fiac.ssp.write_ssp`)
    into ``output_dir`` (relative paths are taken from the repository root); return their
    paths, the FMUs first."""
    from pythonfmu.builder import FmuBuilder

    from fiac.ssp import SSP_NAME, write_ssp

    output_dir = Path(output_dir)
    if not output_dir.is_absolute():
        output_dir = ROOT / output_dir
    output_dir.mkdir(parents=True, exist_ok=True)
    package_files = shipped_files()
    for script in (*SCRIPTS.values(), SHARED_MODULE):
        check_imports(script, WRAPPER_PACKAGES)

    built = []
    with tempfile.TemporaryDirectory(prefix="fiac_fmu_") as staging:
        package = Path(staging, "fiac")
        core = package / "core"
        core.mkdir(parents=True)
        (package / "__init__.py").write_text('"""The part of fiac an FMU carries: fiac.core."""\n')
        for path in package_files:
            shutil.copy2(path, core / path.name)
        for fmu, script in SCRIPTS.items():
            fmu_file = output_dir / f"{script.stem}.fmu"
            fmu_file.unlink(missing_ok=True)
            result = Path(FmuBuilder.build_FMU(
                script, dest=fmu_file, project_files=[SHARED_MODULE, package],
                **CAPABILITIES))
            _rewrite_model_description(result, fmu)
            built.append(result)
    fmus = dict(zip(SCRIPTS, built, strict=True))
    built.append(write_ssp(fmus["plant"], fmus["controller"], output_dir / SSP_NAME))
    built += build_native(output_dir)  # models/native/2.0: the native FMUs and their SSP
    built += build_native_fmi3(output_dir)  # models/native/3.0, and win64 binaries in both
    return built


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python build_fmu.py [OUTPUT_DIR]``."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) > 1 or (argv and argv[0].startswith("-")):
        print("usage: python build_fmu.py [OUTPUT_DIR]", file=sys.stderr)
        return 2
    try:
        paths = build(argv[0] if argv else "models")
    except (BuildError, NativeBuildError) as error:
        print(f"build_fmu: {error}", file=sys.stderr)
        return 1
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
