"""What the masters share about FMUs: where they are, the errors a master raises, FMI's status
codes, the process-wide logger and the split of a flat parameter mapping by FMU.

Logging: the instances log to one process-wide callback structure (:data:`LOG`) that sorts
the messages by instance name. It does not go through fmpy's ``addLoggerProxy``: that proxy
keeps a single static Python logger for the whole process (whoever calls ``addLoggerProxy``
last receives the messages of every proxied instance, the master's included), and it would
printf-format the text. pythonfmu passes each message as the printf format without arguments
(the wrappers double every ``%`` for that reason), so the text arrives complete with ``%%``
for ``%``, which the logger undoes.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2False,
    fmi2Real,
    fmi2True,
    fmi2ValueReference,
    fmi2Warning,
)

from fiac.core.errors import FiacError
from fiac.core.parameters import BY_NAME, PLANT, closest
from fiac.package_data import models_dir

if TYPE_CHECKING:
    from fiac.engines.fmi3_slave import Fmi3Slave

#: Where ``fiac build`` puts the FMUs: the installed package's, or the checkout's models/.
MODELS_DIR = models_dir()
DEFAULT_PLANT_FMU = MODELS_DIR / "FIACPlant.fmu"
DEFAULT_CONTROLLER_FMU = MODELS_DIR / "FIACController.fmu"

#: FMI 2.0 status codes and the labels fmpy prints for them.
DISCARD, ERROR, FATAL = 2, 3, 4
STATUS_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")

#: How a master reports how far a run is (the fraction done, 0 to 1).
Progress = Callable[[float], object]
#: A logged message: (arrival number in the process, FMI status, text).
LogRecord = tuple[int, int, str]


class CosimError(FiacError):
    """The master cannot run as asked: missing or unexpected FMUs, an unknown parameter name or
    a value of the wrong type, a run on a closed CoSimulation."""


def fmu_paths(models: Path | None = None) -> tuple[Path, Path]:
    """The plant and controller FMUs in the folder ``models`` (None: the master's default)."""
    if models is None:
        return DEFAULT_PLANT_FMU, DEFAULT_CONTROLLER_FMU
    return Path(models) / DEFAULT_PLANT_FMU.name, Path(models) / DEFAULT_CONTROLLER_FMU.name


def status_label(status: int) -> str:
    """fmpy's label of an FMI status ("ERROR", ...)."""
    return STATUS_LABELS[status] if 0 <= status < len(STATUS_LABELS) else str(status)


class LogRouter:
    """One fmi2CallbackFunctions for every instance the master creates, alive for the process
    (a freed instance's callbacks must not be collected while its library may still call them).

    Each message is appended, as ``(arrival number, status, text)``, to the sink of the instance
    it names (the logger's instanceName argument); the others are kept in :attr:`unclaimed`
    (the last 100).
    """

    def __init__(self) -> None:
        self.sinks: dict[str, list[LogRecord]] = {}
        self.unclaimed: deque[LogRecord] = deque(maxlen=100)
        self._numbers = itertools.count()
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _log(self, _env: object, name: bytes | None, status: int, _category: bytes | None,
             message: bytes | None) -> None:
        """The logger callback (called from C: it must never raise)."""
        try:
            text = (message or b"").decode("utf-8", errors="replace").replace("%%", "%")
            record = (next(self._numbers), status, text)
            sink = self.sinks.get((name or b"").decode("utf-8", errors="replace"))
            (self.unclaimed if sink is None else sink).append(record)
        except Exception:  # nothing sensible to do inside a C callback
            pass

    def attach(self, name: str) -> list[LogRecord]:
        """The list that will receive the messages of the instance ``name``."""
        return self.sinks.setdefault(name, [])

    def detach(self, name: str) -> None:
        """Stop collecting the messages of the instance ``name``."""
        self.sinks.pop(name, None)


#: The logger of every instance the masters create.
LOG = LogRouter()


def split_parameters(parameters: Mapping[str, object] | None = None,
                     ) -> tuple[dict[str, object], dict[str, object]]:
    """(plant values, controller values) of one flat mapping, by :mod:`fiac.core.parameters`.

    For giving :func:`fiac.engines.inprocess.simulate_sampled` the mapping a co-simulation takes.
    Values are not checked here (the cores check them). Raises CosimError for an unknown name.
    """
    plant: dict[str, object] = {}
    controller: dict[str, object] = {}
    for name, value in (parameters or {}).items():
        declared = BY_NAME.get(name)
        if declared is None:
            raise CosimError(f"unknown parameter {name!r}{closest(name, list(BY_NAME))}")
        (plant if declared.fmu == PLANT else controller)[name] = value
    return plant, controller


def loop_calls(slave: FMU2Slave | Fmi3Slave, outputs: list[int], inputs: list[int], *,
                restored: bool) -> tuple[Callable[[float, float], None],
                                         Callable[[], list[float]], Callable[..., None]]:
    """The three calls of the loop on one instance: ``step(t, h)``, ``get()`` (the outputs),
    ``set(*values)`` (the inputs), raising FMICallException as fmpy's do.

    For FMI 2.0 they call the FMU's functions directly through the ctypes functions fmpy
    loaded, on arrays made once: fmpy's wrappers build new ctypes arrays and check for a call
    logger on every call, about 1 µs of the 3.7 µs of a call (measured), which is as much as
    a native FMU's whole step. ``restored``: the instance may be set back to an earlier point,
    so doStep does not promise otherwise (noSetFMUStatePriorToCurrentPoint). The FMI 3.0
    adapter keeps fmpy's calls.
    """
    if not isinstance(slave, FMU2Slave):
        return (slave.doStep, lambda: slave.getReal(outputs),
                lambda *values: slave.setReal(inputs, list(values)))
    dll, component = slave.dll, slave.component
    do_step, get_real, set_real = dll.fmi2DoStep, dll.fmi2GetReal, dll.fmi2SetReal
    no_set_prior = fmi2False if restored else fmi2True
    out_refs, out_values = (fmi2ValueReference * len(outputs))(*outputs), \
        (fmi2Real * len(outputs))()
    in_refs, in_values = (fmi2ValueReference * len(inputs))(*inputs), (fmi2Real * len(inputs))()
    out_count, in_count = len(outputs), len(inputs)

    def step(t: float, h: float) -> None:
        status = do_step(component, t, h, no_set_prior)
        if status > fmi2Warning:
            raise FMICallException("fmi2DoStep", status)

    def get() -> list[float]:
        status = get_real(component, out_refs, out_count, out_values)
        if status > fmi2Warning:
            raise FMICallException("fmi2GetReal", status)
        return out_values[:]

    def set_inputs(*values: float) -> None:
        in_values[:] = values
        status = set_real(component, in_refs, in_count, in_values)
        if status > fmi2Warning:
            raise FMICallException("fmi2SetReal", status)

    return step, get, set_inputs
