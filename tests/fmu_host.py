"""A host program for tests/test_fmu_isolation.py: runs the FMUs in a process of its own.

Usage: ``python fmu_host.py SCENARIO PLANT.fmu CONTROLLER.fmu WORKDIR [FAKE_DIR]``; prints one
JSON document. Needs only the standard library and fmpy (it runs in a bare venv), and imports
nothing of fiac. Scenarios:

* ``sequential``: ``fmpy.simulate_fmu`` of the plant, then of the controller (0.1 s, h = 1 ms),
  each from a folder of its own that is deleted right after its run;
* ``interleaved``: closed loops (Gauss-Seidel, plant first) of several instances of both FMUs
  from several folders, instantiated, freed and deleted in an interleaved order; with
  ``controller-first`` as extra argument the controller is instantiated first;
* ``foreign``: FAKE_DIR (a different ``fiac``, ``pythonfmu``, ``fiac_fmi``, ... whose modules
  raise on import, see the test) goes first on sys.path and its ``fiac`` and ``pythonfmu`` are
  imported before any FMU is loaded; then one closed loop.

Every scenario reports, for each live FMU instance, the Python slave object's folder and the
files of the modules it uses (see :func:`audit`), and which top-level modules named like the
FMUs' packages the host process holds at the end.
"""

from __future__ import annotations

import gc
import json
import shutil
import sys
from pathlib import Path

import fmpy
from fmpy.fmi2 import FMU2Slave

STEP = 1e-3
STEPS = 100
#: Top-level module names the FMUs of old builds shared with the host and with each other.
SHARED_NAMES = ("fiac", "fiac_fmi", "pythonfmu", "core", "FIACController", "FIACPlant")


class Instance:
    """One FMU instance driven through fmpy's FMU2Slave."""

    def __init__(self, directory: Path, name: str) -> None:
        self.description = fmpy.read_model_description(str(directory))
        self.references = {v.name: v.valueReference for v in self.description.modelVariables}
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=str(directory),
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName=name)
        self.slave.instantiate()
        self.name = name
        self.directory = directory

    def set(self, **values: float) -> None:
        """Set Real variables by name."""
        self.slave.setReal([self.references[n] for n in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        """Real variables by name."""
        return self.slave.getReal([self.references[n] for n in names])

    def free(self) -> None:
        """terminate and freeInstance."""
        self.slave.terminate()
        self.slave.freeInstance()


def extract(fmu: str, folder: Path) -> Path:
    """``fmu`` extracted into ``folder`` (which must not exist yet)."""
    return Path(fmpy.extract(fmu, str(folder)))


def closed_loop(plant: Instance, controller: Instance) -> list[list[float]]:
    """Rows (t, x1, x2, zeta, u) of the Gauss-Seidel loop from t = 0, like tests/conftest.py's
    ``closed_loop`` with STEPS steps of STEP."""
    plant.slave.setupExperiment(startTime=0.0)
    plant.slave.enterInitializationMode()
    plant.slave.exitInitializationMode()
    controller.slave.setupExperiment(startTime=0.0)
    controller.slave.enterInitializationMode()
    x1, x2 = plant.get("x1", "x2")
    controller.set(x1=x1, x2=x2)
    controller.slave.exitInitializationMode()
    rows = [[0.0, *plant.get("x1", "x2", "zeta"), *controller.get("u")]]
    t = 0.0
    for _ in range(STEPS):
        (u,) = controller.get("u")
        plant.set(u=u)
        plant.slave.doStep(t, STEP)
        x1, x2 = plant.get("x1", "x2")
        controller.set(x1=x1, x2=x2)
        controller.slave.doStep(t, STEP)
        t += STEP
        rows.append([t, *plant.get("x1", "x2", "zeta"), *controller.get("u")])
    return rows


def _location(module: object) -> str | None:
    """A module's file, or a package's folder when it has no ``__init__.py``."""
    return getattr(module, "__file__", None) or next(iter(getattr(module, "__path__", [])), None)


def _module_files(module_names: set[str]) -> dict[str, str | None]:
    return {name: _location(sys.modules.get(name)) for name in sorted(module_names)}


def audit() -> list[dict[str, object]]:
    """For each live Python slave object of an FMU: its instance name, its ``resources``
    folder and the file of every module it uses: the modules of its class and of its core
    object's class with all their bases, and every module of its private package."""
    slaves = [o for o in gc.get_objects()
              if any(c.__name__ == "Fmi2Slave" for c in type(o).__mro__[1:])]
    report = []
    for slave in slaves:
        classes = [*type(slave).__mro__, *type(getattr(slave, "_core", None)).__mro__]
        names = {c.__module__ for c in classes if c.__module__ not in ("builtins", "abc")}
        package = type(slave).__module__.split(".")[0]
        names.update(n for n in sys.modules if n == package or n.startswith(f"{package}."))
        report.append({"instance": slave.instance_name, "resources": slave.resources,
                       "modules": _module_files(names)})
    return report


def sequential(plant_fmu: str, controller_fmu: str, work: Path) -> dict[str, object]:
    """fmpy.simulate_fmu of the plant, then of the controller; each folder deleted after."""
    results = {}
    for fmu, path in (("plant", plant_fmu), ("controller", controller_fmu)):
        folder = extract(path, work / fmu)
        result = fmpy.simulate_fmu(str(folder), stop_time=STEPS * STEP, output_interval=STEP)
        results[fmu] = {"names": list(result.dtype.names), "rows": [list(r) for r in result]}
        shutil.rmtree(folder)
    return results


def interleaved(plant_fmu: str, controller_fmu: str, work: Path,
                controller_first: bool) -> dict[str, object]:
    """Several instances from several folders, instantiated, freed and deleted interleaved."""
    folders = {name: extract(fmu, work / name) for name, fmu in
               (("plant_a", plant_fmu), ("plant_b", plant_fmu),
                ("controller_a", controller_fmu), ("controller_b", controller_fmu))}
    if controller_first:
        c1 = Instance(folders["controller_a"], "c1")
        p1 = Instance(folders["plant_a"], "p1")
    else:
        p1 = Instance(folders["plant_a"], "p1")
        c1 = Instance(folders["controller_a"], "c1")
    c2 = Instance(folders["controller_a"], "c2")  # a second instance from the same folder
    loops = {"p1-c1": closed_loop(p1, c1)}
    audits = audit()
    p1.free()
    shutil.rmtree(folders["plant_a"])
    p2 = Instance(folders["plant_b"], "p2")
    c3 = Instance(folders["controller_b"], "c3")
    c1.free()
    loops["p2-c3"] = closed_loop(p2, c3)
    audits += [a for a in audit() if a["instance"] in ("p2", "c3")]
    c3.free()
    shutil.rmtree(folders["controller_b"])
    p3 = Instance(folders["plant_b"], "p3")
    loops["p3-c2"] = closed_loop(p3, c2)
    audits += [a for a in audit() if a["instance"] == "p3"]
    for instance in (p2, p3, c2):
        instance.free()
    return {"loops": loops, "audit": audits,
            "folders": {name: str(path) for name, path in folders.items()}}


def foreign(plant_fmu: str, controller_fmu: str, work: Path) -> dict[str, object]:
    """One closed loop in a host that has imported a different fiac and pythonfmu first."""
    import pythonfmu

    import fiac  # noqa: F401  (the fake: the FMUs must not use it)

    plant = Instance(extract(plant_fmu, work / "plant"), "plant")
    controller = Instance(extract(controller_fmu, work / "controller"), "controller")
    rows = closed_loop(plant, controller)
    report = audit()
    plant.free()
    controller.free()
    return {"loops": {"plant-controller": rows}, "audit": report,
            "host_pythonfmu": pythonfmu.__file__, "host_fiac": sys.modules["fiac"].__file__}


def main(argv: list[str]) -> None:
    """Run the scenario named in ``argv`` and print its report as JSON."""
    scenario, plant_fmu, controller_fmu, work = argv[:4]
    before = set(sys.modules)
    if scenario == "sequential":
        report = sequential(plant_fmu, controller_fmu, Path(work))
    elif scenario == "interleaved":
        report = interleaved(plant_fmu, controller_fmu, Path(work),
                             controller_first=argv[4:] == ["controller-first"])
    elif scenario == "foreign":
        sys.path.insert(0, argv[4])
        report = foreign(plant_fmu, controller_fmu, Path(work))
    else:
        raise SystemExit(f"unknown scenario {scenario!r}")
    report["imported"] = _module_files({n for n in set(sys.modules) - before
                                        if n.split(".")[0] in SHARED_NAMES})
    report["sys_path"] = sys.path
    print(json.dumps(report))


if __name__ == "__main__":
    main(sys.argv[1:])
