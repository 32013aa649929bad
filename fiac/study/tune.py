"""``fiac tune``: controller gains tuned over a set of scenarios, with the Pareto front.

A study (:class:`TuneSpec`) searches some controller gains (:class:`Gain`, each in a range,
linear or logarithmic) for the best trade-off of two or three objectives, each the worst case
over the scenarios (:class:`Scenario`: disturbance cases, plant or controller parameter sets,
the host's input signals), computed from the result at every communication step
(:func:`objectives`), on fiac's plant or on a plant FMU of the user's (:class:`PlantLoop`, the
connection, input files and known dynamics of ``fiac simulate``, :mod:`fiac.plant_connection`):

* ``tracking``: max |x1 - x_d| for t >= ``settle``;
* ``effort``: the RMS of u over the run (u held over each step, as the plant receives it);
* ``min_margin``: the smallest distance of x1 and x2 to their bands, as a fraction of the
  band's width (maximised);
* ``variation``: the total variation of u per second.

A trial is feasible when every scenario reaches its stop time inside its bands with
``min_margin >= min_margin``; a band exit, a Discard or an error makes it infeasible, and the
trial records why and when. The optimiser is Optuna's NSGA-II through its ask-and-tell
interface, one generation (``population`` trials) asked at a time and evaluated as Dask
futures on the sweep's cluster code (:mod:`fiac.study.sweep`: the FMU bytes scattered once, each
worker reusing its instances through fmi2Reset), so that a seed gives the same study on any
number of workers. The default setting is always trial 0. The study lives in an Optuna journal
file in the output folder: running the same command again continues it.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

from fiac.core.errors import FiacError
from fiac.core.parameters import BY_NAME, CONTROLLER, Parameter, Value, closest
from fiac.engines.result import SimulationResult, communication_points
from fiac.validation import (
    SettingsError,
    check_parameters,
    check_value,
    read_document,
    show,
)

if TYPE_CHECKING:
    import optuna
    from distributed import Client

    from fiac.engines.container import MonitoredLoop
    from fiac.plant_connection import PlantSetup
    from fiac.study.sweep.execution import FmuFiles

#: The objectives a study can use, and whether each is minimised or maximised.
OBJECTIVES: dict[str, str] = {"tracking": "minimize", "effort": "minimize",
                              "min_margin": "maximize", "variation": "minimize"}
DEFAULT_OBJECTIVES = ("tracking", "effort")
#: Disturbance cases of the default scenarios.
DEFAULT_CASES = (1, 2, 3)
#: The file of the Optuna study in the output folder (Optuna's journal storage: an SQLite
#: file costs about ten times as much per trial), and the study's name in it.
STUDY_FILE = "study.journal"
STUDY_NAME = "fiac-tune"
#: Default ranges reach this factor below and above a gain's default (inside its declaration).
RANGE_FACTOR = 10.0

Simulator = Callable[..., SimulationResult]


# -- what is searched -----------------------------------------------------------------------

@dataclass(frozen=True)
class Gain:
    """One searched controller parameter: its name, inclusive range and scale."""

    name: str
    low: float
    high: float
    log: bool = False

    def suggest(self, trial: optuna.Trial) -> float:
        """This gain's value in ``trial`` (Optuna's suggestion)."""
        return trial.suggest_float(self.name, self.low, self.high, log=self.log)

    @property
    def default(self) -> float:
        """The declared default."""
        return float(BY_NAME[self.name].default)


def default_range(parameter: Parameter) -> tuple[float, float]:
    """A search range around the default: from default / 10 to default x 10 (for a negative
    default the other way round; [-1, 1] around 0), cut to the declared range."""
    default = float(parameter.default)
    if default > 0:
        low, high = default / RANGE_FACTOR, default * RANGE_FACTOR
    elif default < 0:
        low, high = default * RANGE_FACTOR, default / RANGE_FACTOR
    else:
        low, high = -1.0, 1.0
    if parameter.minimum is not None:
        low = max(low, parameter.minimum)
    if parameter.maximum is not None:
        high = min(high, parameter.maximum)
    return low, high


def tunable(name: str, where: str) -> Parameter:
    """The declared controller parameter ``name`` (a Real); SettingsError naming the closest
    ones otherwise."""
    gains = [p.name for p in BY_NAME.values() if p.fmu == CONTROLLER and p.kind == "Real"]
    if name not in BY_NAME:
        raise SettingsError(f"{where}: unknown gain {name!r}{closest(name, gains)}")
    parameter = BY_NAME[name]
    if parameter.fmu != CONTROLLER or parameter.kind != "Real":
        raise SettingsError(f"{where}: {name} is not a Real parameter of the controller (the "
                            f"gains are {', '.join(gains)})")
    return parameter


def _bound(parameter: Parameter, text: object, where: str) -> float:
    try:
        value = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise SettingsError(f"{where}: {text!r} is not a number") from None
    if not (math.isfinite(value)
            and (parameter.minimum is None or value >= parameter.minimum)
            and (parameter.maximum is None or value <= parameter.maximum)):
        raise SettingsError(f"{where}: {show(value)} is outside the declared range "
                            f"{parameter.range_text()} of {parameter.name}")
    return value


def make_gains(names: Sequence[str], ranges: Mapping[str, object] | None = None,
               log: Iterable[str] = ()) -> list[Gain]:
    """The searched gains: ``names`` with ``ranges`` (name -> ``"LOW:HIGH"`` or (low, high);
    default :func:`default_range`) and the names in ``log`` searched on a log scale.
    SettingsError for an unknown name, a range outside the declared one or empty, a log
    range that is not positive, or a range or log scale of a gain not searched."""
    if not names:
        raise SettingsError("no gain to tune: name at least one (--gains k1,k2)")
    ranges, log = dict(ranges or {}), set(log)
    parameters = [tunable(name, "--gains") for name in names]
    repeated = sorted({name for name in names if list(names).count(name) > 1})
    if repeated:
        raise SettingsError(f"--gains names {', '.join(repeated)} more than once")
    for option, given in (("--range", ranges), ("--log", log)):
        for name in given:
            tunable(name, option)
            if name not in names:
                raise SettingsError(f"{option} {name}: {name} is not one of the tuned gains "
                                    f"({', '.join(names)})")
    gains = []
    for parameter in parameters:
        name, entry = parameter.name, ranges.get(parameter.name)
        where = f"--range {name}={entry}" if isinstance(entry, str) else f"--range {name}"
        if entry is None:
            low, high = default_range(parameter)
        else:
            parts = entry.split(":") if isinstance(entry, str) else list(entry)  # type: ignore[call-overload]
            if len(parts) != 2:
                raise SettingsError(f"{where}: expected LOW:HIGH")
            low, high = (_bound(parameter, part, where) for part in parts)
        if not low < high:
            raise SettingsError(f"{where}: the range [{show(low)}, {show(high)}] is empty "
                                "(LOW must be below HIGH)")
        if name in log and low <= 0:
            raise SettingsError(f"--log {name}: a log scale needs a positive range, not "
                                f"[{show(low)}, {show(high)}]")
        gains.append(Gain(name, low, high, name in log))
    return gains


@dataclass(frozen=True)
class Scenario:
    """One operating condition a setting must handle: a name, its FMU parameters and the
    host's input signals (an fmpy CSV file of the controller's inputs, or None)."""

    name: str
    parameters: dict[str, Value]
    input_file: str | None = None


@dataclass(frozen=True)
class PlantLoop:
    """What every scenario of a study shares beyond fiac's paper loop: a plant FMU of the
    user's (None: fiac's plant), how the controller meets it (``connect``, as ``fiac simulate
    --connect``) and the host's known dynamics (an expression of t, x1, x2). Paths are
    absolute: a Dask worker reads the plant and the input files where the study found them."""

    plant: str | None = None
    connect: dict[str, str] = field(default_factory=dict)
    known_dynamics: str | None = None


def case_scenarios(cases: Iterable[int]) -> list[Scenario]:
    """The disturbance cases of Table 2 as scenarios ``case 1``, ..."""
    cases = list(cases)
    if not cases:
        raise SettingsError("--cases: name at least one disturbance case")
    for case in cases:
        if case not in (0, 1, 2, 3):
            raise SettingsError(f"--cases: {case} is not a disturbance case (0, 1, 2, 3)")
    return [Scenario(f"case {case}", {"disturbance_case": case})
            for case in dict.fromkeys(cases)]


#: The entry of a scenario table that names its input file (the others are parameters).
INPUT_FILE = "input_file"


def load_scenarios(path: str | Path, own_plant: bool = False) -> list[Scenario]:
    """The scenarios of a TOML file: one table per scenario, its name the table's, its entries
    FMU parameters (``[heavy]`` / ``disturbance_case = 3`` / ``B = 4.0``) and optionally
    ``input_file = "signals.csv"`` (the host's signals, relative to the TOML file's folder).
    On fiac's plant each parameter is checked here against its declaration; on a plant of the
    user's (``own_plant``) with the plant's modelDescription when the study is checked."""
    from fiac.study.sweep.spec import toml_module

    tomllib = toml_module("--scenarios")
    data = read_document(path, tomllib.loads, tomllib.TOMLDecodeError, "TOML")
    scenarios = []
    for name, table in data.items():  # type: ignore[attr-defined]
        if not isinstance(table, dict):
            raise SettingsError(f"{path}: {name} must be a table of parameters ([{name}])")
        table = dict(table)
        inputs = table.pop(INPUT_FILE, None)
        if inputs is not None and not isinstance(inputs, str):
            raise SettingsError(f"{path} [{name}]: {INPUT_FILE} must be a file name in "
                                f"quotes, not {inputs!r}")
        try:
            values = (dict(table) if own_plant
                      else {key: check_value(key, value) for key, value in table.items()})
        except SettingsError as error:
            raise SettingsError(f"{path} [{name}]: {error}") from None
        scenarios.append(Scenario(name, values, None if inputs is None else
                                  str((Path(path).parent / inputs).resolve())))
    if not scenarios:
        raise SettingsError(f"{path}: no scenario (one table per scenario)")
    return scenarios


# -- the objectives -------------------------------------------------------------------------

def band_fraction(data: np.ndarray) -> np.ndarray:
    """The distance of x1 and x2 to the nearer edge of their bands as a fraction of the band's
    width, the smaller of the two, at every recorded time (negative: outside)."""
    from fiac.analysis import BAND_COLUMNS, band_distance

    fractions = [band_distance(data, state) / (data[upper] - data[lower])
                 for state, (lower, upper) in BAND_COLUMNS.items()]
    return np.minimum(*fractions)


def objectives(data: np.ndarray, settle: float) -> dict[str, float]:
    """The four objectives of one result recorded at every communication step (module
    docstring); NaN where the run did not get far enough."""
    nan = math.nan
    if len(data) < 2:
        return dict.fromkeys(OBJECTIVES, nan)
    time_, u = data["time"], data["u"]
    duration = float(time_[-1] - time_[0])
    after = time_ >= settle - 1e-9
    held = u[:-1]  # u(t_k) acts over [t_k, t_k + h]
    return {
        "tracking": float(np.max(np.abs(data["x1"][after] - data["x_d"][after])))
        if np.any(after) else nan,
        "effort": float(np.sqrt(np.mean(held * held))),
        "min_margin": float(np.min(band_fraction(data))),
        "variation": float(np.sum(np.abs(np.diff(u))) / duration),
    }


@dataclass
class Evaluation:
    """One setting over every scenario: the worst objectives, whether it is feasible, and if
    not, why (``reason``) and when (``when``: the time of the band exit or failure, or of the
    smallest margin, in the scenario named in ``reason``). ``stopped`` is true when a
    scenario did not reach its stop time (a band exit, a Discard or an error)."""

    tracking: float
    effort: float
    min_margin: float
    variation: float
    feasible: bool
    stopped: bool = False
    reason: str = ""
    when: float = math.nan
    wall_time: float = 0.0

    def value(self, name: str) -> float:
        """The objective ``name``."""
        return float(getattr(self, name))

    def constraint(self, stop_time: float, required: float) -> float:
        """Optuna's constraint value, at most 0 when feasible: ``required - min_margin`` for
        runs that finished, else 1 plus the fraction of the run not reached (an earlier stop
        is worse)."""
        if self.stopped:
            return 1.0 + max(0.0, 1.0 - self.when / stop_time)
        return required - self.min_margin


#: How the objectives of the scenarios combine into the worst case.
WORST = {"tracking": max, "effort": max, "min_margin": min, "variation": max}


def _stop_reason(result: SimulationResult) -> tuple[str, float]:
    """Why and when a run stopped early."""
    if result.violation is not None:
        detail = result.violation.describe()
    else:
        detail = f"{result.status}: {result.message.splitlines()[0] if result.message else ''}"
    when = (result.violation_time if result.violation_time is not None
            else float(result.data["time"][-1]) if len(result.data) else 0.0)
    return " ".join(detail.split()), float(when)


#: One scenario's run of a setting: its controller parameters -> the result and its
#: objectives (from every step's result, or from the controller's running monitors).
ScenarioRun = Callable[[Mapping[str, Value]], tuple[SimulationResult, dict[str, float]]]


def evaluate(runs: Sequence[tuple[str, ScenarioRun]], setting: Mapping[str, Value],
             min_margin: float) -> Evaluation:
    """``setting`` run in every scenario (``runs``: (name, run) pairs, stopping at the first
    that stops early): the worst case of each objective over the scenarios run, and the
    feasibility."""
    clock = time.perf_counter()
    worst: dict[str, float] = {}
    reason, when, stopped = "", math.nan, False
    for name, run in runs:
        try:
            result, values = run(setting)
        except Exception as error:  # a failing run is that trial's reason, never a stop
            reason, when, stopped = (f"{name}: error: {type(error).__name__}: "
                                     f"{' '.join(str(error).split())}", 0.0, True)
            break
        for objective, value in values.items():
            if not math.isnan(value):
                worst[objective] = WORST[objective](worst.get(objective, value), value)
        if not result.ok:
            detail, when = _stop_reason(result)
            reason, stopped = f"{name}: {detail}", True
            break
        if values["min_margin"] < min_margin and worst["min_margin"] == values["min_margin"]:
            when = float(result.data["time"][np.argmin(band_fraction(result.data))])
            reason = (f"{name}: min margin {values['min_margin']:.4g} < "
                      f"{min_margin:g} at t = {when:.6g} s")
    found = {name: worst.get(name, math.nan) for name in OBJECTIVES}
    return Evaluation(**found, feasible=not reason, stopped=stopped, reason=reason, when=when,
                      wall_time=time.perf_counter() - clock)


# -- the study ------------------------------------------------------------------------------

@dataclass
class TuneSpec:
    """What a study searches, over what, for what."""

    gains: list[Gain]
    scenarios: list[Scenario]
    objectives: tuple[str, ...] = DEFAULT_OBJECTIVES
    fixed: dict[str, Value] = field(default_factory=dict)
    settle: float = 5.0
    min_margin: float = 0.0
    stop_time: float = 20.0
    step_size: float = 1e-3
    loop: PlantLoop = field(default_factory=PlantLoop)
    #: Communicate every this many seconds through the container (None: every step_size
    #: through the fiac master), and the container's path (set by :func:`with_container`).
    communication_step: float | None = None
    container: str | None = None

    def on_host(self) -> bool:
        """True when the runs need more than fiac's paper loop: a plant of the user's, the
        host's known dynamics or input signals (:mod:`fiac.plant_connection`)."""
        return bool(self.loop.plant or self.loop.known_dynamics is not None
                    or any(s.input_file is not None for s in self.scenarios))

    def plant_setup(self, scenario: Scenario, setting: Mapping[str, Value] | None = None,
                    ) -> PlantSetup:
        """The checked :class:`fiac.plant_connection.PlantSetup` of ``scenario`` with the fixed
        values and ``setting`` (SettingsError naming the scenario)."""
        from fiac.plant_connection import plant_setup

        try:
            setup = plant_setup(self.loop.plant, self.loop.connect, scenario.input_file,
                                self.loop.known_dynamics,
                                {**self.fixed, **scenario.parameters, **(setting or {})})
            if setup.wiring is None:  # fiac's plant: its checks, with the host's bands
                check_parameters(setup.parameters, bands_of_63=setup.host.locate_exits)
        except SettingsError as error:
            raise SettingsError(f"scenario {scenario.name}: {error}") from None
        return setup

    @property
    def directions(self) -> list[str]:
        """Optuna's direction of each objective."""
        return [OBJECTIVES[name] for name in self.objectives]

    def default_setting(self) -> dict[str, float]:
        """The declared defaults of the tuned gains (the fixed values apply on top)."""
        return {gain.name: gain.default for gain in self.gains}

    def setting(self, values: Mapping[str, float]) -> dict[str, Value]:
        """The controller parameters of a trial: the fixed values and the tuned gains."""
        return {**self.fixed, **{gain.name: float(values[gain.name]) for gain in self.gains}}

    def fingerprint(self) -> str:
        """What a resumed study must share with the stored one, as JSON."""
        return json.dumps({"gains": [asdict(g) for g in self.gains],
                           "scenarios": [asdict(s) for s in self.scenarios],
                           "objectives": list(self.objectives), "fixed": self.fixed,
                           "settle": self.settle, "min_margin": self.min_margin,
                           "stop_time": self.stop_time, "step_size": self.step_size,
                           "loop": asdict(self.loop),
                           "communication_step": self.communication_step}, sort_keys=True)

    def check(self) -> None:
        """SettingsError for a study that cannot run (before anything runs)."""
        names = list(self.objectives)
        for name in names:
            if name not in OBJECTIVES:
                raise SettingsError(f"--objectives: unknown objective {name!r}"
                                    f"{closest(name, OBJECTIVES)} (one of "
                                    f"{', '.join(OBJECTIVES)})")
        if not 2 <= len(names) <= 3 or len(set(names)) != len(names):
            raise SettingsError(f"--objectives: choose two or three different objectives of "
                                f"{', '.join(OBJECTIVES)}, not {','.join(names) or 'none'}")
        try:
            communication_points(0.0, self.stop_time, self.step_size)
        except ValueError as error:
            raise SettingsError(str(error)) from None
        if not (math.isfinite(self.settle) and 0 <= self.settle < self.stop_time):
            raise SettingsError(f"--settle {show(self.settle)}: expected a time from 0 to less "
                                f"than the stop time {show(self.stop_time)} s (tracking counts "
                                "from t >= settle: give a smaller --settle or a longer "
                                "--stop-time)")
        if not (math.isfinite(self.min_margin) and -1 < self.min_margin < 0.5):
            raise SettingsError(f"--min-margin {show(self.min_margin)}: expected a fraction "
                                "of the band width below 0.5")
        tuned = {gain.name for gain in self.gains}
        for gain in tuned & set(self.fixed):
            raise SettingsError(f"{gain} is tuned: it cannot also be set (--set {gain}=...)")
        names_seen = [scenario.name for scenario in self.scenarios]
        for scenario in self.scenarios:
            if names_seen.count(scenario.name) > 1:
                raise SettingsError(f"two scenarios are named {scenario.name!r}")
            clash = sorted(tuned & set(scenario.parameters))
            if clash:
                raise SettingsError(f"scenario {scenario.name}: sets the tuned "
                                    f"{', '.join(clash)}")
            for values in ({gain.name: gain.low for gain in self.gains},
                           {gain.name: gain.high for gain in self.gains}):
                if self.on_host():
                    self.plant_setup(scenario, values)
                    continue
                try:
                    check_parameters({**self.fixed, **scenario.parameters, **values})
                except SettingsError as error:
                    raise SettingsError(f"scenario {scenario.name}: {error}") from None

        if self.communication_step is not None:
            self._check_communication_step()

    def _check_communication_step(self) -> None:
        """SettingsError for a coarse communication step this study cannot take."""
        from fiac.engines.container import SETTLE_PARAMETER

        where = f"--communication-step {show(self.communication_step)}"
        if self.on_host():
            raise SettingsError(f"{where} runs the container of fiac's own loop: not with a "
                                "plant of your own, input signals or known dynamics")
        try:
            communication_points(0.0, self.stop_time, self.communication_step)
        except ValueError as error:
            raise SettingsError(f"{where}: {error}") from None
        if self.communication_step < self.step_size:
            raise SettingsError(f"{where}: expected at least the step size "
                                f"{show(self.step_size)} s")
        fixed = self.fixed.get(SETTLE_PARAMETER)
        if fixed is not None and fixed != self.settle:
            raise SettingsError(f"{SETTLE_PARAMETER} = {show(fixed)} contradicts --settle "
                                f"{show(self.settle)}, which sets it: leave it out")

    def check_engine(self, engine: str) -> None:
        """SettingsError if ``engine`` cannot run this study's scenarios."""
        if (self.on_host() or self.communication_step is not None) and engine != "fiac":
            raise SettingsError(f"a plant of your own, input signals, known dynamics and "
                                f"--communication-step run on the fiac engine, not {engine}")


def with_container(spec: TuneSpec, fmus: str, fmi: int, models: str | Path | None,
                   ) -> TuneSpec:
    """``spec`` with the path of the container that its coarse communication steps (FIACLoop.fmu
    beside the FMUs, or for a native folder ``native/2.0`` two folders up, where build_fmu.py
    writes it), after checking that it exists and steps at ``spec.step_size`` inside; ``spec``
    itself when it communicates at every step."""
    from fiac.build.container import CONTAINER_NAME
    from fiac.validation import models_folder

    if spec.communication_step is None:
        return spec
    folder = models_folder(fmus, fmi, models)
    path = folder / CONTAINER_NAME
    if not path.is_file() and folder.parent.name == "native":
        path = folder.parent.parent / CONTAINER_NAME
    if not path.is_file():
        raise SettingsError(f"--communication-step steps the container {path}, which does not "
                            "exist: build it with `fiac build` (it needs `pip install "
                            "fmu-manipulation-toolbox`)")
    from fmpy import read_model_description

    inner = float(read_model_description(str(path)).defaultExperiment.stepSize)
    if inner != spec.step_size:
        raise SettingsError(f"the container {path} steps every {show(inner)} s inside, not "
                            f"every {show(spec.step_size)} s (--step-size)")
    return replace(spec, container=str(path.resolve()))


def build_spec(gains: Sequence[str], ranges: Mapping[str, object] | None = None,
               log: Iterable[str] = (), cases: Iterable[int] | None = None,
               scenarios: str | Path | Sequence[Scenario] | None = None,
               parameters: Mapping[str, object] | None = None,
               objectives: Sequence[str] = DEFAULT_OBJECTIVES, settle: float = 5.0,
               min_margin: float = 0.0, stop_time: float = 20.0, step_size: float = 1e-3,
               plant: str | Path | None = None, connect: Mapping[str, str] | None = None,
               input_file: str | Path | None = None, known_dynamics: str | None = None,
               communication_step: float | None = None) -> TuneSpec:
    """A checked :class:`TuneSpec` from the arguments of :func:`fiac.api.tune`: on a plant of
    the user's the default scenario is the plant as it is (disturbance cases are fiac's
    plant's), and ``input_file`` applies to every scenario that names none of its own."""
    if cases is not None and scenarios is not None:
        raise SettingsError("give the disturbance cases or a scenario file, not both")
    if plant is not None and cases is not None:
        raise SettingsError(f"--cases are disturbances of fiac's plant: they do not apply to "
                            f"{Path(plant).name} (name its parameter sets in --scenarios)")
    if scenarios is None:
        chosen = ([Scenario(Path(plant).stem, {})] if plant is not None
                  else case_scenarios(DEFAULT_CASES if cases is None else cases))
    elif isinstance(scenarios, (str, Path)):
        chosen = load_scenarios(scenarios, own_plant=plant is not None)
    else:
        chosen = list(scenarios)
    if input_file is not None:
        chosen = [scenario if scenario.input_file is not None else
                  replace(scenario, input_file=str(Path(input_file).resolve()))
                  for scenario in chosen]
    fixed = {name: value if plant is not None else check_value(name, value)
             for name, value in (parameters or {}).items()}
    loop = PlantLoop(None if plant is None else str(Path(plant).resolve()),
                     dict(connect or {}), known_dynamics)
    spec = TuneSpec(make_gains(gains, ranges, log), chosen, tuple(objectives), fixed,  # type: ignore[arg-type]
                    float(settle), float(min_margin), float(stop_time), float(step_size),
                    loop, None if communication_step is None else float(communication_step))
    spec.check()
    return spec


#: This process's plant setups of the scenarios, by study and scenario: a setup holds the
#: host's signals as functions, made where they run (not sent to a Dask worker).
_SETUPS: dict[tuple[str, str], PlantSetup] = {}


def _gains_for(setup: PlantSetup, spec: TuneSpec, setting: Mapping[str, Value],
               ) -> dict[str, Value]:
    """The tuned gains of ``setting`` named as ``setup``'s parameters are (``controller.k1``
    on a plant of the user's)."""
    from fiac.engines.cosim import QUALIFIERS

    prefix = QUALIFIERS[CONTROLLER] if setup.wiring is not None else ""
    return {prefix + gain.name: setting[gain.name] for gain in spec.gains}


@contextmanager
def scenario_runs(fmus: FmuFiles | None, engine: str, spec: TuneSpec,
                  ) -> Iterator[list[tuple[str, ScenarioRun]]]:
    """(name, run) of every scenario of ``spec`` on this process's cached co-simulation
    (:func:`fiac.study.sweep.execution.simulator`; with ``spec.loop``'s plant and wiring when
    it has one, and the host's signals of each scenario)."""
    from fiac.study.sweep.execution import simulator

    if spec.container is not None and spec.communication_step is not None:
        from fiac.engines.container import cached_loop

        with cached_loop(spec.container, spec.communication_step) as loop:
            yield [(scenario.name, _monitored_run(loop, spec, scenario))
                   for scenario in spec.scenarios]
        return
    if not spec.on_host():
        with simulator(fmus, engine) as simulate:
            yield [(scenario.name, _paper_run(simulate, spec, scenario))
                   for scenario in spec.scenarios]
        return
    fingerprint = spec.fingerprint()
    setups = []
    for scenario in spec.scenarios:
        key = (fingerprint, scenario.name)
        if key not in _SETUPS:
            _SETUPS[key] = spec.plant_setup(scenario)
        setups.append(_SETUPS[key])
    with simulator(fmus, engine, setups[0].plant_fmu, setups[0].wiring) as simulate:
        yield [(scenario.name, _host_run(simulate, spec, setup))
               for scenario, setup in zip(spec.scenarios, setups, strict=True)]


def _measured(result: SimulationResult, spec: TuneSpec,
              ) -> tuple[SimulationResult, dict[str, float]]:
    """``result`` with its objectives from every recorded step."""
    return result, objectives(result.data, spec.settle)


def _paper_run(simulate: Simulator, spec: TuneSpec, scenario: Scenario) -> ScenarioRun:
    """The run of ``scenario`` on fiac's paper loop."""
    return lambda setting: _measured(simulate({**scenario.parameters, **setting},
                                              stop_time=spec.stop_time,
                                              step_size=spec.step_size), spec)


def _host_run(simulate: Simulator, spec: TuneSpec, setup: PlantSetup) -> ScenarioRun:
    """The run of a scenario's plant setup, the tuned gains added to its parameters."""
    return lambda setting: _measured(simulate(
        {**setup.parameters, **_gains_for(setup, spec, setting)}, stop_time=spec.stop_time,
        step_size=spec.step_size, host=setup.host), spec)


def _monitored_run(loop: MonitoredLoop, spec: TuneSpec, scenario: Scenario) -> ScenarioRun:
    """The run of ``scenario`` through the container, objectives from the monitors."""
    from fiac.engines.container import monitor_objectives

    def run(setting: Mapping[str, Value]) -> tuple[SimulationResult, dict[str, float]]:
        result = loop.run({**scenario.parameters, **setting}, spec.stop_time, spec.settle)
        return result, monitor_objectives(result.data)

    return run


def run_trials(fmus: FmuFiles | None, engine: str, spec: TuneSpec,
               settings: Sequence[tuple[int, Mapping[str, Value]]],
               ) -> list[tuple[int, Evaluation]]:
    """The Dask task (also run in this process without Dask): ``settings`` ((trial number,
    controller parameters) pairs) evaluated one after the other on this process's cached
    co-simulation (:func:`fiac.study.sweep.execution.simulator`)."""
    with scenario_runs(fmus, engine, spec) as runs:
        return [(number, evaluate(runs, setting, spec.min_margin))
                for number, setting in settings]


class Evaluator:
    """Where evaluations run: on a Dask client's cluster (the FMUs scattered once) or, without
    one, in this process; both keep one co-simulation per process across evaluations."""

    def __init__(self, fmus: FmuFiles | None, engine: str, spec: TuneSpec,
                 client: Client | None = None) -> None:
        self.fmus, self.engine, self.spec, self.client = fmus, engine, spec, client
        self._shared = (client.scatter(fmus, broadcast=True, hash=False)
                        if client is not None and fmus is not None else fmus)

    def map(self, settings: Iterable[tuple[int, Mapping[str, Value]]],
            finished: Callable[[int, Evaluation], None]) -> None:
        """Evaluate ``settings``, handing each (number, evaluation) to ``finished`` as it
        ends. Every setting is taken from ``settings`` before the first is handed on (so an
        optimiser that asks them lazily asks a whole generation before it is told anything);
        on Dask each is submitted as soon as it is taken, so the workers start on the first
        while the optimiser asks for the others."""
        if self.client is None:
            for number, setting in list(settings):
                for done in run_trials(self.fmus, self.engine, self.spec, [(number, setting)]):
                    finished(*done)
            return
        from distributed import as_completed

        futures = [self.client.submit(run_trials, self._shared, self.engine, self.spec,
                                      [item], pure=False) for item in settings]
        try:
            for future in as_completed(futures):
                for done in future.result():
                    finished(*done)
        finally:
            self.client.cancel(futures)


def study_files(what: str, modules: list[str], engine: str, fmus: str, fmi: int,
                models: str | Path | None, scheduler: str | None, workers: int | None,
                ) -> FmuFiles | None:
    """The FMUs a study of ``what`` runs (None for the in-process engine), after checking the
    engine, the cluster options and the extras it needs (``modules`` of the tune extra)."""
    from fiac.study.sweep.execution import FmuFiles
    from fiac.validation import check_files, models_folder, require_extra

    if engine not in ("fiac", "inprocess"):
        raise SettingsError(f"{what} runs the engines fiac, inprocess, not {engine!r}")
    if scheduler and workers is not None:
        raise SettingsError("--workers sizes the local cluster: leave it out with --scheduler")
    if workers is not None and workers < 0:
        raise SettingsError(f"--workers {workers}: expected 0 (serial) or more")
    require_extra("tune", what, modules)
    if workers != 0:
        require_extra("sweep", f"{what} on Dask", ["distributed"])
    if engine != "fiac":
        return None
    folder = models_folder(fmus, fmi, models)
    check_files(engine, folder, fmi)
    return FmuFiles.read(folder)


@contextmanager
def evaluator(files: FmuFiles | None, engine: str, spec: TuneSpec, scheduler: str | None,
              workers: int | None) -> Iterator[Evaluator]:
    """An :class:`Evaluator` in this process (``workers=0``) or on the Dask cluster at
    ``scheduler`` or on a new local one of ``workers`` processes (closed afterwards)."""
    from fiac.study.sweep.execution import dask_client

    if workers == 0:
        yield Evaluator(files, engine, spec)
        return
    with dask_client(scheduler, workers) as client:
        yield Evaluator(files, engine, spec, client)


def study_storage(path: Path) -> optuna.storages.BaseStorage:
    """Optuna's journal storage in the file ``path``."""
    import optuna

    return optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(
        str(path.resolve())))


def _study(directory: Path, spec: TuneSpec, seed: int, population: int,
           ) -> optuna.Study:
    """The study in ``directory`` (created, or loaded when its settings are the same)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    directory.mkdir(parents=True, exist_ok=True)
    sampler = optuna.samplers.NSGAIISampler(population_size=population, seed=seed)
    study = optuna.create_study(storage=study_storage(directory / STUDY_FILE),
                                study_name=STUDY_NAME, sampler=sampler,
                                directions=spec.directions, load_if_exists=True)
    stored = study.user_attrs.get("settings")
    wanted = {"spec": spec.fingerprint(), "seed": seed, "population": population}
    if stored is None:
        study.set_user_attr("settings", wanted)
        study.enqueue_trial(spec.default_setting())
    elif stored != wanted:
        differ = [key for key in wanted if stored.get(key) != wanted[key]]
        raise SettingsError(f"{directory} holds a study with other settings ({', '.join(differ)} "
                            "differ): give the same settings to continue it, or another "
                            "--output-dir")
    return study


@dataclass
class TrialRow:
    """One trial as pareto.csv has it."""

    number: int
    values: dict[str, float]
    evaluation: Evaluation
    pareto: bool = False

    def csv_row(self, spec: TuneSpec) -> dict[str, object]:
        """The columns of pareto.csv."""
        e = self.evaluation
        return {"trial": self.number, **self.values, "tracking": e.tracking,
                "effort": e.effort, "min_margin": e.min_margin, "variation": e.variation,
                "feasible": e.feasible, "pareto": self.pareto,
                "default": self.values == spec.default_setting(), "reason": e.reason,
                "when": e.when, "wall_time": e.wall_time}


def pareto_flags(points: np.ndarray, feasible: np.ndarray) -> np.ndarray:
    """True for the feasible points no other feasible point dominates (``points``: one row a
    trial, every column minimised)."""
    flags = np.zeros(len(points), dtype=bool)
    candidates = np.flatnonzero(feasible)
    for i in candidates:
        others = points[candidates]
        dominated = np.any(np.all(others <= points[i], axis=1)
                           & np.any(others < points[i], axis=1))
        flags[i] = not dominated
    return flags


def knee(points: np.ndarray) -> int:
    """The knee of a front (rows of minimised objectives): the point nearest to the ideal
    point once each objective is scaled to [0, 1] over the front."""
    low, high = points.min(axis=0), points.max(axis=0)
    scale = np.where(high > low, high - low, 1.0)
    return int(np.argmin(np.linalg.norm((points - low) / scale, axis=1)))


def minimised(spec: TuneSpec, rows: Sequence[TrialRow]) -> np.ndarray:
    """The objectives of ``rows`` as minimised columns (a maximised one negated)."""
    sign = np.array([1.0 if OBJECTIVES[name] == "minimize" else -1.0
                     for name in spec.objectives])
    return np.array([[row.evaluation.value(name) for name in spec.objectives]
                     for row in rows], dtype=float).reshape(len(rows), -1) * sign


class NoFeasibleTrial(FiacError):
    """No trial of a study was feasible; the message names the best infeasible ones."""


@dataclass
class TuneResult:
    """A finished study: its spec, every trial, the chosen one and the files written."""

    spec: TuneSpec
    rows: list[TrialRow] = field(repr=False)
    chosen: TrialRow | None
    files: dict[str, Path]
    elapsed: float

    @property
    def setting(self) -> dict[str, Value]:
        """The chosen setting's controller parameters (what ``--parameters tuned.json``
        applies)."""
        if self.chosen is None:
            raise NoFeasibleTrial("no feasible trial")
        return self.spec.setting(self.chosen.values)

    @property
    def default(self) -> TrialRow:
        """The trial of the default setting."""
        return next(row for row in self.rows if row.values == self.spec.default_setting())


def _rows(study: optuna.Study, spec: TuneSpec) -> list[TrialRow]:
    """The finished trials in number order, with the pareto flags."""
    from optuna.trial import TrialState

    rows = [TrialRow(trial.number, {gain.name: float(trial.params[gain.name])
                                    for gain in spec.gains},
                     Evaluation(**trial.user_attrs["evaluation"]))
            for trial in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    rows.sort(key=lambda row: row.number)
    if rows:
        feasible = np.array([row.evaluation.feasible for row in rows])
        for row, flag in zip(rows, pareto_flags(minimised(spec, rows), feasible), strict=True):
            row.pareto = bool(flag)
    return rows


def _tell(study: optuna.Study, spec: TuneSpec, number: int, evaluation: Evaluation) -> None:
    """Store ``evaluation`` as trial ``number``'s values, constraint and record."""
    from optuna.trial import Trial

    trial = Trial(study, study._storage.get_trial_id_from_study_id_trial_number(
        study._study_id, number))
    trial.set_user_attr("evaluation", asdict(evaluation))
    trial.set_constraint("band", evaluation.constraint(spec.stop_time, spec.min_margin))
    values = [evaluation.value(name) for name in spec.objectives]
    study.tell(trial, [value if math.isfinite(value) else
                       (math.inf if OBJECTIVES[name] == "minimize" else -math.inf)
                       for name, value in zip(spec.objectives, values, strict=True)])


def optimise(study: optuna.Study, spec: TuneSpec, evaluator: Evaluator, trials: int,
             population: int, progress: Callable[[int, int, int], object] | None = None,
             ) -> None:
    """Run ``study`` up to ``trials`` finished trials, a generation at a time: the trials an
    interrupted run left running are evaluated first (their parameters are stored)."""
    from optuna.trial import TrialState

    def finished_count() -> tuple[int, int]:
        done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        return len(done), sum(bool(t.user_attrs["evaluation"]["feasible"]) for t in done)

    def tell(number: int, evaluation: Evaluation) -> None:
        _tell(study, spec, number, evaluation)
        if progress is not None:
            progress(*finished_count(), trials)

    left = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    if left:
        evaluator.map([(t.number, spec.setting(t.params)) for t in left], tell)
    while True:
        done, _ = finished_count()
        if done >= trials:
            return
        evaluator.map(_asked(study, spec, min(population, trials - done)), tell)


def _asked(study: optuna.Study, spec: TuneSpec, count: int,
           ) -> Iterator[tuple[int, dict[str, Value]]]:
    """``count`` new trials of ``study``, asked one at a time: (number, setting)."""
    for _ in range(count):
        trial = study.ask()
        yield trial.number, spec.setting({gain.name: gain.suggest(trial)
                                          for gain in spec.gains})


# -- outputs --------------------------------------------------------------------------------

def write_csv(spec: TuneSpec, rows: Sequence[TrialRow], path: Path) -> Path:
    """pareto.csv: one row a trial (floats written exactly, as Python's repr)."""
    table = [row.csv_row(spec) for row in rows]
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(table[0]) if table else ["trial"])
        writer.writeheader()
        writer.writerows(table)
    return path


def write_tuned(spec: TuneSpec, chosen: TrialRow, how: str, directory: Path,
                ) -> tuple[Path, Path]:
    """tuned.json and tuned.ssv (an SSP parameter set of the controller) of ``chosen``."""
    from fiac.ssp import parameter_set_xml

    setting = spec.setting(chosen.values)
    controller = {name.removeprefix("controller."): value for name, value in setting.items()
                  if (declared := BY_NAME.get(name.removeprefix("controller.")))
                  and declared.fmu == CONTROLLER and not name.startswith("plant.")}
    e = chosen.evaluation
    document = {"trial": chosen.number, "chosen": how, "parameters": controller,
                "objectives": {name: e.value(name) for name in OBJECTIVES},
                "feasible": e.feasible, "scenarios": {s.name: s.parameters
                                                      for s in spec.scenarios},
                "fixed": spec.fixed, "settle": spec.settle, "stop_time": spec.stop_time,
                "step_size": spec.step_size, "communication_step": spec.communication_step,
                "loop": asdict(spec.loop),
                "input_files": {s.name: s.input_file for s in spec.scenarios
                                if s.input_file is not None}}
    json_path, ssv_path = directory / "tuned.json", directory / "tuned.ssv"
    json_path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    ssv_path.write_bytes(parameter_set_xml("tuned", controller))
    return json_path, ssv_path


def choose(spec: TuneSpec, rows: Sequence[TrialRow], pick: int | None,
           ) -> tuple[TrialRow | None, str]:
    """The trial to write: ``pick`` if given, else the knee of the feasible front."""
    if pick is not None:
        for row in rows:
            if row.number == pick:
                return row, "pick"
        raise SettingsError(f"--pick {pick}: no finished trial has that number (0 to "
                            f"{max(row.number for row in rows)})")
    front = [row for row in rows if row.pareto]
    if not front:
        return None, ""
    return front[knee(minimised(spec, front))], "knee"


def infeasible_report(rows: Sequence[TrialRow], spec: TuneSpec, count: int = 3) -> str:
    """The best ``count`` infeasible trials (least violated constraint first) and why."""
    ranked = sorted(rows, key=lambda row: (row.evaluation.constraint(spec.stop_time,
                                                                     spec.min_margin),
                                           row.number))
    return "; ".join(f"trial {row.number}: {row.evaluation.reason or 'infeasible'}"
                     for row in ranked[:count])


class TuneFigures(Protocol):
    """What draws a study's figures: :mod:`fiac.study.tune_plots`, which the caller passes in
    (the figures read this module's types, so this module does not import them)."""

    def pareto_figure(self, spec: TuneSpec, rows: Sequence[TrialRow],
                      chosen: TrialRow | None, path: Path) -> Path:
        """pareto.png: the front of ``rows``, ``chosen`` marked."""

    def compare_figure(self, spec: TuneSpec, chosen: TrialRow, fmus: FmuFiles | None,
                       engine: str, path: Path) -> Path:
        """compare.png: the default and the ``chosen`` setting's time responses."""


def tune(spec: TuneSpec, directory: str | Path, trials: int, *, seed: int = 0,
         population: int | None = None, pick: int | None = None, fmus: str = "python",
         fmi: int = 2, engine: str = "fiac", models: str | Path | None = None,
         scheduler: str | None = None, workers: int | None = None,
         progress: Callable[[int, int, int], object] | None = None,
         figures: TuneFigures | None = None) -> TuneResult:
    """Run (or continue) the study of ``spec`` in ``directory`` to ``trials`` trials and write
    its outputs, with ``figures`` drawing pareto.png and compare.png (none without); see
    :func:`fiac.api.tune`."""
    spec.check()
    spec.check_engine(engine)
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise SettingsError(f"--trials {trials}: expected at least 1 trial")
    if seed < 0:
        raise SettingsError(f"--seed {seed}: expected 0 or more")
    population = population if population is not None else min(trials, 16)
    if population < 2:
        raise SettingsError(f"--population {population}: NSGA-II needs at least 2")
    if pick is not None and not 0 <= pick < trials:
        raise SettingsError(f"--pick {pick}: expected a trial number from 0 to {trials - 1}")
    files = study_files("fiac tune", ["optuna"], engine, fmus, fmi, models,
                        scheduler, workers)
    spec = with_container(spec, fmus, fmi, models)
    directory = Path(directory)
    study = _study(directory, spec, seed, population)
    clock = time.perf_counter()
    try:
        with evaluator(files, engine, spec, scheduler, workers) as running:
            optimise(study, spec, running, trials, population, progress)
        elapsed = time.perf_counter() - clock
        return _outputs(study, spec, directory, pick, files, engine, figures, elapsed)
    finally:
        close_cached()


def close_cached() -> None:
    """Free this process's cached co-simulation and container loop."""
    from fiac.engines.container import close_cached_loops
    from fiac.study.sweep.execution import close_cached_simulations

    close_cached_simulations()
    close_cached_loops()


def _outputs(study: optuna.Study, spec: TuneSpec, directory: Path, pick: int | None,
             files: FmuFiles | None, engine: str, figures: TuneFigures | None,
             elapsed: float) -> TuneResult:
    """Write the files of a finished study; NoFeasibleTrial (after pareto.csv and pareto.png)
    when no trial is feasible."""
    rows = _rows(study, spec)
    outputs = {"pareto.csv": write_csv(spec, rows, directory / "pareto.csv")}
    chosen, how = choose(spec, rows, pick)
    if figures is not None:
        outputs["pareto.png"] = figures.pareto_figure(spec, rows, chosen,
                                                      directory / "pareto.png")
    if chosen is None:
        raise NoFeasibleTrial(f"no feasible trial among {len(rows)}; the best infeasible: "
                              f"{infeasible_report(rows, spec)} (all trials in "
                              f"{outputs['pareto.csv']})")
    outputs["tuned.json"], outputs["tuned.ssv"] = write_tuned(spec, chosen, how, directory)
    if figures is not None:
        # every step for the figure: through the container when the study ran it
        every_step = replace(spec, communication_step=spec.step_size if spec.container
                             else None)
        outputs["compare.png"] = figures.compare_figure(every_step, chosen, files, engine,
                                                        directory / "compare.png")
    return TuneResult(spec, rows, chosen, outputs, elapsed)
