"""Every native FMU carries its complete C sources: fmpy's own build helper
(``fmpy.build.build_platform_binary``, CMake over the sources the modelDescription (FMI 2.0)
or sources/buildDescription.xml (FMI 3.0) lists) makes a binary from them alone, and that
binary runs the closed loop exactly as the shipped one.

That helper links without ``-lm``: its binary loads in Python, where libm is already loaded,
but not in a C program that does not link libm itself (the C host) unless the build is given
``CMAKE_C_STANDARD_LIBRARIES=-lm``, as the README says. Both facts are tested here.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from fmi3_support import full_loop
from fmpy import read_model_description
from fmpy.build import build_platform_binary

sys.path.insert(0, str(Path(__file__).parent / "c_host"))

import toolchain

H = 1e-3
STEPS = 2000
INSTALL = "apt-get install cmake g++"
#: Where fmpy's helper (and FMI) puts the Linux binary, by FMI version.
LINUX_FOLDERS = {"2.0": "linux64", "3.0": "x86_64-linux"}
#: What the README tells a C host's user to pass to fmpy's build helper.
LINK_LIBM = {"CMAKE_C_STANDARD_LIBRARIES:STRING": "-lm"}


@pytest.fixture(scope="module")
def cmake(harness) -> None:
    harness.require_tool(shutil.which("cmake") is not None and shutil.which("c++") is not None,
                         "fmpy's build helper needs CMake and a C++ compiler", INSTALL)


def _rebuilt(path: Path, directory: Path, cmake_options: dict[str, str] | None = None,
             ) -> Path:
    """``path`` extracted into ``directory`` without any binary, then compiled from its
    sources/ by fmpy's build helper; the FMU's folder."""
    with zipfile.ZipFile(path) as archive:
        archive.extractall(directory)
    shutil.rmtree(directory / "binaries")
    build_platform_binary(directory, build_dir=_empty(directory.with_name(
        directory.name + "_cmake")), cmake_options=cmake_options)
    return directory


def _empty(directory: Path) -> Path:
    directory.mkdir()
    return directory


def _zip(directory: Path, path: Path) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for file in sorted(directory.rglob("*")):
            if file.is_file():
                archive.write(file, file.relative_to(directory).as_posix())
    return path


@pytest.mark.parametrize("fmu", ["plant", "controller"])
def test_fmi3_build_description_lists_every_c_file(fmu, native_builds) -> None:
    """FMI 3.0 lists the sources in sources/buildDescription.xml (FMI 2.0's SourceFiles are
    tested in test_native_fmu.py): every C file carried, and the headers beside them."""
    path = native_builds["3.0", fmu]
    description = read_model_description(str(path))
    (configuration,) = description.buildConfigurations
    assert configuration.modelIdentifier == path.stem
    (file_set,) = configuration.sourceFileSets
    assert file_set.language == "C99"
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
    carried = {n.removeprefix("sources/") for n in names if n.startswith("sources/")}
    assert {n for n in carried if n.endswith(".c")} == set(file_set.sourceFiles)
    assert {"buildDescription.xml", "fmi3Functions.h", "fmi3_model.h", "cosimulation.h",
            "parameters.h"} <= carried
    assert not {"fmi2_cs.c", "fmi2Functions.h"} & carried
    assert all(n.endswith((".c", ".h", ".xml")) for n in carried), carried


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_fmpy_build_helper_rebuilds_an_identical_loop(version, cmake, native_builds,
                                                      native_extracted, tmp_path, harness) -> None:
    rebuilt = {}
    for name in ("plant", "controller"):
        folder = _rebuilt(native_builds[version, name], tmp_path / name)
        assert (folder / "binaries" / LINUX_FOLDERS[version]
                / f"{native_builds[version, name].stem}.so").is_file()
        fmu_path = _zip(folder, tmp_path / native_builds[version, name].name)
        rebuilt[name] = (harness.Fmu3 if version == "3.0" else harness.Fmu)(fmu_path,
                                                                   tmp_path / f"{name}_x")
    runs = []
    for fmus in (rebuilt, {n: native_extracted[version, n] for n in ("plant", "controller")}):
        plant, controller = (fmus[n].instance(f"sources_{n}_{len(runs)}")
                             for n in ("plant", "controller"))
        runs.append(full_loop(plant, controller, STEPS, H,
                              plant_values={"disturbance_case": 3}))
        plant.free()
        controller.free()
    assert runs[0] == runs[1]


def test_a_c_host_needs_libm_linked_into_the_rebuilt_binary(cmake, native_builds,
                                                             native_extracted, tmp_path) -> None:
    """fmpy's helper leaves sin and friends to whoever loaded libm; with
    CMAKE_C_STANDARD_LIBRARIES=-lm its binary runs in the C host exactly as the shipped one."""
    host = toolchain.compile_program("fmi2_host", tmp_path / "fmi2_host")
    shipped = subprocess.run([str(host), native_extracted["2.0", "plant"].directory,
                              native_extracted["2.0", "controller"].directory, "1", str(H),
                              str(tmp_path / "shipped.csv")], capture_output=True, text=True,
                             timeout=300)
    assert shipped.returncode == 0, shipped.stderr
    for label, options in (("plain", None), ("libm", LINK_LIBM)):
        folders = [_rebuilt(native_builds["2.0", n], tmp_path / f"{label}_{n}", options)
                   for n in ("plant", "controller")]
        run = subprocess.run([str(host), *map(str, folders), "1", str(H),
                              str(tmp_path / f"{label}.csv")], capture_output=True, text=True,
                             timeout=300)
        if options is None:
            assert run.returncode != 0
            assert "undefined symbol" in run.stderr, run.stderr
        else:
            assert run.returncode == 0, run.stderr
            assert (tmp_path / f"{label}.csv").read_text() == \
                (tmp_path / "shipped.csv").read_text()
