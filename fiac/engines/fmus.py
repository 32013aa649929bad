"""What the masters share about FMUs: where they are, the errors a master raises, FMI's status
codes, the process-wide logger, the split of a flat parameter mapping by FMU, and the direct
calls of the loop (:func:`loop_calls`, for the fiac master and the container engine).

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
from ctypes import CFUNCTYPE, c_int, c_size_t, c_void_p, cast
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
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


#: fmi2GetReal and fmi2SetReal as the loop calls them: the value references and the values by
#: their addresses in memory (the values in a row of a result array, see :func:`address`).
_REALS_AT = CFUNCTYPE(c_int, c_void_p, c_void_p, c_size_t, c_void_p)


def address(rows: np.ndarray, k: int = 0, column: int = 0) -> int:
    """Where ``rows[k, column]`` is in memory, for :func:`loop_calls` (``rows``: a C-contiguous
    2-d float64 array, which must outlive the calls that use the address)."""
    if rows.dtype != np.float64 or rows.ndim != 2 or not rows.flags.c_contiguous:
        raise ValueError("the loop reads and writes C-contiguous 2-d float64 arrays only")
    if not (0 <= k < rows.shape[0] and 0 <= column < rows.shape[1]):
        raise IndexError(f"no element [{k}, {column}] in an array of shape {rows.shape}")
    return rows.ctypes.data + k * rows.strides[0] + column * rows.strides[1]


def loop_calls(slave: FMU2Slave | Fmi3Slave, outputs: list[int], inputs: list[int], *,
               restored: bool) -> tuple[Callable[[float, float], None],
                                        Callable[[int], None], Callable[[int], None]]:
    """The three calls of the loop on one instance: ``step(t, h)``; ``get(at)``, which writes
    the outputs to consecutive float64s in memory from the address ``at`` on (a row of the
    result, from :func:`address`); ``set(at)``, which sets the inputs to the consecutive
    float64s at ``at``. They raise FMICallException as fmpy's do.

    So the FMUs write a communication point's outputs straight into its row of the result and
    read their inputs from it: no Python float, list or tuple is made per call. For FMI 2.0
    they call the FMU's functions directly through the ctypes functions fmpy loaded (fmpy's
    wrappers build new ctypes arrays and check for a call logger on every call, about 1 µs of
    the 3.7 µs of a call, measured, which is as much as a native FMU's whole step).
    ``restored``: the instance may be set back to an earlier point, so doStep does not promise
    otherwise (noSetFMUStatePriorToCurrentPoint). The FMI 3.0 adapter keeps fmpy's calls.
    """
    out_count, in_count = len(outputs), len(inputs)
    if not isinstance(slave, FMU2Slave):
        def get_fmi3(at: int) -> None:
            (fmi2Real * out_count).from_address(at)[:] = slave.getReal(outputs)

        def set_fmi3(at: int) -> None:
            slave.setReal(inputs, (fmi2Real * in_count).from_address(at)[:])

        return slave.doStep, get_fmi3, set_fmi3
    dll = slave.dll
    do_step = dll.fmi2DoStep
    get_real, set_real = (_REALS_AT(cast(function, c_void_p).value)
                          for function in (dll.fmi2GetReal, dll.fmi2SetReal))
    # The arguments that stay the same, converted to C once (a third of a call's cost); a
    # pointer made by cast keeps the array it points to alive.
    component = c_void_p(slave.component)
    no_set_prior = fmi2Boolean(fmi2False if restored else fmi2True)
    out_at = cast((fmi2ValueReference * out_count)(*outputs), c_void_p)
    in_at = cast((fmi2ValueReference * in_count)(*inputs), c_void_p)
    out_size, in_size = c_size_t(out_count), c_size_t(in_count)
    warning = fmi2Warning

    def step(t: float, h: float) -> None:
        status = do_step(component, t, h, no_set_prior)
        if status > warning:
            raise FMICallException("fmi2DoStep", status)

    def get(at: int) -> None:
        status = get_real(component, out_at, out_size, at)
        if status > warning:
            raise FMICallException("fmi2GetReal", status)

    def set_inputs(at: int) -> None:
        status = set_real(component, in_at, in_size, at)
        if status > warning:
            raise FMICallException("fmi2SetReal", status)

    return step, get, set_inputs
