"""FMI 3.0 co-simulation FMUs through fmpy's FMU3Slave, and the closed loop over every output.

:class:`Fmu3` and :class:`Instance3` mirror the FMI 2.0 harness of conftest (``Fmu``,
``Instance``: set/get by name, enter/exit initialisation, step returning the status), so
:func:`full_loop` runs the same Gauss-Seidel loop plant -> controller over instances of either
FMI version and records every output of both FMUs at every communication point.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

OK, DISCARD, ERROR, FATAL = 0, 2, 3, 4

#: The logger callbacks of every instance created, kept for the whole process: an FMU may
#: still log through one while fmpy frees the instance.
_CALLBACKS: list[object] = []


class Fmu3:
    """One FMI 3.0 FMU, extracted once."""

    def __init__(self, path: Path, directory: Path) -> None:
        self.path = path
        self.directory = str(extract(str(path), str(directory)))
        self.description = read_model_description(str(path))
        self.identifier = self.description.coSimulation.modelIdentifier
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.outputs = [v.name for v in self.description.modelVariables
                        if v.causality == "output" and not v.dimensions]

    def instance(self, name: str = "instance") -> Instance3:
        """A new instance (fmi3InstantiateCoSimulation, logging on)."""
        return Instance3(self, name)


class Instance3:
    """One instantiated FMI 3.0 co-simulation FMU; ``messages`` holds what it logged as
    ``(status, category, message)``."""

    def __init__(self, fmu: Fmu3, name: str) -> None:
        self.fmu = fmu
        self.messages: list[tuple[int, str, str]] = []
        self.fatal = False
        self.initialized = False
        self.slave = FMU3Slave(guid=fmu.description.guid, unzipDirectory=fmu.directory,
                               modelIdentifier=fmu.identifier, instanceName=name)

        def log(_env: object, status: int, category: bytes | None,
                message: bytes | None) -> None:
            self.messages.append((status, (category or b"").decode(),
                                  (message or b"").decode()))

        self.slave.instantiate(loggingOn=True, logMessage=log)
        _CALLBACKS.append(self.slave.logMessage)

    def text(self, status: int | None = None) -> str:
        """The logged messages (of one status), one per line."""
        return "\n".join(m for s, _, m in self.messages if status is None or s == status)

    def set(self, **values: object) -> None:
        """Set scalar variables of any type by name."""
        for name, value in values.items():
            variable = self.fmu.variables[name]
            setter = getattr(self.slave, f"set{variable.type}")
            self.call(setter, [variable.valueReference], [value])

    def get(self, *names: str) -> list:
        """Values of the named scalar variables."""
        result = []
        for name in names:
            variable = self.fmu.variables[name]
            getter = getattr(self.slave, f"get{variable.type}")
            result.append(getter([variable.valueReference])[0])
        return result

    def get_array(self, name: str) -> list[float]:
        """All values of the Float64 array variable ``name`` (one value reference)."""
        variable = self.fmu.variables[name]
        size = int(variable.dimensions[0].start)
        return self.slave.getFloat64([variable.valueReference], nValues=size)

    def outputs(self) -> dict[str, float]:
        """Every scalar output by name."""
        return dict(zip(self.fmu.outputs, self.get(*self.fmu.outputs), strict=True))

    def enter(self, t0: float = 0.0, **values: object) -> None:
        """fmi3EnterInitializationMode at ``t0`` and set ``values``."""
        self.call(self.slave.enterInitializationMode, None, t0)
        self.set(**values)

    def exit(self) -> None:
        """fmi3ExitInitializationMode."""
        self.call(self.slave.exitInitializationMode)
        self.initialized = True

    def start(self, t0: float = 0.0, **values: object) -> None:
        """:meth:`enter` then :meth:`exit`."""
        self.enter(t0, **values)
        self.exit()

    def step(self, t: float, h: float) -> int:
        """fmi3DoStep; the status (OK or DISCARD) instead of raising for a Discard."""
        try:
            self.call(self.slave.doStep, t, h)
        except FMICallException as error:
            if error.status == DISCARD:
                return DISCARD
            raise
        return OK

    def call(self, function: Callable[..., object], *args: object) -> object:
        """Call an FMI function; remember a fatal status (after which nothing may be called)."""
        assert not self.fatal, "FMI call after fmi3Fatal"
        try:
            return function(*args)
        except FMICallException as error:
            if error.status >= FATAL:
                self.fatal = True
            raise

    def free(self) -> None:
        """fmi3Terminate (if initialised) and fmi3FreeInstance; never after a fatal status."""
        assert not self.fatal
        if self.initialized:
            self.slave.terminate()
        self.slave.freeInstance()


def full_loop(plant: object, controller: object, steps: int, step_size: float,
              t0: float = 0.0,
              plant_values: Mapping[str, object] | None = None,
              controller_values: Mapping[str, object] | None = None,
              ) -> list[dict[str, float]]:
    """The Gauss-Seidel loop plant -> controller over instances of either FMI version (the
    controller sees the plant's x(t0) before it leaves initialisation; then the plant steps
    with u(t), the controller with x(t + h)): every output of both, per communication point,
    keyed ``plant.NAME`` and ``controller.NAME``, with ``time``."""
    def row(t: float) -> dict[str, float]:
        values = {"time": t}
        values.update({f"plant.{k}": v for k, v in plant.outputs().items()})
        values.update({f"controller.{k}": v for k, v in controller.outputs().items()})
        return values

    plant.start(t0, **(plant_values or {}))
    controller.enter(t0, **(controller_values or {}))
    x1, x2 = plant.get("x1", "x2")
    controller.set(x1=x1, x2=x2)
    controller.exit()
    rows = [row(t0)]
    for k in range(steps):
        t = t0 + k * step_size
        (u,) = controller.get("u")
        plant.set(u=u)
        assert plant.step(t, step_size) == OK
        x1, x2 = plant.get("x1", "x2")
        controller.set(x1=x1, x2=x2)
        assert controller.step(t, step_size) == OK
        rows.append(row(t0 + (k + 1) * step_size))
    return rows


def worst_relative_difference(rows: Sequence[Mapping[str, float]],
                              reference: Sequence[Mapping[str, float]]) -> float:
    """The largest |a - b| over every signal and row, relative to that signal's largest
    magnitude in ``reference`` (signals pass through zero, so a pointwise ratio would
    measure nothing). Both runs must have the same signals and length."""
    assert len(rows) == len(reference)
    scales = {key: max(abs(r[key]) for r in reference) or 1.0 for key in reference[0]}
    worst = 0.0
    for row, expected in zip(rows, reference, strict=True):
        assert row.keys() == expected.keys()
        for key, value in expected.items():
            worst = max(worst, abs(row[key] - value) / scales[key])
    return worst
