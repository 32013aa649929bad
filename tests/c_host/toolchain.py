"""Compiling the suite's C programs (the hosts of this folder, the native FMUs' sources) with gcc,
plain or with AddressSanitizer and UndefinedBehaviorSanitizer.

Against the FMI 2.0 headers fmpy ships (``fmpy/c-code``), with the house's warning flags; a
sanitizer build stops at the first finding (``-fno-sanitize-recover=all``) and its programs run
with :data:`SANITIZER_ENVIRONMENT`.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from xml.etree import ElementTree

import fmpy

HERE = Path(__file__).resolve().parent
FMI_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"
WARNINGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
#: The native FMUs' own rule: results must equal the Python core's.
NO_CONTRACTION = ("-ffp-contract=off",)
SANITIZERS = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer",
              "-fno-sanitize-recover=all", "-g", "-O1")
#: Every finding ends the run with a nonzero exit status; leaks are findings.
SANITIZER_ENVIRONMENT = {
    "ASAN_OPTIONS": "detect_leaks=1:halt_on_error=1:abort_on_error=0:exitcode=86",
    "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
}
INSTALL_GCC = "apt-get install gcc"


def gcc() -> str | None:
    """The gcc on PATH, or None."""
    return shutil.which("gcc")


def _run_gcc(arguments: list[str]) -> None:
    result = subprocess.run([gcc() or "gcc", *arguments], capture_output=True, text=True,
                            timeout=300)
    if result.returncode != 0:
        raise RuntimeError(f"gcc {' '.join(arguments)} failed:\n{result.stderr}")


def compile_program(name: str, output: Path, sanitize: bool = False) -> Path:
    """tests/c_host/NAME.c with the FMU loader (fmi2_fmu.c) into the executable ``output``."""
    flags = SANITIZERS if sanitize else ("-O2",)
    _run_gcc([*WARNINGS, *flags, f"-I{FMI_HEADERS}", "-o", str(output), str(HERE / f"{name}.c"),
              str(HERE / "fmi2_fmu.c"), "-ldl", "-lm"])
    return output


def source_files(unzipped: Path) -> list[Path]:
    """The C files an extracted FMI 2.0 FMU lists under CoSimulation/SourceFiles."""
    root = ElementTree.parse(unzipped / "modelDescription.xml").getroot()
    files = root.findall("./CoSimulation/SourceFiles/File")
    if not files:
        raise RuntimeError(f"{unzipped} lists no SourceFiles")
    return [unzipped / "sources" / file.attrib["name"] for file in files]


def rebuild_fmu(unzipped: Path, output: Path, sanitize: bool) -> Path:
    """A copy of the extracted FMU ``unzipped`` in ``output`` whose linux64 binary is compiled
    here from its own sources/ (with the sanitizers if ``sanitize``): so the hosts load the
    FMU as shipped, with only the binary made from its sources by this test."""
    shutil.copytree(unzipped, output)
    root = ElementTree.parse(unzipped / "modelDescription.xml").getroot()
    identifier = root.find("CoSimulation").attrib["modelIdentifier"]
    binary = output / "binaries" / "linux64" / f"{identifier}.so"
    binary.parent.mkdir(parents=True, exist_ok=True)
    binary.unlink(missing_ok=True)
    flags = SANITIZERS if sanitize else ("-O2",)
    _run_gcc([*WARNINGS, *NO_CONTRACTION, *flags, "-shared", "-fPIC",
              f"-I{output / 'sources'}", f"-I{FMI_HEADERS}", "-o", str(binary),
              *(str(path) for path in source_files(output)), "-lm"])
    return output
