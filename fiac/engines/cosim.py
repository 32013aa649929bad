"""The ``fiac`` engine, the project's co-simulation master: the two FMUs in a fixed-step
Gauss-Seidel loop on fmpy's FMU2Slave.

:class:`CoSimulation` extracts the plant FMU and the controller FMU once, reads their
modelDescriptions, instantiates each once and runs them in the order of
:func:`fiac.engines.inprocess.simulate_sampled`: at t_k = t0 + k·h the plant steps over
[t_k, t_k + h] with u(t_k) held, the controller is given x(t_k + h) and steps over the same
interval, and its u(t_k + h) is handed to the plant. Every output of both FMUs is recorded at
every communication point, so the result equals the in-process simulator's (the FMUs run the
same core code).

Further runs on the same object reuse the instances through fmi2Reset (fmpy's "efficient
loops"). FMI 2.0's rules after a failed call are kept: after fmi2Discard an instance may still
be terminated or reset, after fmi2Error only reset or freed, and after fmi2Fatal nothing may be
called on it at all (pythonfmu 0.7 can crash the host then). A fatal instance is therefore
abandoned - kept referenced for the life of the process so its ctypes objects are never
collected - and a new one instantiated for the next run.

The instances log to the process-wide :data:`fiac.engines.fmus.LOG`.
"""

from __future__ import annotations

import itertools
import numbers
import shutil
import tempfile
import time
import weakref
from collections.abc import Callable, Mapping
from ctypes import addressof, c_double, sizeof
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.model_description import ModelDescription, ScalarVariable

from fiac.core.errors import FiacError
from fiac.core.parameters import CONTROLLER, PLANT, closest, loop_inputs, signals
from fiac.engines.failures import classify_step_failure, logged_violation_time
from fiac.engines.fmi3_slave import FMI2_TYPES, Fmi3Slave
from fiac.engines.fmus import (
    DEFAULT_CONTROLLER_FMU,
    DEFAULT_PLANT_FMU,
    DISCARD,
    ERROR,
    FATAL,
    LOG,
    CosimError,
    LogRecord,
    Progress,
    address,
    fmu_paths,
    loop_calls,
    status_label,
)
from fiac.engines.result import (
    COLUMNS,
    CONTROLLER_OUTPUTS,
    PLANT_OUTPUTS,
    RunInterrupted,
    SimulationResult,
    communication_points,
    interruptible,
    result_dtype,
)
from fiac.violations import VIOLATION_PATTERN, BandExit, locate_exit, logged_exit

#: Largest value an fmi2Integer (a C int) holds.
_INT32 = (-(2**31), 2**31 - 1)

#: The controller's variables that meet the plant: the measured states (controller inputs fed
#: by plant outputs) and the control (a controller output fed to a plant input).
MEASURED, CONTROL = ("x1", "x2"), "u"
#: Prefixes that say which FMU a parameter name belongs to.
QUALIFIERS = {PLANT: f"{PLANT}.", CONTROLLER: f"{CONTROLLER}."}


@dataclass(frozen=True)
class Wiring:
    """How the controller meets a plant FMU that is not fiac's: the plant's output measured as
    x1, the one measured as x2, and the plant's input that receives u."""

    x1: str = "x1"
    x2: str = "x2"
    u: str = "u"


@dataclass(frozen=True)
class HostSignals:
    """What the host gives the controller beside the measurement, at each measurement instant.

    ``names`` are controller inputs and ``table(times)`` their values at the given times (an
    array of ``len(times)`` rows, one column per name). ``known_dynamics``, if given, is the
    host's nominal model f(t, x1, x2), evaluated at the measured state and fed to the input
    ``known_input``; it may raise ArithmeticError or ValueError (the run then ends as an
    error). ``locate_exits``: whether a band exit may be located within its step with the
    bands of Eq. (63) (not when the bands come from the host).
    """

    names: tuple[str, ...] = ()
    table: Callable[[np.ndarray], np.ndarray] | None = None
    known_dynamics: Callable[[float, float, float], float] | None = None
    known_input: str = "f_known_in"
    locate_exits: bool = True


#: Instances that returned fmi2Fatal: never called again, never collected.
_ABANDONED: list[FMU2Slave] = []

_INSTANCE_NUMBERS = itertools.count(1)


# --------------------------------------------------------------------------------------------
# One FMU and its instances.


@dataclass
class _Fmu:
    """One FMU, extracted once: its modelDescription and the variables the master uses."""

    role: str  # PLANT or CONTROLLER
    path: Path
    directory: Path
    description: ModelDescription = field(repr=False)
    variables: dict[str, ScalarVariable] = field(repr=False)
    parameters: dict[str, ScalarVariable] = field(repr=False)
    output_refs: list[int] = field(repr=False)  # in the order of the result's columns
    input_refs: list[int] = field(repr=False)  # the loop's inputs (fiac.core.parameters)
    output_names: tuple[str, ...] = ()  # the names of output_refs

    @classmethod
    def load(cls, role: str, path: Path, directory: Path) -> _Fmu:
        """Extract ``path`` into ``directory`` and check it is the ``role`` FMU of fiac."""
        description = _co_simulation_description(path)
        variables = {v.name: v for v in description.modelVariables}
        outputs = tuple(v.name for v in description.modelVariables
                        if v.causality == "output" and not v.dimensions)  # FMI 3.0 arrays
        inputs = tuple(v.name for v in description.modelVariables if v.causality == "input")
        expected_outputs = PLANT_OUTPUTS if role == PLANT else CONTROLLER_OUTPUTS
        expected_inputs = tuple(s.name for s in signals(role, "input"))
        if outputs != expected_outputs or inputs != expected_inputs:
            raise CosimError(
                f"{path} is not the {role} FMU of this version of fiac (inputs {inputs}, "
                f"outputs {outputs}; expected {expected_inputs}, {expected_outputs}): "
                "rebuild it with `fiac build`")
        extract(str(path), str(directory))
        return cls(role, path, directory, description, variables,
                   {v.name: v for v in description.modelVariables
                    if v.causality == "parameter"},
                   [variables[name].valueReference for name in expected_outputs],
                   [variables[s.name].valueReference for s in loop_inputs(role)],
                   expected_outputs)

    @classmethod
    def load_plant(cls, path: Path, directory: Path, wiring: Wiring) -> _Fmu:
        """Extract the plant FMU ``path`` (any plant) into ``directory``: every scalar Real
        output is recorded, ``wiring.u`` is the input the loop sets."""
        description = _co_simulation_description(path)
        variables = {v.name: v for v in description.modelVariables}
        outputs = tuple(v.name for v in description.modelVariables if v.causality == "output"
                        and not v.dimensions and v.type in ("Real", "Float64"))
        for name, causality, among in ((wiring.x1, "output", outputs),
                                       (wiring.x2, "output", outputs),
                                       (wiring.u, "input", variables)):
            variable = variables.get(name)
            if name not in among or variable is None or variable.causality != causality:
                raise CosimError(f"{path} has no Real {causality} {name!r}")
        extract(str(path), str(directory))
        return cls(PLANT, path, directory, description, variables,
                   {v.name: v for v in description.modelVariables
                    if v.causality == "parameter"},
                   [variables[name].valueReference for name in outputs],
                   [variables[wiring.u].valueReference], outputs)

    def instantiate(self) -> _Instance:
        """A new instance, logging on, its messages collected by the process-wide logger."""
        name = f"{self.role}{next(_INSTANCE_NUMBERS)}"
        kind = FMU2Slave if self.description.fmiVersion == "2.0" else Fmi3Slave
        slave = kind(guid=self.description.guid, unzipDirectory=str(self.directory),
                          modelIdentifier=self.description.coSimulation.modelIdentifier,
                          instanceName=name)
        log = LOG.attach(name)
        try:
            slave.instantiate(loggingOn=True, callbacks=LOG.callbacks)
        except Exception as error:
            LOG.detach(name)
            raise CosimError(f"cannot instantiate {self.path}: {error}") from error
        return _Instance(self, slave, name, log)


def _co_simulation_description(path: Path) -> ModelDescription:
    """The modelDescription of the co-simulation FMU ``path``; CosimError if it is none."""
    description = read_model_description(str(path))
    if description.coSimulation is None:
        raise CosimError(f"{path} is not a co-simulation FMU")
    return description


@dataclass
class _Instance:
    """One FMU instance and where it is in FMI 2.0's co-simulation state machine.

    ``state`` is ``instantiated``, ``initialization``, ``stepping``, ``discarded`` (after a
    fmi2Discard), ``terminated``, ``error`` or ``fatal``.
    """

    fmu: _Fmu = field(repr=False)
    slave: FMU2Slave = field(repr=False)
    name: str
    log: list[LogRecord] = field(repr=False)
    state: str = "instantiated"
    log_start: int = field(default=0, repr=False)  # where the current run's messages begin

    def failed(self, status: int) -> None:
        """Record the state an FMI call returning ``status`` (>= Discard) leaves it in."""
        self.state = "fatal" if status >= FATAL else "error" if status == ERROR else "discarded"

    def errors(self) -> list[str]:
        """What this run's messages say went wrong: those of status Discard or worse that the
        wrapper wrote (they start with "<model> <instance>: "), else any of status Discard or
        worse (pythonfmu's own), else all of them."""
        run = self.log[self.log_start:]
        bad = [text for _, status, text in run if status >= DISCARD]
        prefix = f"{self.fmu.description.modelName} {self.name}: "
        return [text for text in bad if text.startswith(prefix)] or bad or \
            [text for _, _, text in run]

    def release(self) -> None:
        """End the instance as FMI 2.0 allows from its state: terminate (if it was stepping)
        and free it; a fatal instance is abandoned untouched."""
        LOG.detach(self.name)
        if self.state in ("stepping", "discarded"):
            try:
                self.slave.terminate()
            except FMICallException as error:
                self.failed(error.status)
        if self.state == "fatal":
            _ABANDONED.append(self.slave)
        else:
            self.slave.freeInstance()
        self.state = "released"


# --------------------------------------------------------------------------------------------
# Parameters.


def _fmi_value(variable: ScalarVariable, value: object) -> float | int | bool:
    """``value`` as the FMI type of ``variable``, or CosimError if it is not of that type.

    Real takes any real number, Integer an integer (or an integral float) that fits a C int,
    Boolean a bool or the integers 0 and 1; a bool is never taken for a number. Ranges are left
    to the FMU.
    """
    kind = FMI2_TYPES.get(variable.type, variable.type)
    if kind == "Boolean":
        if isinstance(value, (bool, np.bool_)) or (isinstance(value, numbers.Integral)
                                                    and value in (0, 1)):
            return bool(value)
    elif isinstance(value, (bool, np.bool_)):
        pass  # not a number here
    elif kind == "Real" and isinstance(value, numbers.Real):
        return float(value)
    elif kind == "Integer" and isinstance(value, numbers.Real):
        if not isinstance(value, numbers.Integral) and float(value).is_integer():
            value = int(value)
        if isinstance(value, numbers.Integral) and _INT32[0] <= value <= _INT32[1]:
            return int(value)
    raise CosimError(f"parameter {variable.name} is an FMI {kind}: {value!r} "
                     f"({type(value).__name__}) is not one")


def parameter_routes(parameters: Mapping[str, Mapping[str, ScalarVariable]],
                     ) -> tuple[dict[str, tuple[str, ScalarVariable]], dict[str, tuple[str, ...]]]:
    """(routes, shared) of the parameters each FMU declares (``{role: {name: variable}}``).

    ``routes`` maps a name to (role, variable): ``plant.NAME`` and ``controller.NAME`` always,
    a bare NAME when one FMU alone declares it. ``shared`` maps each name that several FMUs
    declare to those FMUs: the bare name is then ambiguous.
    """
    routes: dict[str, tuple[str, ScalarVariable]] = {}
    owners: dict[str, list[str]] = {}
    for role, variables in parameters.items():
        for name, variable in variables.items():
            routes[QUALIFIERS[role] + name] = (role, variable)
            owners.setdefault(name, []).append(role)
    shared = {name: tuple(roles) for name, roles in owners.items() if len(roles) > 1}
    for role, variables in parameters.items():
        for name, variable in variables.items():
            if name not in shared:
                routes[name] = (role, variable)
    return routes, shared


def ambiguous(name: str, roles: tuple[str, ...]) -> str:
    """The message for a parameter name that several FMUs declare."""
    return (f"{name} is a parameter of both the {' and the '.join(roles)}: write "
            f"{' or '.join(QUALIFIERS[role] + name for role in roles)}")


# --------------------------------------------------------------------------------------------
# The master.


class CoSimulation:
    """The plant and controller FMUs, extracted and instantiated once, run as often as wanted.

    Use as a context manager (or call :meth:`close`): it terminates and frees the healthy
    instances and removes the extracted files. ``wiring`` runs a plant FMU that is not fiac's
    (its outputs are then recorded under their own names after the controller's variables,
    :attr:`columns`); without it the plant must be fiac's.
    """

    def __init__(self, plant_fmu: str | Path | None = None,
                 controller_fmu: str | Path | None = None, wiring: Wiring | None = None,
                 ) -> None:
        paths = {PLANT: Path(plant_fmu or DEFAULT_PLANT_FMU),
                 CONTROLLER: Path(controller_fmu or DEFAULT_CONTROLLER_FMU)}
        for role, path in paths.items():
            if not path.is_file():
                raise CosimError(f"the {role} FMU {path} does not exist: build the FMUs with "
                                 "`fiac build`")
        self._directory = Path(tempfile.mkdtemp(prefix="fiac_cosim_"))
        self._cleanup = weakref.finalize(self, shutil.rmtree, self._directory,
                                         ignore_errors=True)
        self._instances: dict[str, _Instance | None] = {PLANT: None, CONTROLLER: None}
        self._closed = False
        try:
            self._fmus = {
                PLANT: _Fmu.load(PLANT, paths[PLANT], self._directory / PLANT)
                if wiring is None else
                _Fmu.load_plant(paths[PLANT], self._directory / PLANT, wiring),
                CONTROLLER: _Fmu.load(CONTROLLER, paths[CONTROLLER],
                                      self._directory / CONTROLLER)}
            self._routes, self._shared = parameter_routes(
                {role: fmu.parameters for role, fmu in self._fmus.items()})
            for role, fmu in self._fmus.items():
                self._instances[role] = fmu.instantiate()
        except BaseException:
            self.close()
            raise
        plant, controller = self._fmus[PLANT], self._fmus[CONTROLLER]
        self._wiring = wiring or Wiring()
        # Positions in the output lists of what the loop passes on, and what a row records:
        # fiac's plant: its outputs then the controller's (COLUMNS); any other plant: x1, x2,
        # the controller's outputs, then the plant's outputs under their own names.
        self._x_positions = [plant.output_names.index(name)
                             for name in (self._wiring.x1, self._wiring.x2)]
        self._u_position = controller.output_names.index(CONTROL)
        if wiring is None:
            self.columns, self._recorded = COLUMNS, None
        else:
            taken = set(MEASURED) | set(controller.output_names)
            kept = [i for i, name in enumerate(plant.output_names)
                    if name not in MEASURED or getattr(wiring, name) != name]
            self._recorded = (*self._x_positions, *kept)
            self.columns = (*MEASURED, *controller.output_names,
                            *(QUALIFIERS[PLANT] + name if name in taken else name
                              for name in (plant.output_names[i] for i in kept)))

    # ----------------------------------------------------------------------------------------

    def __enter__(self) -> CoSimulation:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Terminate and free the healthy instances (a fatal one is abandoned); remove the
        extracted FMUs. Idempotent."""
        self._closed = True
        try:
            for role, instance in self._instances.items():
                if instance is not None:
                    self._instances[role] = None
                    instance.release()
        finally:
            self._cleanup()

    @property
    def parameter_names(self) -> dict[str, tuple[str, ...]]:
        """The parameters each FMU declares: ``{"plant": (...), "controller": (...)}``."""
        return {role: tuple(fmu.parameters) for role, fmu in self._fmus.items()}

    # ----------------------------------------------------------------------------------------

    def _assignments(self, parameters: Mapping[str, object] | None,
                     ) -> dict[str, dict[str, tuple[list[int], list[object]]]]:
        """Per FMU and FMI type, (value references, values) to set; checked before any call."""
        grouped: dict[str, dict[str, tuple[list[int], list[object]]]] = {
            PLANT: {}, CONTROLLER: {}}
        for name, value in (parameters or {}).items():
            route = self._routes.get(name)
            if name in self._shared:
                raise CosimError(ambiguous(name, self._shared[name]))
            if route is None:
                raise CosimError(f"unknown parameter {name!r}"
                                 f"{closest(str(name), list(self._routes))}")
            role, variable = route
            kind = variable.type
            if kind == "Enumeration" and self._fmus[role].description.fmiVersion == "2.0":
                kind = "Integer"  # FMI 2.0 sets an Enumeration with fmi2SetInteger
            refs, values = grouped[role].setdefault(kind, ([], []))
            refs.append(variable.valueReference)
            values.append(_fmi_value(variable, value))
        return grouped

    def _ready(self) -> dict[str, _Instance]:
        """Both instances in the instantiated state: fmi2Reset on a used instance, a new
        instance in place of a fatal one (which is abandoned, untouched)."""
        ready = {}
        for role, instance in self._instances.items():
            if instance is not None and instance.state not in ("instantiated", "fatal"):
                try:
                    instance.slave.reset()
                    instance.state = "instantiated"
                except FMICallException as error:
                    instance.failed(error.status)
                    if instance.state != "fatal":
                        raise CosimError(f"fmi2Reset of the {role} failed: {error}") from error
            if instance is None or instance.state == "fatal":
                if instance is not None:
                    instance.release()  # abandoned
                self._instances[role] = None
                instance = self._instances[role] = self._fmus[role].instantiate()
            instance.log_start = len(instance.log)
            ready[role] = instance
        return ready

    def run(self, parameters: Mapping[str, object] | None = None, stop_time: float = 20.0,
            step_size: float = 1e-3, start_time: float = 0.0,
            progress: Progress | None = None, host: HostSignals | None = None,
            ) -> SimulationResult:
        """One closed-loop run from ``start_time`` to ``stop_time`` with a fixed step.

        ``parameters`` maps FMU parameter names (of either FMU; ``plant.NAME`` or
        ``controller.NAME`` for a name both declare) to values. ``progress``, if given, is
        called with the fraction done about every 1 % of the run. ``host``: the signals the
        host gives the controller beside the measurement, taken at the instant of the
        measurement. A failing FMU call ends the run: the rows recorded so far are kept,
        ``status`` is ``violation`` if the FMU logged that a state left its band, else
        ``error``, and ``message`` has the FMU's text.
        Ctrl-C ends it at the next 1 % with :class:`fiac.engines.result.RunInterrupted`, which
        carries the rows recorded (the FMUs are terminated, not failed).
        """
        with interruptible() as pressed:
            return self._run(parameters, stop_time, step_size, start_time, progress, host,
                             pressed)

    def _run(self, parameters: Mapping[str, object] | None, stop_time: float,
             step_size: float, start_time: float, progress: Progress | None,
             host: HostSignals | None, pressed: Callable[[], bool]) -> SimulationResult:
        """:meth:`run`, ``pressed()`` telling whether Ctrl-C came."""
        clock = time.perf_counter()
        if self._closed:
            raise CosimError("this CoSimulation is closed")
        n = communication_points(start_time, stop_time, step_size)
        assignments = self._assignments(parameters)
        host = host or HostSignals()
        times = start_time + np.arange(n + 1) * step_size
        inputs = self._measurement(host, times)
        measure, plain = inputs.measure, inputs.measure is None and self._recorded is None
        instances = self._ready()
        plant, controller = instances[PLANT], instances[CONTROLLER]
        data = np.zeros(n + 1, dtype=result_dtype(self.columns))
        rows = data.view(np.float64).reshape(n + 1, 1 + len(self.columns))
        rows[1:, 0] = times[1:]  # t0 + k·h as the loop computes it; row 0 keeps t0 itself
        rows[0, 0] = start_time

        p_slave, c_slave = plant.slave, controller.slave
        p_out, c_out = plant.fmu.output_refs, controller.fmu.output_refs
        c_in = [controller.fmu.variables[name].valueReference for name in inputs.names]
        p_in = plant.fmu.input_refs
        iu, (i1, i2) = self._u_position, self._x_positions
        # the plant may be set back to an earlier point (_Checkpoint), the controller not
        p_step, p_get, p_set = loop_calls(p_slave, p_out, p_in, restored=True)
        c_step, c_get, c_set = loop_calls(c_slave, c_out, c_in, restored=False)
        # The FMUs exchange their values through memory laid out as a row of fiac's result
        # (time, the plant's outputs, the controller's outputs): the plant writes its outputs
        # at p_at, the controller reads x1, x2 from x_at and writes its outputs at c_at, the
        # plant reads u from u_at (offsets in bytes). For fiac's plant measured alone (the common
        # case) that memory is the result's row of the communication point (from base on,
        # row_bytes a row): nothing is copied. Otherwise it is the one row of a _Relay, which
        # computes the controller's inputs and records each row in Python.
        width = sizeof(c_double)
        p_at, c_at = width, width * (1 + len(p_out))
        u_at = c_at + width * iu
        relay = None
        if plain and i2 == i1 + 1:
            base, row_bytes, x_at = address(rows), rows.strides[0], width * (1 + i1)
        else:
            relay = _Relay(len(p_out), len(c_out), len(c_in), (i1, i2), measure,
                           self._recorded, rows)
            base, row_bytes, x_at = addressof(relay.block), 0, relay.inputs_at
        stride = max(1, n // 100)
        checkpoint = _Checkpoint(plant, self._wiring, self.columns.index(CONTROL) + 1,
                                 host.locate_exits)

        who, t, k, stepping = plant, start_time, -1, False
        status, message, violation_time, violation = "ok", "", None, None
        try:
            for instance in (plant, controller):
                who = instance
                instance.slave.setupExperiment(startTime=start_time, stopTime=stop_time)
                instance.slave.enterInitializationMode()
                instance.state = "initialization"
                for kind, (refs, values) in assignments[instance.fmu.role].items():
                    getattr(instance.slave, f"set{kind}")(refs, values)
            who = plant
            p_slave.exitInitializationMode()
            plant.state = "stepping"
            p_get(base + p_at)
            who = controller
            if relay is not None:
                relay.measure(0)
            c_set(base + x_at)
            c_slave.exitInitializationMode()
            controller.state = "stepping"
            c_get(base + c_at)
            who = plant
            p_set(base + u_at)
            if relay is not None:
                relay.record(0)
            stepping = True
            for first in range(0, n, stride):
                last = min(n, first + stride)
                checkpoint.take(first)
                for k in range(first, last):
                    t = start_time + k * step_size
                    at = base + (k + 1) * row_bytes  # the values of communication point k + 1
                    who = plant
                    p_step(t, step_size)
                    p_get(at + p_at)
                    who = controller
                    if relay is not None:
                        relay.measure(k + 1)
                    c_set(at + x_at)
                    c_step(t, step_size)
                    c_get(at + c_at)
                    who = plant
                    p_set(at + u_at)
                    if relay is not None:
                        relay.record(k + 1)
                if progress is not None:
                    progress(last / n)
                if pressed():
                    status, k = "interrupted", last
                    break
            else:
                k = n
            for instance in (plant, controller):
                who = instance
                instance.slave.terminate()
                instance.state = "terminated"
        except FMICallException as error:
            who.failed(error.status)
            message, reported = _failure(who, error, t, step_size)
            found = None
            if stepping and 0 <= k < n:  # a step failed: where in it did the plant leave?
                found = checkpoint.locate(k, rows, start_time, step_size)
            status, message, violation_time, violation = classify_step_failure(
                found, t, message, reported)
        except HostSignalError as error:
            status, message = "error", str(error)
        checkpoint.discard()
        recorded = k + 1 if stepping else 0  # rows 0..k: up to the last point reached
        result = SimulationResult(data[:recorded].copy(), status, message, violation_time,
                                  time.perf_counter() - clock, _messages(plant, controller),
                                  violation)
        if status == "interrupted":
            raise RunInterrupted(result, start_time + k * step_size)
        return result

    def _measurement(self, host: HostSignals, times: np.ndarray) -> _Measurement:
        """The controller's inputs at each communication point: the measured states, the
        host's signals and the known dynamics (checked against the controller FMU)."""
        known = host.known_dynamics
        names = (*MEASURED, *host.names, *((host.known_input,) if known else ()))
        variables = self._fmus[CONTROLLER].variables
        for name in names:
            if name not in variables or variables[name].causality != "input":
                raise CosimError(f"the controller FMU has no input {name!r}: rebuild it with "
                                 "`fiac build`")
        if known is None and not host.names:  # the measurement alone (inlined by run)
            return _Measurement(names, None)
        table = (host.table(times) if host.table is not None and host.names
                 else np.empty((len(times), 0)))
        return _Measurement(names, _HostInputs(self._x_positions, table.tolist(),
                                               times.tolist(), known))


class HostSignalError(FiacError):
    """The host's known dynamics could not be evaluated at a measured state."""


@dataclass(frozen=True)
class _Measurement:
    """The controller's inputs of the loop: their ``names`` and ``measure(j, p)``, their
    values at communication point ``j`` from the plant's outputs ``p`` there (None: the
    measured states alone, x1 and x2 of ``p``)."""

    names: tuple[str, ...]
    measure: Callable[[int, list[float]], tuple[float, ...]] | None


class _HostInputs:
    """``measure`` with the host's signals (a row of ``table`` per point) and its known
    dynamics, evaluated at the measured state and the point's time."""

    def __init__(self, positions: list[int], table: list[list[float]], times: list[float],
                 known: Callable[[float, float, float], float] | None) -> None:
        self.i1, self.i2 = positions
        self.table = table
        self.times = times
        self.known = known

    def __call__(self, j: int, p: list[float]) -> tuple[float, ...]:
        x1, x2 = p[self.i1], p[self.i2]
        if self.known is None:
            return (x1, x2, *self.table[j])
        t = self.times[j]
        try:
            f = self.known(t, x1, x2)
        except (ArithmeticError, ValueError, TypeError) as error:
            raise HostSignalError(f"t = {t:.10g} s: the known dynamics cannot be evaluated at "
                                  f"x1 = {x1!r}, x2 = {x2!r}: {error}") from None
        return (x1, x2, *self.table[j], f)


class _Relay:
    """The loop's values when the result's row cannot be the memory the FMUs exchange
    through (host signals, a plant of the user's own): a ctypes array laid out as fiac's
    result row, followed by the controller's inputs (at byte offset ``inputs_at``).

    :meth:`measure` sets the controller's inputs at communication point ``j`` from the plant's
    outputs ``p`` there: x1 and x2 (at ``positions`` in ``p``), or ``measure(j, p)``.
    :meth:`record` writes the row of ``j`` into ``rows`` (all but the time): all outputs of
    both FMUs (fiac's plant, ``recorded`` None), or x1, x2, the controller's outputs and the
    plant's outputs at the positions ``recorded[2:]``.
    """

    def __init__(self, plant_outputs: int, controller_outputs: int, inputs: int,
                 positions: tuple[int, int],
                 measure: Callable[[int, list[float]], tuple[float, ...]] | None,
                 recorded: tuple[int, ...] | None, rows: np.ndarray) -> None:
        self.plant = slice(1, 1 + plant_outputs)
        self.controller = slice(self.plant.stop, self.plant.stop + controller_outputs)
        self.inputs = slice(self.controller.stop, self.controller.stop + inputs)
        self.block = (c_double * self.inputs.stop)()
        self.inputs_at = sizeof(c_double) * self.inputs.start
        self.positions = positions
        self.measure_inputs = measure
        self.recorded = recorded
        self.rows = rows

    def measure(self, j: int) -> None:
        """Set the controller's inputs of communication point ``j``."""
        p = self.block[self.plant]
        if self.measure_inputs is None:
            i1, i2 = self.positions
            self.block[self.inputs] = (p[i1], p[i2])
        else:
            self.block[self.inputs] = self.measure_inputs(j, p)

    def record(self, j: int) -> None:
        """Record the row of communication point ``j`` (all but its time)."""
        p, c = self.block[self.plant], self.block[self.controller]
        if self.recorded is None:
            self.rows[j, 1:] = (*p, *c)
        else:
            i1, i2, *kept = self.recorded
            self.rows[j, 1:] = (p[i1], p[i2], *c, *(p[i] for i in kept))


def _failure(instance: _Instance, error: FMICallException, t: float,
             step_size: float) -> tuple[str, BandExit | None]:
    """(message, the violation the FMU logged, if it did) of a run that ``error`` of
    ``instance`` ended; ``t`` is the last communication point reached."""
    logged = instance.errors()
    text = "\n".join(logged) if logged else "(the FMU logged no message)"
    message = (f"t = {t:.10g} s: {error.function} of the {instance.fmu.role} returned "
               f"{status_label(error.status).lower()}: {text}")
    end = t + step_size if error.function in ("fmi2DoStep", "fmi3DoStep") else t
    for line in logged:
        found = VIOLATION_PATTERN.search(line)
        if found:
            return message, logged_exit(line, logged_violation_time(float(found.group(1)), end))
    return message, None


class _Checkpoint:
    """The plant FMU's state (fmi2GetFMUstate) at a recent communication point, to find
    where in a failing step the plant left its band (:func:`fiac.violations.locate_exit`).

    :meth:`take` saves the state at the start of every chunk of the run (about 100 per run,
    each a few microseconds); :meth:`locate` restores it, steps the plant again with the
    recorded u up to the start of the failing step (the same calls with the same inputs: the
    same state) and locates the exit in that step. Nothing is done for a plant FMU without
    canGetAndSetFMUstate, nor when not ``enabled`` (bands from the host: the exit is then the
    controller's report at the communication point).
    """

    def __init__(self, plant: _Instance, wiring: Wiring, u_column: int,
                 enabled: bool = True) -> None:
        self.plant = plant
        self.wiring = wiring
        self.u_column = u_column
        self.enabled = enabled and bool(plant.fmu.description.coSimulation.canGetAndSetFMUstate)
        self.step = 0
        self.state: object | None = None

    def take(self, step: int) -> None:
        """Save the plant's state at communication point ``step`` (freeing the last one)."""
        if self.enabled:
            self.discard()
            try:
                self.state = self.plant.slave.getFMUstate()
            except FMICallException:  # not as capable as it says: run on without
                self.enabled = False
            self.step = step

    def discard(self) -> None:
        """Free the saved state (not on a fatal instance: nothing may be called on it)."""
        if self.state is not None and self.plant.state != "fatal":
            self.plant.slave.freeFMUstate(self.state)
        self.state = None

    def locate(self, failed: int, rows: np.ndarray, start_time: float,
               step_size: float) -> BandExit | None:
        """Where the plant left its band in the step from communication point ``failed``,
        given the recorded rows (whose u column is the input of each step); None if it did
        not, or if the plant FMU cannot be taken back (its state, an fmi2Error or worse)."""
        if self.state is None or self.plant.state not in ("stepping", "discarded"):
            return None
        slave, plant, u_column = self.plant.slave, self.plant, self.u_column
        (u_ref,) = plant.fmu.input_refs
        mark = len(plant.log)
        try:
            slave.setFMUstate(self.state)
            for k in range(self.step, failed):
                slave.setReal([u_ref], [float(rows[k, u_column])])
                slave.doStep(start_time + k * step_size, step_size)
            slave.setReal([u_ref], [float(rows[failed, u_column])])
            x_refs = [plant.fmu.variables[name].valueReference
                      for name in (self.wiring.x1, self.wiring.x2)]
            return locate_exit(FmuPlant(slave, x_refs, plant.failed),
                               start_time + failed * step_size, step_size)
        except FMICallException as error:
            if error.status >= ERROR:
                plant.failed(error.status)
            return None
        finally:
            del plant.log[mark:]  # the messages of the trial steps are not the run's


class FmuPlant:
    """:class:`fiac.violations.Plant` over a plant FMU's fmpy slave whose input u is set:
    fmi2GetFMUstate, fmi2SetFMUstate, fmi2FreeFMUstate and fmi2DoStep, with (x1, x2) read by
    the value references ``x_refs``. A step that returns fmi2Discard counts as failed (the
    plant diverged); fmi2Error or worse ends the search (re-raised, after ``on_failure`` is
    told the status). No state is freed once the FMU returned fmi2Fatal."""

    def __init__(self, slave: FMU2Slave, x_refs: list[int],
                 on_failure: Callable[[int], object] | None = None) -> None:
        self.slave = slave
        self.x_refs = x_refs
        self.on_failure = on_failure
        self.fatal = False

    def save(self) -> object:
        return self.slave.getFMUstate()

    def restore(self, state: object) -> None:
        self.slave.setFMUstate(state)

    def discard(self, state: object) -> None:
        if not self.fatal:
            self.slave.freeFMUstate(state)

    def step(self, t: float, h: float) -> tuple[float, float] | None:
        try:
            self.slave.doStep(t, h)
        except FMICallException as error:
            if error.status < ERROR:
                return None
            self.fatal = error.status >= FATAL
            if self.on_failure is not None:
                self.on_failure(error.status)
            raise
        x1, x2 = self.slave.getReal(self.x_refs)
        return x1, x2


def _messages(*instances: _Instance) -> list[str]:
    """The run's FMU log lines of ``instances`` in arrival order, as fmpy prints them
    ("[ERROR] ...")."""
    records = sorted(record for instance in instances
                     for record in instance.log[instance.log_start:])
    return [f"[{status_label(status)}] {text}" for _, status, text in records]


def simulate(parameters: Mapping[str, object] | None = None, stop_time: float = 20.0,
             step_size: float = 1e-3, start_time: float = 0.0,
             plant_fmu: str | Path = DEFAULT_PLANT_FMU,
             controller_fmu: str | Path = DEFAULT_CONTROLLER_FMU,
             progress: Progress | None = None, wiring: Wiring | None = None,
             host: HostSignals | None = None) -> SimulationResult:
    """One co-simulation run (a :class:`CoSimulation` opened and closed around it)."""
    with CoSimulation(plant_fmu, controller_fmu, wiring) as sim:
        return sim.run(parameters, stop_time, step_size, start_time, progress, host)


class MasterEngine:
    """The fiac master as an engine, keeping its extracted FMUs and instances across runs
    (fmi2Reset)."""

    def __init__(self, models: Path | None = None) -> None:
        self.models = models
        self._simulation: CoSimulation | None = None

    def __call__(self, parameters: Mapping[str, object], stop_time: float, step_size: float,
                 progress: Callable[[float], None] | None = None) -> SimulationResult:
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
