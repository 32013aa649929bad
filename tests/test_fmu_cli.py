"""The FMUs through fmpy's command line, in a separate process (the FMU's own copy of fiac)."""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import pytest

from fiac.core.controller import FIACController
from fiac.core.parameters import signals
from fiac.core.plant import FIACPlant


def _read(path: Path) -> list[dict[str, float]]:
    with path.open() as file:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(file)]


def test_simulate_plant_with_start_values(fmu_paths, harness, tmp_path) -> None:
    out = tmp_path / "plant.csv"
    result = harness.run_fmpy(
        "simulate", str(fmu_paths["plant"]), "--start-values", "disturbance_case", "2",
        "--output-interval", "1e-3", "--stop-time", "0.1", "--output-file", str(out),
        cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = _read(out)
    assert len(rows) == 101
    assert rows[-1]["time"] == pytest.approx(0.1)
    core = FIACPlant({"disturbance_case": 2})
    core.initialize(0.0)
    assert [rows[0][n] for n in ("x1", "x2", "zeta")] == [core.x1, core.x2, core.zeta]
    for before, row in itertools.pairwise(rows):
        core.step(before["time"], row["time"] - before["time"], 0.0)  # u keeps its start 0
        assert [row["x1"], row["x2"], row["zeta"]] == pytest.approx(
            [core.x1, core.x2, core.zeta], rel=1e-12, abs=1e-14)
    # disturbance case 2 is not case 1: the start value reached the FMU
    default = FIACPlant()
    default.initialize(0.0)
    for before, row in itertools.pairwise(rows):
        default.step(before["time"], row["time"] - before["time"], 0.0)
    assert default.x1 != pytest.approx(rows[-1]["x1"], rel=1e-9)


def test_simulate_controller_with_an_input_file(fmu_paths, harness, tmp_path) -> None:
    inputs = tmp_path / "inputs.csv"
    inputs.write_text("time,x1,x2\n0.0,1.8,-0.2\n0.05,1.8,-0.2\n")
    out = tmp_path / "controller.csv"
    result = harness.run_fmpy(
        "simulate", str(fmu_paths["controller"]), "--input-file", str(inputs),
        "--start-values", "formulation", "1", "k1", "5", "--output-interval", "1e-3",
        "--stop-time", "0.05", "--output-file", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = _read(out)
    assert len(rows) == 51
    names = [s.name for s in signals("controller", "output")]
    assert set(names) <= set(rows[0])
    core = FIACController({"formulation": 1, "k1": 5.0})
    core.initialize(0.0, 1.8, -0.2)
    assert [rows[0][n] for n in names] == pytest.approx([getattr(core, n) for n in names],
                                                        rel=1e-12, abs=1e-14)
    for before, row in itertools.pairwise(rows):
        core.step(before["time"], row["time"] - before["time"], 1.8, -0.2)
        assert [row[n] for n in names] == pytest.approx([getattr(core, n) for n in names],
                                                        rel=1e-12, abs=1e-14)
