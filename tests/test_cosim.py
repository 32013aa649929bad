"""The co-simulation master (fiac.engines.cosim): the FMUs in the loop give the in-process results.

Runs share the module-scoped ``cosim`` fixture (one CoSimulation, instances reset between
runs); the full-length runs are computed once and cached by the ``runs`` fixture.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import subprocess
import sys
import textwrap
from collections.abc import Callable, Mapping

import numpy as np
import pytest
import reference_law as ref
from fmpy.util import read_csv, write_csv

from fiac.analysis import band_margins
from fiac.core.parameters import BY_NAME, CONTROLLER, PLANT, resolve
from fiac.engines.cosim import CoSimulation, simulate
from fiac.engines.fmus import CosimError, address, split_parameters
from fiac.engines.inprocess import simulate_sampled
from fiac.engines.result import COLUMNS, SimulationResult

H = 1e-3
PAPER, CORRECTED = 1, 2
CASES = (1, 2, 3)


def sampled(parameters: Mapping[str, object], **options: float) -> SimulationResult:
    """The in-process Gauss-Seidel loop for the flat ``parameters`` of a co-simulation."""
    return simulate_sampled(*split_parameters(parameters), **options)


def max_difference(result: SimulationResult, reference: SimulationResult) -> float:
    """Largest |difference| over every field of two results of the same length."""
    assert result.data.dtype == reference.data.dtype
    assert len(result.data) == len(reference.data)
    if not len(result.data):
        return 0.0
    return max(float(np.max(np.abs(result.data[name] - reference.data[name])))
               for name in result.data.dtype.names)


def assert_same_run(result: SimulationResult, reference: SimulationResult) -> None:
    """Same status, violation time and recorded data (to 1e-12) as the in-process loop."""
    assert result.status == reference.status, (result.message, reference.message)
    assert result.violation_time == reference.violation_time
    assert max_difference(result, reference) <= 1e-12


def bit_identical(a: np.ndarray, b: np.ndarray) -> bool:
    """True if two result arrays hold exactly the same values."""
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def runs(cosim: CoSimulation) -> Callable[..., tuple[SimulationResult, SimulationResult]]:
    """``runs(case, formulation=2)``: (co-simulation, in-process) results of the full 20 s
    run at h = 1 ms, computed once per module."""
    cache: dict[tuple[int, int], tuple[SimulationResult, SimulationResult]] = {}

    def get(case: int, formulation: int = CORRECTED) -> tuple[SimulationResult, SimulationResult]:
        key = (case, formulation)
        if key not in cache:
            parameters = {"disturbance_case": case, "formulation": formulation}
            cache[key] = (cosim.run(parameters, stop_time=20.0, step_size=H),
                          sampled(parameters, stop_time=20.0, step_size=H))
        return cache[key]

    return get


# --------------------------------------------------------------------------------------------
# Same results as the in-process loop.


@pytest.mark.parametrize("case", CASES)
def test_cosimulation_equals_the_sampled_loop(runs, case) -> None:
    result, reference = runs(case)
    assert result.ok and result.message == "" and result.messages == []
    assert result.data.dtype.names == ("time", *COLUMNS)
    assert len(result.data) == 20001
    assert result.data["time"][-1] == pytest.approx(20.0, abs=1e-12)
    assert_same_run(result, reference)


@pytest.mark.parametrize("case", CASES)
def test_cosimulation_is_bit_identical_to_the_sampled_loop(runs, case) -> None:
    result, reference = runs(case)
    assert bit_identical(result.data, reference.data)


def test_paper_formulation_violation_matches_the_sampled_loop(runs) -> None:
    result, reference = runs(3, PAPER)
    assert result.status == "violation"
    assert 4.0 < result.violation_time < 4.5
    assert_same_run(result, reference)
    assert bit_identical(result.data, reference.data)
    # the partial data end at the start of the step in which the band was left
    last = result.data["time"][-1]
    assert last < result.violation_time <= last + H
    assert result.violation == reference.violation
    # the message says where the plant left, then what failed: the FMU's log text
    exit_ = result.violation
    assert result.message.startswith(f"{exit_.state} left its {exit_.edge} band at "
                                     f"t = {exit_.time:.10g} s")
    controller_text = reference.message.split("; then: ", 1)[1]  # the core's own message
    assert "has left its band" in controller_text
    assert controller_text in result.message
    assert f"t = {last:.10g} s: fmi2DoStep of the controller returned discard" in result.message
    assert len(result.messages) == 1
    assert result.messages[0].startswith("[DISCARD] FIACController ")
    assert controller_text in result.messages[0]


@pytest.mark.parametrize("case", CASES)
def test_states_stay_inside_their_bands(runs, case) -> None:
    margins = band_margins(runs(case)[0].data)
    assert margins["x1"] > 0 and margins["x2"] > 0, margins


# --------------------------------------------------------------------------------------------
# Convergence to the continuous-time loop as h -> 0.

#: Communication steps of the convergence study (one plant RK4 step and one controller Euler
#: step per communication step at the default step maxima of 1 ms), over 2 s.
CONVERGENCE_STEPS = (1e-3, 5e-4, 2.5e-4)
CONVERGENCE_TIME = 2.0


def observed_orders(errors: list[float]) -> list[float]:
    """log2 of the ratio of successive errors: the observed order at each halving of h."""
    return [math.log2(coarse / fine) for coarse, fine in itertools.pairwise(errors)]


@pytest.mark.parametrize("case", [1, 3])
def test_cosimulation_converges_at_first_order(cosim, case) -> None:
    """The FMU loop against an independent fine reference: the design equations of
    tests/reference_law.py (nothing of fiac.core) in continuous time, solved by scipy's DOP853
    at rtol 1e-10 (its own error, against rtol 1e-12, is below 1e-8 over these 2 s: under 1e-4
    of the smallest error measured here).

    The scheme is first order in h: u is held over each step (zero-order hold) and the
    controller's states take one explicit Euler step with the measurement held; the plant's
    RK4 (O(h⁴)) does not show. So the error is e(h) = C·h·(1 + c·h + O(h²)) and the observed
    order of a halving is p(h) = log2(e(h)/e(h/2)) = 1 + c·h/(2 ln 2) + O(h²): it differs from
    1 by a first-order term that halves with h. Asserted on the RMS error over the
    communication points: |p - 1| < 0.02 (measured 0.005 and 0.003 in both cases) and the
    deviation of the finer halving half that of the coarser (between 0.4 and 0.6; measured
    0.49), which no other order and no error that has not reached its asymptotic regime gives.
    The largest error follows the same law less tightly (its place moves with h):
    |p - 1| < 0.08 (measured 0.03 to 0.07)."""
    parameters = {"disturbance_case": case}
    plant, controller = split_parameters(parameters)
    reference = ref.closed_loop(resolve(CONTROLLER, controller), resolve(PLANT, plant), case,
                                CONVERGENCE_TIME)
    rms, largest = [], []
    for h in CONVERGENCE_STEPS:
        result = cosim.run(parameters, stop_time=CONVERGENCE_TIME, step_size=h)
        assert result.ok, result.message
        exact = reference.sol(result.data["time"])
        errors = np.hypot(result.data["x1"] - exact[0], result.data["x2"] - exact[1])
        rms.append(math.sqrt(float(np.mean(errors**2))))
        largest.append(float(np.max(errors)))
    orders = observed_orders(rms)
    assert all(abs(p - 1) < 0.02 for p in orders), (orders, rms)
    assert 0.4 < (orders[1] - 1) / (orders[0] - 1) < 0.6, orders
    assert all(abs(p - 1) < 0.08 for p in observed_orders(largest)), largest


# --------------------------------------------------------------------------------------------
# Parameters.


def test_unknown_parameter_lists_close_matches(cosim) -> None:
    with pytest.raises(CosimError, match=r"unknown parameter 'k_0'; did you mean k0\?"):
        cosim.run({"k_0": 5.0}, stop_time=0.01)
    with pytest.raises(CosimError, match="did you mean disturbance_case"):
        cosim.run({"disturbance": 2}, stop_time=0.01)
    with pytest.raises(CosimError, match="did you mean gamma0, gamma_r"):
        split_parameters({"gama0": 1.0})


@pytest.mark.parametrize(("name", "value"), [
    ("disturbance_case", True), ("disturbance_case", 2.5), ("disturbance_case", "2"),
    ("formulation", 2**40), ("k0", True), ("k0", "5"), ("k0", None), ("use_rbfnn", 2),
    ("use_rbfnn", 0.5), ("use_rbfnn", "yes"),
])
def test_value_of_the_wrong_type_is_refused(cosim, name, value) -> None:
    kind = BY_NAME[name].kind
    with pytest.raises(CosimError, match=f"parameter {name} is an FMI {kind}"):
        cosim.run({name: value}, stop_time=0.01)


def test_values_convertible_to_the_fmi_type_are_taken(cosim) -> None:
    given = {"disturbance_case": 2.0, "formulation": np.int64(1), "k0": 5, "k1": np.float64(3),
             "use_rbfnn": 0, "use_observer": np.bool_(False)}
    plain = {"disturbance_case": 2, "formulation": 1, "k0": 5.0, "k1": 3.0, "use_rbfnn": False,
             "use_observer": False}
    result = cosim.run(given, stop_time=0.5)
    assert result.ok
    assert_same_run(result, sampled(plain, stop_time=0.5))


@pytest.mark.parametrize(("name", "value", "fmu"), [
    ("k0", -1.0, "FIACController"), ("disturbance_case", 7, "FIACPlant"),
    ("B", 0.5, "FIACPlant"),
])
def test_out_of_range_value_ends_the_run_and_the_next_run_works(cosim, name, value,
                                                                fmu) -> None:
    failed = cosim.run({name: value}, stop_time=0.5)
    assert failed.status == "error" and failed.violation_time is None
    assert len(failed.data) == 0
    expected = f"parameter {name} = {value!r} is outside its allowed range " \
               f"{BY_NAME[name].range_text()}"
    assert expected in failed.message
    # refused by the setter: pythonfmu's only failure status there is fmi2Fatal
    setter = f"fmi2Set{BY_NAME[name].kind}"
    assert setter in failed.message and "fatal" in failed.message
    assert any(line.startswith(f"[FATAL] {fmu} ") and f"{setter}: {expected}" in line
               for line in failed.messages), failed.messages
    # the fatal instance is abandoned and replaced: the next run is a normal one
    parameters = {"disturbance_case": 2, "k0": 5.0}
    again = cosim.run(parameters, stop_time=0.5)
    assert again.ok and again.messages == []
    assert bit_identical(again.data, sampled(parameters, stop_time=0.5).data)


def test_initial_state_outside_its_band_is_a_violation_at_the_start(cosim) -> None:
    result = cosim.run({"x1_start": 7.5}, stop_time=0.5)
    assert result.status == "violation" and result.violation_time == 0.0
    assert "x1 = 7.5 has left its band (-2, 6)" in result.message
    assert len(result.data) == 0
    assert cosim.run(stop_time=0.1).ok


# --------------------------------------------------------------------------------------------
# Instances, reuse and the rest of the interface.


def test_reuse_with_reset_reproduces_a_run_bit_for_bit(cosim) -> None:
    first_parameters = {"disturbance_case": 2, "k0": 5.0, "formulation": PAPER}
    first = cosim.run(first_parameters, stop_time=2.0)
    instances = dict(cosim._instances)  # reused, not re-created, from here on
    cosim.run({"disturbance_case": 1, "k1": 6.0, "use_phi_rho": False}, stop_time=1.0)
    violated = cosim.run({"disturbance_case": 3, "formulation": PAPER}, stop_time=5.0)
    assert violated.status == "violation"  # a discarded step, then a reset
    again = cosim.run(first_parameters, stop_time=2.0)
    assert first.ok and again.ok
    assert bit_identical(first.data, again.data)
    assert all(cosim._instances[role] is instance for role, instance in instances.items())


def test_progress_is_reported_about_every_percent(cosim) -> None:
    fractions: list[float] = []
    assert cosim.run(stop_time=1.0, progress=fractions.append).ok
    assert 95 <= len(fractions) <= 101
    assert fractions == sorted(fractions) and fractions[-1] == 1.0


def test_start_time_and_step_size(cosim) -> None:
    options = {"start_time": 1.0, "stop_time": 1.5, "step_size": 5e-4}
    result = cosim.run({"disturbance_case": 2}, **options)
    assert result.data["time"][0] == 1.0 and len(result.data) == 1001
    assert bit_identical(result.data, sampled({"disturbance_case": 2}, **options).data)
    with pytest.raises(ValueError, match="not a whole number of steps"):
        cosim.run(stop_time=1.0, step_size=3e-3)


def test_result_is_written_by_fmpy(cosim, tmp_path) -> None:
    result = cosim.run(stop_time=0.1)
    path = tmp_path / "result.csv"
    write_csv(str(path), result.data)
    assert path.read_text().splitlines()[0] == ",".join(f'"{n}"' for n in ("time", *COLUMNS))
    back = read_csv(str(path))
    np.testing.assert_allclose(back["x1"], result.data["x1"], rtol=1e-12)


def test_one_shot_simulate(fmu_paths) -> None:
    parameters = {"disturbance_case": 3}
    result = simulate(parameters, stop_time=0.5, plant_fmu=fmu_paths["plant"],
                      controller_fmu=fmu_paths["controller"])
    assert bit_identical(result.data, sampled(parameters, stop_time=0.5).data)


def test_missing_fmu_says_how_to_build_it(tmp_path, fmu_paths) -> None:
    with pytest.raises(CosimError, match=r"does not exist: build the FMUs with `fiac "
                                         r"build`"):
        CoSimulation(plant_fmu=tmp_path / "missing.fmu", controller_fmu=fmu_paths["controller"])


def test_fmus_swapped_are_refused(fmu_paths) -> None:
    with pytest.raises(CosimError, match="is not the plant FMU"):
        CoSimulation(plant_fmu=fmu_paths["controller"], controller_fmu=fmu_paths["plant"])


def test_closed_cosimulation_refuses_to_run(fmu_paths) -> None:
    sim = CoSimulation(plant_fmu=fmu_paths["plant"], controller_fmu=fmu_paths["controller"])
    assert sim.run(stop_time=0.01).ok
    sim.close()
    sim.close()  # idempotent
    with pytest.raises(CosimError, match="closed"):
        sim.run(stop_time=0.01)


SIX_FAILING_RUNS = textwrap.dedent("""
    import sys

    import numpy as np

    from fiac.engines.cosim import CoSimulation
    from fiac.engines.fmus import split_parameters
    from fiac.engines.inprocess import simulate_sampled

    failing = [{"k0": -1.0}, {"disturbance_case": 9}, {"x1_start": 7.5},
               {"disturbance_case": 3, "formulation": 1}, {"B": 0.5}, {"formulation": 3}]
    with CoSimulation(plant_fmu=sys.argv[1], controller_fmu=sys.argv[2]) as sim:
        for parameters in failing:
            result = sim.run(parameters, stop_time=5.0)
            print(result.status, len(result.data), result.messages[0].split()[0], flush=True)
        good = {"disturbance_case": 2}
        result = sim.run(good, stop_time=1.0)
        reference = simulate_sampled(*split_parameters(good), stop_time=1.0)
        print("good run:", result.status, result.data.tobytes() == reference.data.tobytes())
    print("closed")
""")


def test_six_failing_runs_leave_the_process_alive(fmu_paths) -> None:
    done = subprocess.run(
        [sys.executable, "-c", SIX_FAILING_RUNS, str(fmu_paths["plant"]),
         str(fmu_paths["controller"])], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    # out of range: refused by the setter (fmi2Fatal); x1_start = 7.5: at initialisation
    assert lines[:6] == ["error 0 [FATAL]", "error 0 [FATAL]", "violation 0 [ERROR]",
                         "violation 4213 [DISCARD]", "error 0 [FATAL]",
                         "error 0 [FATAL]"], done.stdout
    assert lines[6:] == ["good run: ok True", "closed"], done.stdout + done.stderr


def test_log_messages_with_percent_signs_arrive_unchanged(fmu_paths, harness) -> None:
    """pythonfmu passes each message as a printf format; the master's logger (no fmpy proxy)
    receives the wrapper's doubled '%' and undoes it."""
    with CoSimulation(plant_fmu=fmu_paths["plant"],
                      controller_fmu=fmu_paths["controller"]) as sim:
        assert sim.run(stop_time=0.01).ok  # a first run: no reset, one Python object
        plant = sim._instances["plant"]
        slave = harness.python_slave(plant.name)
        status = harness.fmu_module(slave, "pythonfmu.enums").Fmi2Status
        slave.log("100% %s %d %n", status.warning)
        plant.slave.getReal([0])  # the queue is flushed after a call
        assert plant.log[-1][1:] == (1, f"FIACPlant {plant.name}: 100% %s %d %n")


def test_the_loop_addresses_are_those_of_the_rows_elements() -> None:
    """The FMUs write into the result's rows by address: a double written at
    ``address(rows, k, column)`` lands in ``rows[k, column]``, and arrays the loop cannot
    write into safely (not float64, not C-contiguous, the element outside) are refused."""
    rows = np.zeros((4, 5))
    for k, column in ((0, 0), (2, 3), (3, 4)):
        ctypes.c_double.from_address(address(rows, k, column)).value = 10.0 * k + column
        assert rows[k, column] == 10.0 * k + column
    assert np.count_nonzero(rows) == 2  # (0, 0) received 0.0
    with pytest.raises(ValueError, match="C-contiguous 2-d float64"):
        address(rows[:, 1:])
    with pytest.raises(ValueError, match="C-contiguous 2-d float64"):
        address(rows.astype(np.float32))
    with pytest.raises(IndexError, match=r"no element \[4, 0\]"):
        address(rows, 4, 0)
