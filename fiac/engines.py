"""The co-simulation masters a run can use, behind one signature.

An engine is ``run(parameters, stop_time, step_size, progress) -> SimulationResult`` with the
flat parameter mapping of :func:`fiac.cosim.split_parameters` and the columns of
:data:`fiac.simulate.COLUMNS`. ``fiac`` is the project's own fmpy master (Gauss-Seidel);
``inprocess`` is the same loop without FMI (the sampled simulator of the core). ``fmpy-ssp``
(fmpy's SSP master, :mod:`fiac.ssp`), ``libcosim`` (:mod:`fiac.libcosim_engine`) and
``ecos`` (:mod:`fiac.ecos_engine`) run models/FIACLoop.ssp with their own Jacobi-like
fixed-step algorithms.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Protocol

from fiac.simulate import SimulationResult, simulate_sampled


class Engine(Protocol):
    """What every engine offers."""

    def __call__(self, parameters: Mapping[str, object], stop_time: float, step_size: float,
                 progress: Callable[[float], None] | None = None) -> SimulationResult: ...


class MasterEngine:
    """The fiac master, keeping its extracted FMUs and instances across runs (fmi2Reset)."""

    def __init__(self, models: Path | None = None) -> None:
        self.models = models
        self._simulation = None

    def __call__(self, parameters: Mapping[str, object], stop_time: float, step_size: float,
                 progress: Callable[[float], None] | None = None) -> SimulationResult:
        from fiac.cosim import CoSimulation

        if self._simulation is None:
            plant, controller = fmu_paths(self.models)
            self._simulation = CoSimulation(plant_fmu=plant, controller_fmu=controller)
        return self._simulation.run(parameters, stop_time=stop_time, step_size=step_size,
                                    progress=progress)

    def close(self) -> None:
        """Free the FMU instances."""
        if self._simulation is not None:
            self._simulation.close()
            self._simulation = None


def in_process(parameters: Mapping[str, object], stop_time: float, step_size: float,
               progress: Callable[[float], None] | None = None) -> SimulationResult:
    """The sampled loop of the core, no FMI (the reference the masters are compared with)."""
    from fiac.cosim import split_parameters

    plant_values, controller_values = split_parameters(parameters)
    return simulate_sampled(plant_values, controller_values, stop_time=stop_time,
                            step_size=step_size)


def fmu_paths(models: Path | None = None) -> tuple[Path, Path]:
    """The plant and controller FMUs in the folder ``models`` (None: the master's default)."""
    from fiac.cosim import DEFAULT_CONTROLLER_FMU, DEFAULT_PLANT_FMU

    if models is None:
        return DEFAULT_PLANT_FMU, DEFAULT_CONTROLLER_FMU
    return Path(models) / DEFAULT_PLANT_FMU.name, Path(models) / DEFAULT_CONTROLLER_FMU.name


def engine(name: str, models: Path | None = None) -> Engine:
    """A new engine by name (see :data:`ENGINE_NAMES`), using the FMUs (and FIACLoop.ssp) in
    ``models``."""
    if name == "fiac":
        return MasterEngine(models)
    if name == "inprocess":
        return in_process
    if name == "fmpy-ssp":
        from fiac.ssp import FmpySspEngine

        return FmpySspEngine(models)
    if name == "libcosim":
        from fiac.libcosim_engine import LibcosimEngine

        return LibcosimEngine(models)
    if name == "ecos":
        from fiac.ecos_engine import EcosEngine

        return EcosEngine(models)
    raise ValueError(f"unknown engine {name!r}; choose one of {', '.join(ENGINE_NAMES)}")


#: The engines the command line offers.
ENGINE_NAMES = ("fiac", "inprocess", "fmpy-ssp", "libcosim", "ecos")
