"""The container engine of ``fiac tune``'s coarse route: the closed loop communicated
coarsely, its objectives exact. The container FIACLoop.fmu (:mod:`fiac.build.container`: the
native plant and controller stepped one after the other every 1 ms inside, as the fiac master
steps them) is stepped through fmpy every ``communication_step`` seconds, and the objectives
of ``fiac tune`` are read at the end of a run from the controller's running monitors
(``e1_max``, ``u_squared_integral``, ``band_margin_min``, ``u_variation``: updated at every
1 ms step of the controller, so they are those of the full 1 ms result; the
tests compare them).

What it saves is the master's work at every 1 ms step (Python calls into both FMUs): the
container's runtime does that in C, and fmpy is called once per ``communication_step``. The
instance is kept and reset (fmi2Reset) between runs. What it cannot give: the time of a band
exit more exactly than the communication step in which it happened (the message of the
controller names the exact time), and a result at every 1 ms (the rows are those of the
communication points).
"""

from __future__ import annotations

import ctypes
import itertools
import math
import re
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from fiac.core.parameters import BY_NAME, Value
from fiac.engines.fmus import address, loop_calls
from fiac.engines.result import SimulationResult, communication_points, result_dtype
from fiac.violations import logged_exit

#: The controller parameter that sets the settle time of e1_max.
SETTLE_PARAMETER = "monitor_settle_time"
#: fmi2Error and fmi2Fatal: the statuses whose messages say why a run stopped.
_FAILURE_STATUSES = (3, 4)
#: A message of the container's runtime at each instantiation that reports no failure.
_RUNTIME_NOISE = "Solver configure"
#: The time of the inner step that failed, in the container runtime's message.
_INNER_TIME = re.compile(r"time=([-+0-9.eE]+)")
#: fmi2CallbackLogger with its first variadic argument: the container's runtime forwards
#: every message of the FMUs inside as the format "%s" and the text (read only then).
_LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int,
                           ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p)


def monitor_objectives(data: np.ndarray) -> dict[str, float]:
    """The objectives of :func:`fiac.tune.objectives` from the running monitors of the last
    row of ``data`` (the run from ``data["time"][0]``; e1_max counts from the controller's
    monitor_settle_time, which the caller sets to the study's settle time); NaN for a run
    that did not get past its start."""
    if len(data) < 2:
        return dict.fromkeys(("tracking", "effort", "min_margin", "variation"), math.nan)
    last = data[-1]
    duration = float(last["time"] - data["time"][0])
    return {"tracking": float(last["e1_max"]),
            "effort": math.sqrt(float(last["u_squared_integral"]) / duration),
            "min_margin": float(last["band_margin_min"]),
            "variation": float(last["u_variation"]) / duration}


class MonitoredLoop:
    """The container ``path`` instantiated once in fmpy, run again and again (fmi2Reset)."""

    def __init__(self, path: str | Path, communication_step: float) -> None:
        self.path = Path(path)
        self.communication_step = communication_step
        self.description = read_model_description(str(self.path))
        self.directory = extract(str(self.path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.columns = [name for name in result_dtype().names
                        if name != "time" and name in self.variables
                        and self.variables[name].causality == "output"]
        self.output_refs = [self.variables[name].valueReference for name in self.columns]
        self.messages: list[str] = []
        self._logger = _LOGGER(self._log)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = ctypes.cast(self._logger, fmi2CallbackLoggerTYPE)
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        self._callbacks = callbacks
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.directory,
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName="fiac-monitored")
        self.slave.instantiate(callbacks=callbacks)
        self._step, self._get, _ = loop_calls(self.slave, self.output_refs, [],
                                              restored=False)
        self._fresh = True

    def _log(self, environment: object, instance: bytes | None, status: int,
             category: bytes | None, message: bytes | None, argument: int | None) -> None:
        """The logger callback (called from C: it must never raise)."""
        try:
            text = (message or b"").decode("utf-8", "replace")
            if text.strip() == "%s" and argument:
                text = ctypes.string_at(argument).decode("utf-8", "replace")
            if status in _FAILURE_STATUSES and _RUNTIME_NOISE not in text:
                self.messages.append(" ".join(text.replace("%%", "%").split()))
        except Exception:  # nothing sensible to do inside a C callback
            pass

    def variable(self, name: str) -> object:
        """The container's variable of the FMU parameter ``name``: the parameter of that name
        if the container exposes one (``disturbance_case``, ``formulation``), else
        ``fiacplant.NAME`` or ``fiaccontroller.NAME``, as its modelDescription names them."""
        named = self.variables.get(name)
        if named is not None and named.causality == "parameter":
            return named
        return self.variables[f"fiac{BY_NAME[name].fmu}.{name}"]

    def _set(self, parameters: Mapping[str, Value]) -> None:
        for name, value in parameters.items():
            variable = self.variable(name)
            reference = [variable.valueReference]
            if variable.type == "Real":
                self.slave.setReal(reference, [float(value)])
            elif variable.type == "Boolean":
                self.slave.setBoolean(reference, [bool(value)])
            else:
                self.slave.setInteger(reference, [int(value)])

    def run(self, parameters: Mapping[str, Value], stop_time: float, settle: float,
            ) -> SimulationResult:
        """One run from 0 to ``stop_time`` with the FMU ``parameters`` (and e1_max counting
        from ``settle``): the rows of the communication points, status ``ok`` or ``error``
        (the controller's or plant's message, and the communication step it failed in) or
        ``violation`` (a band exit that the controller's message reports, at its time)."""
        clock = time.perf_counter()
        if not self._fresh:
            self.slave.reset()
        self._fresh = False
        self.messages = []
        steps = communication_points(0.0, stop_time, self.communication_step)
        points = [k * self.communication_step for k in range(steps)] + [stop_time]
        rows = np.empty((steps + 1, 1 + len(self.columns)))
        reached = 0  # the rows recorded
        status, message, exit_ = "ok", "", None
        try:
            self._set({**parameters, SETTLE_PARAMETER: settle})
            self.slave.setupExperiment(startTime=0.0, stopTime=stop_time)
            self.slave.enterInitializationMode()
            self.slave.exitInitializationMode()
            outputs, stride = address(rows, 0, 1), rows.strides[0]  # the outputs of row 0
            rows[0, 0] = 0.0
            self._get(outputs)
            reached = 1
            for start, end in itertools.pairwise(points):
                self._step(start, end - start)
                rows[reached, 0] = end
                self._get(outputs + reached * stride)  # the outputs, into their row
                reached += 1
        except FMICallException as error:
            last = rows[reached - 1, 0] if reached else 0.0
            detail = "; ".join(self.messages) or str(error)
            exit_ = logged_exit(detail)
            status = "error" if exit_ is None else "violation"
            inner = _INNER_TIME.search(detail)
            message = (f"stopped at t = {float(inner.group(1)):.6g} s" if inner else
                       f"stopped in the communication step from t = {last:g} s") + \
                f" ({detail}: a band exit or a failure of the plant or the controller, which " \
                "the container does not pass on; the fiac engine names it)"
        data = np.zeros(reached, dtype=result_dtype())
        data["time"] = rows[:reached, 0]
        for k, name in enumerate(self.columns, start=1):
            data[name] = rows[:reached, k]
        return SimulationResult(data, status, message,
                                None if exit_ is None else exit_.time,
                                time.perf_counter() - clock, violation=exit_)

    def close(self) -> None:
        """Free the instance."""
        try:
            self.slave.terminate()
        except FMICallException:
            pass
        self.slave.freeInstance()


#: This process's loops, by container and communication step (one at a time), and the lock
#: that keeps a multi-threaded worker from using one twice at once.
_LOOPS: dict[tuple[str, float], MonitoredLoop] = {}
_LOOPS_LOCK = threading.Lock()


@contextmanager
def cached_loop(path: str | Path, communication_step: float) -> Iterator[MonitoredLoop]:
    """This process's :class:`MonitoredLoop` of ``path``: made on first use, then reused
    (held against the worker's other threads meanwhile)."""
    key = (str(path), communication_step)
    with _LOOPS_LOCK:
        loop = _LOOPS.get(key)
        if loop is None:
            close_cached_loops()
            loop = _LOOPS[key] = MonitoredLoop(path, communication_step)
        yield loop


def close_cached_loops() -> None:
    """Free this process's cached loop."""
    while _LOOPS:
        _, loop = _LOOPS.popitem()
        loop.close()
