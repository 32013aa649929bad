"""The FMI 2.0 side shared by the two FMUs: variables, error paths and FMU state.

Nothing here computes any control or plant quantity. :class:`FiacSlave` generates the FMI
variables of one FMU from :mod:`fiac.core.parameters` (the inputs and outputs from ``SIGNALS``, the
parameters from ``PARAMETERS``), hands parameter values and inputs to the core object
(:class:`fiac.core.controller.FIACController` or :class:`fiac.core.plant.FIACPlant`) and copies the
core's output attributes back after each step.

pythonfmu 0.7 reports only OK, Discard (``do_step`` returns False) and Fatal (any exception).
The wrappers therefore:

* log every problem with :meth:`Fmi2Slave.log` before reporting it (the text of an exception
  does not reach the host otherwise);
* fail initialisation (fmi2Fatal) on an invalid parameter or initial state: the message names
  the variable, its value and the allowed range;
* never raise in ``do_step``: a non-finite input, a state reaching its band or an invalid
  tunable-parameter change gives fmi2Discard. The core's contract does the rest: a step that
  raises leaves the core exactly as it was, and a step that returns has finite outputs, so the
  outputs keep their last valid values (never NaN).

This file is copied unchanged into both FMUs; the two scripts ``FIACController.py`` and
``FIACPlant.py`` only name their core. Every import is relative: inside an FMU this is a module of
the FMU's private package (``slave_module.py``), beside its copies of the core (``core/``) and of
pythonfmu's runtime (``pythonfmu/``), and uses nothing else but the standard library.
"""

from __future__ import annotations

import traceback
from typing import Any, ClassVar

from .core import __version__
from .core.errors import FiacError, ParameterError
from .core.parameters import Parameter, Signal, Value, for_fmu, input_start, resolve, signals
from .pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from .pythonfmu.enums import Fmi2Status

#: Tag of the FMU state dictionaries (checked when a state is restored or deserialized).
STATE_FORMAT = "fiac-fmu-state/1"

_VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}

# The life cycle of an instance (FMI 2.0 co-simulation state machine, as far as it matters here).
INSTANTIATED = "instantiated"
INITIALIZATION = "initialization"
STEPPING = "stepping"
TERMINATED = "terminated"


class FiacSlave(Fmi2Slave):
    """Common base of the two FMUs: everything except which core they wrap.

    Subclasses set :attr:`fmu` (``"plant"`` or ``"controller"``), :attr:`direct_feedthrough`
    and implement :meth:`_make_core`.
    """

    #: Which FMU of :mod:`fiac.core.parameters` this is.
    fmu: ClassVar[str]
    #: True if the outputs depend on the inputs at the same instant (the controller): then the
    #: core is initialised with the inputs, ``core.initialize(t0, *inputs)``.
    direct_feedthrough: ClassVar[bool]
    author = "fiac"
    license = "MIT"
    version = __version__

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._declared = {p.name: p for p in for_fmu(self.fmu)}
        self._parameters: dict[str, Value] = {p.name: p.default for p in self._declared.values()}
        self._pending: dict[str, Value] = {}
        self._inputs = {s.name: input_start(s) for s in signals(self.fmu, "input")}
        self._outputs = {s.name: 0.0 for s in signals(self.fmu, "output")}
        self._core: Any = None
        self._mode = INSTANTIATED
        self._start_time = 0.0
        self._time = 0.0
        self._stale = True  # initial outputs must be recomputed (initialisation mode only)
        for signal in signals(self.fmu, "input"):
            self._register_input(signal)
        for signal in signals(self.fmu, "output"):
            self.register_variable(Real(
                signal.name, causality=Fmi2Causality.output,
                variability=Fmi2Variability.continuous, description=signal.description,
                getter=lambda name=signal.name: self._output(name)))
        for parameter in self._declared.values():
            self._register_parameter(parameter)

    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None,
            debug: object = None) -> None:
        """Queue a message for the host's logger, prefixed with the model and instance name.

        The name lets a host that funnels several instances into one logger tell them apart
        (fmpy's ``addLoggerProxy`` keeps a single Python logger per process, so whoever called
        it last receives every proxied message). FMI 2.0 passes the message to the logger as
        a printf format (a literal ``%s`` there can crash the host), so every ``%`` is doubled.
        """
        text = f"{self.modelName} {self.instance_name}: {msg}"
        super().log(text.replace("%", "%%"), status, category, debug)

    # ----------------------------------------------------------------------------------------
    # What a subclass provides.

    @staticmethod
    def _make_core(values: dict[str, Value]) -> Any:
        """A new core object for the (already resolved) parameter ``values``."""
        raise NotImplementedError

    def _initialization_warnings(self, values: dict[str, Value]) -> list[str]:
        """Messages logged as warnings once initialisation with ``values`` has succeeded
        (settings that are valid but have no effect); none by default."""
        return []

    # ----------------------------------------------------------------------------------------
    # Variables.

    def _register_input(self, signal: Signal) -> None:
        def setter(value: float, name: str = signal.name) -> None:
            self._inputs[name] = float(value)
            self._stale = True

        self.register_variable(Real(
            signal.name, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            description=signal.description, getter=lambda: self._inputs[signal.name],
            setter=setter))

    def _register_parameter(self, parameter: Parameter) -> None:
        variability = Fmi2Variability.tunable if parameter.tunable else Fmi2Variability.fixed
        self.register_variable(_VARIABLE_TYPES[parameter.kind](
            parameter.name, causality=Fmi2Causality.parameter, variability=variability,
            description=parameter.description,
            getter=lambda: self._pending.get(parameter.name, self._parameters[parameter.name]),
            setter=lambda value: self._set_parameter(parameter, value)))

    def _set_parameter(self, parameter: Parameter, value: Value) -> None:
        """Store a value set by the host; it is checked when it reaches the core.

        Before the end of initialisation every parameter may be set and the whole set is
        checked in ``exit_initialization_mode``. Afterwards a tunable parameter is applied
        through the core's ``set_parameter`` at the next ``do_step``; a fixed one is refused.
        """
        if self._mode in (INSTANTIATED, INITIALIZATION):
            self._parameters[parameter.name] = value
            self._stale = True
        elif parameter.tunable:
            self._pending[parameter.name] = value
        else:
            self.log(f"parameter {parameter.name} is fixed: it cannot be changed after "
                     f"initialisation; the value {value!r} is ignored and "
                     f"{self._parameters[parameter.name]!r} kept", Fmi2Status.warning)

    def _output(self, name: str) -> float:
        """An output's value: the core's once stepping, and after fmi2Terminate (FMI 2.0: the
        final values); during initialisation it reflects the current inputs."""
        if self._mode in (STEPPING, TERMINATED) and self._core is not None:
            return getattr(self._core, name)
        if self._mode == INITIALIZATION and self._stale:
            try:
                self._start()
            except Exception:  # reported, with its message, by exit_initialization_mode
                self._core = None
        return self._outputs[name]

    # ----------------------------------------------------------------------------------------
    # FMI callbacks.

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Remember the start time."""
        self._start_time = self._time = float(start_time)

    def enter_initialization_mode(self) -> None:
        """Parameters and inputs may now be set; outputs follow them."""
        self._mode = INITIALIZATION
        self._stale = True

    def exit_initialization_mode(self) -> None:
        """Create and initialise the core: the outputs are valid from here on.

        On an invalid parameter or initial state the error is logged and re-raised, which
        pythonfmu turns into fmi2Fatal (the only failure status it can return here).
        """
        try:
            self._start()
        except Exception as error:
            self._core = None
            self._log_error("initialisation failed", error, Fmi2Status.error)
            raise
        self._mode = STEPPING
        for message in self._initialization_warnings(self._parameters):
            self.log(message, Fmi2Status.warning)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance the core over [current_time, current_time + step_size].

        Returns False (fmi2Discard) if the step cannot be taken; the instance is then exactly
        as it was before the call, so the host may retry (e.g. with a shorter step) or stop.
        """
        if self._mode != STEPPING or self._core is None:
            self.log(f"do_step called before a successful initialisation (mode {self._mode})",
                     Fmi2Status.error)
            return False
        try:
            if self._pending and not self._apply_pending():
                return False
            self._step(current_time, step_size)
        except Exception as error:  # the core is unchanged (its contract)
            self._log_error(f"step from t = {current_time:.10g} s with h = {step_size:.6g} s "
                            "discarded", error, Fmi2Status.discard)
            return False
        self._time = current_time + step_size
        return True

    def terminate(self) -> None:
        """Nothing to release: the core is plain Python."""
        self._mode = TERMINATED

    # ----------------------------------------------------------------------------------------
    # The core.

    def _start(self) -> None:
        """Create the core from the parameters, initialise it and read its outputs."""
        values = resolve(self.fmu, self._parameters)
        core = self._make_core(values)
        inputs = tuple(self._inputs.values()) if self.direct_feedthrough else ()
        core.initialize(self._start_time, *inputs)
        outputs = self._core_outputs(core)
        self._core, self._outputs, self._parameters, self._stale = core, outputs, values, False

    def _step(self, current_time: float, step_size: float) -> None:
        self._core.step(current_time, step_size, *self._inputs.values())

    def _core_outputs(self, core: Any) -> dict[str, float]:
        return {name: float(getattr(core, name)) for name in self._outputs}

    def _apply_pending(self) -> bool:
        """Hand the tunable parameters set since the last step to the core.

        Each value is checked by the core's ``set_parameter``; an invalid one is logged and
        dropped (the previous value stays in force) and the step is discarded.
        """
        ok = True
        pending, self._pending = self._pending, {}
        for name, value in pending.items():
            try:
                self._core.set_parameter(name, value)
            except ParameterError as error:
                ok = False
                self._log_error(f"t = {self._time:.6g} s: tunable parameter not changed",
                                error, Fmi2Status.discard)
            else:
                self._parameters[name] = self._declared[name].check(value)
        return ok

    def _log_error(self, context: str, error: BaseException, status: Fmi2Status) -> None:
        """Log ``error`` for the host: the core's message, or a traceback otherwise.

        An ArithmeticError or ValueError that the core did not raise on purpose (e.g. "math
        domain error" once a state has diverged to infinity) is reported as a numerical
        failure, anything else as an internal error.
        """
        if isinstance(error, FiacError):
            detail = str(error)
        else:
            kind = "numerical failure" if isinstance(error, (ArithmeticError, ValueError)) \
                else "internal error"
            detail = f"{kind}: " + "".join(
                traceback.format_exception(type(error), error, error.__traceback__)).strip()
        self.log(f"{context}: {detail}", status)

    # ----------------------------------------------------------------------------------------
    # FMU state (fmi2GetFMUstate / fmi2SetFMUstate / (de)serialisation).
    #
    # pythonfmu keeps the object returned by _get_fmu_state and serialises it with
    # Fmi2Slave._fmu_state_to_bytes (JSON, which writes floats with repr: exact round trip,
    # NaN and infinities included), so a dictionary of plain values and lists is enough.

    def _get_fmu_state(self) -> dict[str, Any]:
        """A copy of the complete state: the core's, inputs, outputs, parameters, time."""
        return {
            "format": STATE_FORMAT,
            "fmu": self.fmu,
            "mode": self._mode,
            "start_time": self._start_time,
            "time": self._time,
            "stale": self._stale,
            "parameters": dict(self._parameters),
            "pending": dict(self._pending),
            "inputs": dict(self._inputs),
            "outputs": {name: self._output(name) for name in self._outputs},
            "core": None if self._core is None else list(self._core.get_state()),
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`_get_fmu_state` (of this FMU, in any instance)."""
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT or \
                state.get("fmu") != self.fmu:
            self.log(f"not an FMU state of the {self.fmu} FMU ({STATE_FORMAT})",
                     Fmi2Status.error)
            raise ValueError("invalid FMU state")
        core = None
        if state["core"] is not None:
            core = self._make_core(resolve(self.fmu, state["parameters"]))
            core.set_state(list(state["core"]))
        self._core = core
        self._mode = state["mode"]
        self._start_time = state["start_time"]
        self._time = state["time"]
        self._stale = state["stale"]
        self._parameters = dict(state["parameters"])
        self._pending = dict(state["pending"])
        self._inputs = {name: float(state["inputs"][name]) for name in self._inputs}
        self._outputs = {name: float(state["outputs"][name]) for name in self._outputs}
