"""build_fmu.py: what goes into the FMUs and what their modelDescription.xml declares."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import build_fmu
from fiac.core.parameters import for_fmu, signals

FMUS = ("controller", "plant")


def _xml(path: Path) -> ET.Element:
    with zipfile.ZipFile(path) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


@pytest.mark.parametrize("fmu", FMUS)
def test_validate_reports_no_problem(fmu_paths: dict[str, Path], harness, fmu: str) -> None:
    assert validate_fmu(str(fmu_paths[fmu])) == []
    result = harness.run_fmpy("validate", str(fmu_paths[fmu]))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "No problems found" in result.stdout


@pytest.mark.parametrize("fmu", FMUS)
def test_info_cli(fmu_paths: dict[str, Path], harness, fmu: str) -> None:
    result = harness.run_fmpy("info", str(fmu_paths[fmu]))
    assert result.returncode == 0, result.stderr
    assert "Co-Simulation" in result.stdout
    for signal in signals(fmu, "output"):
        assert signal.name in result.stdout


@pytest.mark.parametrize("fmu", FMUS)
def test_variables_are_generated_from_the_declarations(fmu_paths: dict[str, Path],
                                                       fmu: str) -> None:
    description = read_model_description(str(fmu_paths[fmu]))
    variables = {v.name: v for v in description.modelVariables}
    expected = [s.name for s in signals(fmu, "input")] + \
        [s.name for s in signals(fmu, "output")] + [p.name for p in for_fmu(fmu)]
    assert [v.name for v in description.modelVariables] == expected
    for causality in ("input", "output"):
        for signal in signals(fmu, causality):
            variable = variables[signal.name]
            assert (variable.causality, variable.type, variable.variability) == \
                (causality, "Real", "continuous")
            assert variable.description == signal.description
    for parameter in for_fmu(fmu):
        variable = variables[parameter.name]
        assert variable.causality == "parameter"
        assert variable.type == parameter.kind
        assert variable.variability == ("tunable" if parameter.tunable else "fixed")
        assert variable.description == parameter.description
        assert variable.unit == (parameter.unit or None)
        if parameter.kind == "Boolean":
            assert variable.start == str(parameter.default).lower()
            assert variable.min is None and variable.max is None
        else:
            assert float(variable.start) == parameter.default
            assert float(variable.min) == parameter.minimum
            assert float(variable.max) == parameter.maximum
            assert parameter.minimum <= parameter.default <= parameter.maximum
    units = {unit.name for unit in description.unitDefinitions}
    assert units == {v.unit for v in description.modelVariables if v.unit}


def test_integer_and_boolean_parameters(fmu_paths: dict[str, Path]) -> None:
    controller = {v.name: v for v in
                  read_model_description(str(fmu_paths["controller"])).modelVariables}
    plant = {v.name: v for v in read_model_description(str(fmu_paths["plant"])).modelVariables}
    assert controller["formulation"].type == "Integer"
    assert (controller["formulation"].min, controller["formulation"].max) == ("1", "2")
    assert controller["use_rbfnn"].type == "Boolean"
    assert plant["disturbance_case"].type == "Integer"
    assert (plant["disturbance_case"].min, plant["disturbance_case"].max) == ("0", "3")


@pytest.mark.parametrize("fmu", FMUS)
def test_model_structure(fmu_paths: dict[str, Path], fmu: str) -> None:
    description = read_model_description(str(fmu_paths[fmu]))
    inputs = {s.name for s in signals(fmu, "input")}
    outputs = [s.name for s in signals(fmu, "output")]
    assert [u.variable.name for u in description.outputs] == outputs
    assert [u.variable.name for u in description.initialUnknowns] == outputs
    for unknown in description.outputs:
        dependencies = {v.name for v in unknown.dependencies}
        # The controller's outputs depend on x1, x2 directly; the plant's do not on u.
        assert dependencies == (inputs if fmu == "controller" else set())
    parameters = {p.name for p in for_fmu(fmu)}
    for unknown in description.initialUnknowns:
        dependencies = {v.name for v in unknown.dependencies}
        assert dependencies == parameters | (inputs if fmu == "controller" else set())


@pytest.mark.parametrize("fmu", FMUS)
def test_experiment_and_capabilities(fmu_paths: dict[str, Path], fmu: str) -> None:
    description = read_model_description(str(fmu_paths[fmu]))
    experiment = description.defaultExperiment
    assert (experiment.startTime, experiment.stopTime, experiment.stepSize) == \
        ("0.0", "20.0", "0.001")
    cosimulation = description.coSimulation
    assert cosimulation.canGetAndSetFMUstate and cosimulation.canSerializeFMUstate
    assert cosimulation.canHandleVariableCommunicationStepSize
    assert cosimulation.modelIdentifier == build_fmu.SCRIPTS[fmu].stem
    root = _xml(fmu_paths[fmu])
    order = [child.tag for child in root]
    assert order == sorted(order, key=build_fmu._ROOT_ORDER.index)


@pytest.mark.parametrize("fmu", FMUS)
def test_resources_hold_the_standard_library_core(fmu_paths: dict[str, Path], fmu: str) -> None:
    script = build_fmu.SCRIPTS[fmu]
    with zipfile.ZipFile(fmu_paths[fmu]) as archive:
        names = set(archive.namelist())
        shipped = {n.split("/")[-1][:-3] for n in names
                   if n.startswith("resources/fiac/core/")}
        assert shipped == set(build_fmu.SHIPPED_MODULES)
        for module in build_fmu.SHIPPED_MODULES:
            repo = (build_fmu.PACKAGE_DIR / f"{module}.py").read_bytes()
            assert archive.read(f"resources/fiac/core/{module}.py") == repo
        assert archive.read(f"resources/{script.name}") == script.read_bytes()
        assert archive.read("resources/fiac_fmi.py") == build_fmu.SHARED_MODULE.read_bytes()
        assert archive.read("resources/slavemodule.txt").decode() == script.stem
        assert f"binaries/linux64/{script.stem}.so" in names
        assert not any("__pycache__" in n for n in names)


def test_shipped_code_imports_nothing_outside_the_fmu(fmus: dict) -> None:
    """Import both wrappers from the extracted resources with no site-packages at all."""
    code = (
        "import sys\n"
        "for d in sys.argv[1:]:\n"
        "    sys.path.insert(0, d)\n"
        "import FIACController, FIACPlant, fiac, fiac.core.controller, fiac.core.plant\n"
        "assert all(m.__file__.startswith(tuple(sys.argv[1:])) for m in "
        "(FIACController, FIACPlant, fiac, fiac.core.controller, fiac.core.plant)), "
        "'not from resources'\n"
        "bad = {'numpy', 'scipy', 'fmpy', 'matplotlib'} & set(sys.modules)\n"
        "assert not bad, bad\n"
        "FIACController.FIACController(instance_name='a', resources=sys.argv[1])\n"
        "FIACPlant.FIACPlant(instance_name='b', resources=sys.argv[2])\n"
    )
    resources = [str(Path(fmus[f].directory, "resources")) for f in ("controller", "plant")]
    result = subprocess.run([sys.executable, "-I", "-S", "-c", code, *resources],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr


def test_check_imports_rejects_non_standard_imports(tmp_path: Path) -> None:
    package = tmp_path / "fiac" / "core"
    package.mkdir(parents=True)
    for module in (*build_fmu.SHIPPED_MODULES, "cli", "simulate"):
        (package / f"{module}.py").write_text("")
    source = tmp_path / "module.py"

    def check(text: str, allowed: tuple[str, ...] = ()) -> None:
        source.write_text(text)
        build_fmu.check_imports(source, allowed, package_dir=package)

    check("import math, os.path\nfrom collections.abc import Mapping\nfrom . import errors\n"
          "from .parameters import PLANT\nimport fiac.core.controller\n"
          "from fiac.core import __version__, plant\n")
    for text in ("import numpy as np\n", "from scipy.integrate import solve_ivp\n",
                 "from fiac.core import simulate\n", "import fiac.cli\n",
                 "from .cli import main\n", "from fiac import simulate\n",
                 "from . import simulate\n", "import fmpy\n", "import pythonfmu\n"):
        with pytest.raises(build_fmu.BuildError, match="not shipped"):
            check(text)
    check("import pythonfmu\nimport fiac_fmi\n", tuple(build_fmu.WRAPPER_PACKAGES))


def test_every_shipped_module_is_standard_library_only() -> None:
    assert [p.stem for p in build_fmu.shipped_files()] == list(build_fmu.SHIPPED_MODULES)


def test_base_units() -> None:
    assert build_fmu.base_unit_exponents("s") == {"s": 1}
    assert build_fmu.base_unit_exponents("1/s") == {"s": -1}
    assert build_fmu.base_unit_exponents("rad/s") == {"rad": 1, "s": -1}
    assert build_fmu.base_unit_exponents("m/s^2") == {"m": 1, "s": -2}
    assert build_fmu.base_unit_exponents("degC") == {}


#: What build_fmu.build writes.
BUILT = ["FIACController.fmu", "FIACLoop.ssp", "FIACPlant.fmu", "native"]


def test_build_is_idempotent(tmp_path: Path) -> None:
    first = build_fmu.build(tmp_path)
    second = build_fmu.build(tmp_path)
    assert first == second
    assert sorted(p.name for p in tmp_path.iterdir()) == BUILT
    for path in second[:2]:  # the FMUs come first, the SSP package last
        assert validate_fmu(str(path)) == []


def test_build_script_command_line(tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, str(build_fmu.ROOT / "build_fmu.py"), str(tmp_path)],
                            capture_output=True, text=True, timeout=120,
                            cwd=build_fmu.ROOT)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == BUILT
