"""The co-simulation hot path against the FMI transport floor, measured in one run.

Usage: ``.venv/bin/python benchmarks/bench_cosim.py [--repeats 5] [--models models]``
(build the FMUs first with ``python build_fmu.py``). Measures, alternating the candidates and
taking the median of the repeats:

a. the transport floor: the fiac master's loop over two trivial pythonfmu FMUs with the same
   inputs and outputs that do no work (built here);
b. the FIAC closed loop through the two real FMUs with the fiac master, 20 s at 1e-3;
c. the same closed loop in-process (``fiac.simulate.simulate_sampled``), no FMI;
d. one controller step and one plant step alone, in microseconds;
e. fmpy's own ``simulate_fmu`` on the plant FMU alone, 20 s at 1e-3, open loop: driven by the
   u of the closed loop of case 1 as an input table (the plant is unstable without feedback);

and prints the table with the ratios b/a and b/c and the real-time factor of b.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu
from pythonfmu.builder import FmuBuilder

from fiac.core.controller import FIACController
from fiac.core.parameters import CONTROLLER, PLANT, signals
from fiac.core.plant import FIACPlant
from fiac.cosim import CoSimulation
from fiac.simulate import simulate_sampled

ROOT = Path(__file__).resolve().parents[1]
STOP_TIME, STEP = 20.0, 1e-3
STEPS = round(STOP_TIME / STEP)

_TRIVIAL = '''"""A do-nothing FMU with the interface of the {role}: the transport floor."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for causality, names in ((Fmi2Causality.input, {inputs!r}),
                                 (Fmi2Causality.output, {outputs!r})):
            for variable in names:
                setattr(self, variable, 0.0)
                self.register_variable(Real(variable, causality=causality,
                                            variability=Fmi2Variability.continuous))

    def do_step(self, current_time, step_size):
        return True
'''


def build_trivial_fmus(folder: Path) -> dict[str, Path]:
    """Two pythonfmu FMUs with the real ones' inputs and outputs and no work in do_step."""
    paths = {}
    for role, name in ((PLANT, "TrivialPlant"), (CONTROLLER, "TrivialController")):
        script = folder / f"{name}.py"
        script.write_text(_TRIVIAL.format(
            role=role, name=name, inputs=[s.name for s in signals(role, "input")],
            outputs=[s.name for s in signals(role, "output")]), encoding="utf-8")
        paths[role] = FmuBuilder.build_FMU(script, dest=folder)
    return paths


def step_microseconds(repeats: int) -> tuple[float, float]:
    """Median time of one controller step and one plant step alone, in µs.

    Each component is stepped along the trajectory of the closed loop of case 1 (the
    controller given the recorded x, the plant the recorded u), as in the loop.
    """
    data = simulate_sampled(stop_time=STOP_TIME, step_size=STEP).data
    x1, x2, u = data["x1"].tolist(), data["x2"].tolist(), data["u"].tolist()

    def controller_run() -> None:
        controller = FIACController()
        controller.initialize(0.0, x1[0], x2[0])
        for k in range(STEPS):
            controller.step(k * STEP, STEP, x1[k + 1], x2[k + 1])

    def plant_run() -> None:
        plant = FIACPlant()
        plant.initialize(0.0)
        for k in range(STEPS):
            plant.step(k * STEP, STEP, u[k])

    controller_times = [timed(controller_run) / STEPS for _ in range(repeats)]
    plant_times = [timed(plant_run) / STEPS for _ in range(repeats)]
    return statistics.median(controller_times) * 1e6, statistics.median(plant_times) * 1e6


def check_length(result: np.ndarray) -> None:
    """fmpy ends a run quietly when an FMU discards a step: make sure it ran to the end."""
    if len(result) != STEPS + 1:
        raise RuntimeError(f"the run stopped at t = {result['time'][-1]} s")


def timed(function: Callable[[], object]) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--models", type=Path, default=ROOT / "models")
    args = parser.parse_args(argv)
    plant_fmu, controller_fmu = args.models / "FIACPlant.fmu", args.models / "FIACController.fmu"
    closed_loop = simulate_sampled(stop_time=STOP_TIME, step_size=STEP).data
    u_table = np.array(list(zip(closed_loop["time"], closed_loop["u"], strict=True)),
                       dtype=[("time", np.float64), ("u", np.float64)])
    with tempfile.TemporaryDirectory() as scratch:
        trivial = build_trivial_fmus(Path(scratch))
        with CoSimulation(trivial[PLANT], trivial[CONTROLLER]) as floor, \
                CoSimulation(plant_fmu, controller_fmu) as fiac_loop:
            candidates = {
                "a": lambda: floor.run({}, STOP_TIME, STEP),
                "b": lambda: fiac_loop.run({}, STOP_TIME, STEP),
                "c": lambda: simulate_sampled(stop_time=STOP_TIME, step_size=STEP),
                "e": lambda: check_length(simulate_fmu(str(plant_fmu), stop_time=STOP_TIME,
                                                       output_interval=STEP, input=u_table)),
            }
            for run in candidates.values():  # warm-up: extraction, imports, caches
                run()
            times: dict[str, list[float]] = {key: [] for key in candidates}
            for _ in range(args.repeats):
                for key, run in candidates.items():
                    times[key].append(timed(run))
    controller_us, plant_us = step_microseconds(args.repeats)
    median = {key: statistics.median(values) for key, values in times.items()}
    floor_step_us = median["a"] / STEPS * 1e6
    rows = [
        ("a", "transport floor: fiac master, two do-nothing pythonfmu FMUs, 20 s at 1 ms",
         f"{median['a']:.3f} s", f"{floor_step_us:.1f} µs/step"),
        ("b", "FIAC closed loop: fiac master, the two FMUs, 20 s at 1 ms",
         f"{median['b']:.3f} s", f"{median['b'] / STEPS * 1e6:.1f} µs/step"),
        ("c", "FIAC closed loop in-process (simulate_sampled), no FMI",
         f"{median['c']:.3f} s", f"{median['c'] / STEPS * 1e6:.1f} µs/step"),
        ("d", "one controller step / one plant step, alone", f"{controller_us:.1f} µs",
         f"{plant_us:.1f} µs"),
        ("e", "fmpy simulate_fmu, plant FMU alone (open loop), 20 s at 1 ms",
         f"{median['e']:.3f} s", f"{median['e'] / STEPS * 1e6:.1f} µs/step"),
    ]
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}, "
          f"Python {platform.python_version()}; median of {args.repeats} repeats")
    print()
    print("| | what | time | per step |")
    print("|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print()
    print("| ratio | value | goal |")
    print("|---|---|---|")
    print(f"| b/a (FIAC loop / transport floor) | {median['b'] / median['a']:.2f} | <= 1.5 |")
    print(f"| b/c (FMI loop / in-process loop) | {median['b'] / median['c']:.2f} | |")
    print(f"| controller step / floor per step | {controller_us / floor_step_us:.2f} | <= 0.5 |")
    print(f"| real-time factor of b | {STOP_TIME / median['b']:.1f} | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
