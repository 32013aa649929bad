"""Where the time of ``fiac tune`` goes, on the native FMI 2.0 FMUs, in one run.

Usage: ``.venv/bin/python benchmarks/bench_tune.py [--trials 64] [--stop-time 20] [--repeats 3]
[--models models]`` (build the FMUs first with ``python build_fmu.py``). One trial is the three
disturbance cases at 1 ms for ``--stop-time`` seconds each; every figure below is in
microseconds per 1 ms step of that simulated work, so the rows add up and compare with the C
host directly:

a. the suite's C host (tests/c_host/fmi2_host.c) stepping the native pair: the floor;
b. the fiac master (:class:`fiac.engines.cosim.CoSimulation`), instances reused through fmi2Reset,
   as every tuning evaluation runs;
c. the same with a new CoSimulation per run (extract, instantiate, free): what reuse saves;
d. the objectives (:func:`fiac.study.tune.objectives`) of one run;
e. Optuna: ask, suggest, tell and the journal storage, per trial;
f. a whole serial study in this process (``fiac.study.tune.tune``, ``workers=0``, no figures);
g. the command ``fiac tune --workers 0`` as a new process: start, imports, Optuna, the study
   and its outputs (figures included);
h. the same study on a local Dask cluster of 1 and of 2 workers (h1, h2), each cluster
   started (row s) and its workers warmed (rows wh2, wl2: one trial on each worker, so it has
   imported fiac and made the instances it keeps) before the clock: h1 / h2 is the speed-up
   of the second worker in the study's steady state;
i. the coarse route (:mod:`fiac.engines.container`): the container FIACLoop.fmu of the native pair
   stepped through fmpy every ``--communication-step`` (1 ms inside), instance reused
   (fmi2Reset), the objectives from the controller's running monitors;
j, k, l1, l2: f, g, h1, h2 on that route (``--communication-step``);
m. the command on that route with ``--workers 1``: a local cluster of one worker that the
   command starts (the issue's serial tuning), process start included;
s. starting a local Dask cluster of 2 workers and connecting to it (once per study).

Below the table: the command's fixed cost (k - j, in seconds: start, imports, the figures),
and from it the number of trials from which the serial command is within 3x the C host.

b, c, d, e, i are medians of ``--repeats``; the others single runs (minutes at the defaults).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parent
ROOT = BENCHMARKS.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(BENCHMARKS))

from bench_cosim import c_programs  # noqa: E402

from fiac.build.container import CONTAINER_NAME  # noqa: E402
from fiac.engines.container import MonitoredLoop  # noqa: E402
from fiac.engines.cosim import CoSimulation  # noqa: E402
from fiac.study.sweep.execution import FmuFiles, dask_client  # noqa: E402
from fiac.study.tune import (  # noqa: E402
    build_spec,
    close_cached,
    objectives,
    run_trials,
    study_storage,
    tune,
    with_container,
)

STEP = 1e-3
CASES = (1, 2, 3)


def c_host_microseconds(folder: Path, models: Path, stop_time: float, repeats: int) -> float:
    """a: the C host's closed loop over the native FMUs, µs per step (median)."""
    import re

    from fmpy import extract

    host, _ = c_programs(folder)
    plant, controller = (extract(str(models / name), str(folder / name))
                         for name in ("FIACPlant.fmu", "FIACController.fmu"))
    times = []
    for _ in range(repeats):
        run = subprocess.run([str(host), plant, controller, str(stop_time), str(STEP)],
                             capture_output=True, text=True, env={}, check=True)
        times.append(float(re.search(r" in (\S+) s", run.stderr).group(1)))
    return statistics.median(times) / round(stop_time / STEP) * 1e6


def median_time(function: object, repeats: int) -> float:
    """The median wall time of ``function()`` in seconds."""
    times = []
    for _ in range(repeats):
        clock = time.perf_counter()
        function()  # type: ignore[operator]
        times.append(time.perf_counter() - clock)
    return statistics.median(times)


def optuna_seconds(spec: object, trials: int, folder: Path) -> float:
    """e: seconds per trial of ask, suggest and tell with the study's storage (Optuna's
    journal file), nothing evaluated."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(storage=study_storage(folder / "bench.journal"),
                                directions=["minimize", "minimize"],
                                sampler=optuna.samplers.NSGAIISampler(population_size=16,
                                                                      seed=0))
    clock = time.perf_counter()
    for _ in range(trials):
        trial = study.ask()
        values = {gain.name: gain.suggest(trial) for gain in spec.gains}  # type: ignore[attr-defined]
        trial.set_user_attr("evaluation", {"values": values})
        trial.set_constraint("band", -1.0)
        study.tell(trial, [1.0, 1.0])
    return (time.perf_counter() - clock) / trials


def warm_worker(files: object, spec: object) -> None:
    """On a worker: one trial of the default setting, so the worker has imported fiac and
    made the instances it keeps (run by ``client.run`` on every worker)."""
    run_trials(files, "fiac", spec, [(0, spec.setting(spec.default_setting()))])  # type: ignore[attr-defined]


def study_on_cluster(spec: object, directory: Path, trials: int, models: Path,
                     workers: int) -> tuple[float, float]:
    """Seconds of ``spec``'s study on a local cluster of ``workers`` started beforehand, and
    of warming its workers (:func:`warm_worker`) before the clock."""
    files = FmuFiles.read(models)
    warmed = with_container(spec, "native", 2, models)  # type: ignore[arg-type]
    with dask_client(None, workers) as client:
        client.wait_for_workers(workers)
        clock = time.perf_counter()
        client.run(warm_worker, files, warmed)
        warm = time.perf_counter() - clock
        clock = time.perf_counter()
        tune(spec, directory, trials, models=models, scheduler=client.scheduler.address)
        return time.perf_counter() - clock, warm


def measure(models: Path, trials: int, stop_time: float, repeats: int,
            communication_step: float) -> dict[str, float]:
    """Every row, in µs per simulated 1 ms step (the speed-ups: ratios)."""
    spec = build_spec(["k1", "k2", "filter_tau"], log=["k2", "filter_tau"], cases=CASES,
                      stop_time=stop_time, settle=min(5.0, stop_time / 2))
    coarse = build_spec(["k1", "k2", "filter_tau"], log=["k2", "filter_tau"], cases=CASES,
                        stop_time=stop_time, settle=min(5.0, stop_time / 2),
                        communication_step=communication_step)
    steps_per_run = round(stop_time / STEP)
    steps_per_trial = steps_per_run * len(CASES)
    plant, controller = models / "FIACPlant.fmu", models / "FIACController.fmu"
    r: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        r["a"] = c_host_microseconds(folder, models, stop_time, repeats)
        with CoSimulation(plant, controller) as simulation:
            simulation.run({"disturbance_case": 1}, 0.01, STEP)  # warm-up
            r["b"] = median_time(lambda: simulation.run({"disturbance_case": 3}, stop_time,
                                                        STEP), repeats) / steps_per_run * 1e6
            data = simulation.run({"disturbance_case": 3}, stop_time, STEP).data

        def fresh() -> None:
            with CoSimulation(plant, controller) as simulation:
                simulation.run({"disturbance_case": 3}, stop_time, STEP)

        r["c"] = median_time(fresh, repeats) / steps_per_run * 1e6
        r["d"] = median_time(lambda: objectives(data, spec.settle), repeats) / steps_per_run * 1e6
        r["e"] = optuna_seconds(spec, 32, folder) / steps_per_trial * 1e6
        loop = MonitoredLoop(models.parent.parent / CONTAINER_NAME, communication_step)
        try:
            loop.run({"disturbance_case": 1}, communication_step, spec.settle)  # warm-up
            r["i"] = median_time(lambda: loop.run({"disturbance_case": 3}, stop_time,
                                                  spec.settle), repeats) / steps_per_run * 1e6
        finally:
            loop.close()
        total = trials * steps_per_trial
        command = [sys.executable, "-m", "fiac.cli", "tune", "-q", "--models", str(models),
                   "--gains", "k1,k2,filter_tau", "--log", "k2,filter_tau", "--cases",
                   ",".join(map(str, CASES)), "--stop-time", str(stop_time), "--settle",
                   str(spec.settle), "--trials", str(trials)]
        coarse_option = ["--communication-step", str(communication_step)]
        for study, serial, process, (one, two), option in (
                (spec, "f", "g", ("h1", "h2"), []),
                (coarse, "j", "k", ("l1", "l2"), coarse_option)):
            clock = time.perf_counter()
            tune(study, folder / serial, trials, models=models, workers=0)
            r[serial] = (time.perf_counter() - clock) / total * 1e6
            close_cached()
            clock = time.perf_counter()
            subprocess.run([*command, "--workers", "0", *option, "--output-dir",
                            str(folder / process)],
                           check=True, cwd=ROOT)
            r[process] = (time.perf_counter() - clock) / total * 1e6
            for key, workers in ((one, 1), (two, 2)):
                seconds, warm = study_on_cluster(study, folder / key, trials, models, workers)
                r[key] = seconds / total * 1e6
                r[f"w{key}"] = warm / total * 1e6
        clock = time.perf_counter()
        one_worker = [*command, "--workers", "1", *coarse_option, "--output-dir",
                      str(folder / "m")]
        subprocess.run(one_worker, check=True, cwd=ROOT)
        r["m"] = (time.perf_counter() - clock) / total * 1e6
        clock = time.perf_counter()
        with dask_client(None, 2) as client:
            client.wait_for_workers(2)
            r["s"] = (time.perf_counter() - clock) / total * 1e6
    r["h1_over_h2"] = r["h1"] / r["h2"]
    r["l1_over_l2"] = r["l1"] / r["l2"]
    r["fixed_seconds"] = (r["k"] - r["j"]) * total / 1e6
    return r


ROWS = (
    ("a", "C host loop over the native pair (the floor)"),
    ("b", "fiac master, instances reused (fmi2Reset)"),
    ("c", "fiac master, a new CoSimulation per run"),
    ("d", "objectives of one run"),
    ("e", "Optuna ask/suggest/tell with its journal file, per trial"),
    ("f", "serial study in this process (no figures)"),
    ("g", "`fiac tune --workers 0` as a new process"),
    ("h1", "study on 1 Dask worker (cluster started and warmed before)"),
    ("h2", "study on 2 Dask workers (cluster started and warmed before)"),
    ("i", "container via fmpy, communicating coarsely, instance reset"),
    ("j", "serial study in this process, coarse route (no figures)"),
    ("k", "`fiac tune --workers 0 --communication-step` as a new process"),
    ("l1", "coarse study on 1 Dask worker (cluster started and warmed before)"),
    ("l2", "coarse study on 2 Dask workers (cluster started and warmed before)"),
    ("m", "`fiac tune --workers 1 --communication-step` as a new process"),
    ("s", "starting a local cluster of 2 workers"),
    ("wh2", "warming the 2 workers of h2 (a first trial on each, once per study)"),
    ("wl2", "warming the 2 workers of l2 (a first trial on each, once per study)"),
)


def table(r: dict[str, float], trials: int, stop_time: float,
          communication_step: float) -> str:
    """The measurements as a markdown table with their ratios to the C host."""
    lines = [f"{trials} trials of cases 1-3, {stop_time:g} s each at 1 ms (coarse route: "
             f"communicating every {communication_step:g} s); "
             f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
             f"load average {os.getloadavg()[0]:.1f}",
             "", "| | what | µs per 1 ms step | / C host |", "|---|---|---|---|"]
    lines += [f"| {key} | {label} | {r[key]:.2f} | {r[key] / r['a']:.1f} |"
              for key, label in ROWS]
    lines += ["", f"speed-up of the second Dask worker h1/h2 = {r['h1_over_h2']:.2f}, "
                  f"l1/l2 = {r['l1_over_l2']:.2f} (goal >= 1.7); serial command / C host "
                  f"g/a = {r['g'] / r['a']:.1f}, k/a = {r['k'] / r['a']:.1f}, "
                  f"m/a = {r['m'] / r['a']:.1f} (goal <= 3)",
              f"fixed cost of the command (k - j): {r['fixed_seconds']:.2f} s; "
              + break_even(r, stop_time)]
    return "\n".join(lines)


def break_even(r: dict[str, float], stop_time: float) -> str:
    """From how many trials the serial coarse command (j per step, plus the fixed cost) is
    within 3x the C host (a per step)."""
    steps_per_trial = round(stop_time / STEP) * len(CASES)
    margin = (3 * r["a"] - r["j"]) * steps_per_trial / 1e6  # seconds per trial
    if margin <= 0:
        return "the coarse study alone is above 3x the C host"
    return (f"k within 3x the C host from {math.ceil(r['fixed_seconds'] / margin)} trials "
            f"of this size on")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=64)
    parser.add_argument("--stop-time", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--communication-step", type=float, default=0.1)
    parser.add_argument("--models", type=Path, default=ROOT / "models" / "native" / "2.0",
                        help="the native FMI 2.0 pair (the container two folders up)")
    args = parser.parse_args(argv)
    print(table(measure(args.models, args.trials, args.stop_time, args.repeats,
                        args.communication_step),
                args.trials, args.stop_time, args.communication_step))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
