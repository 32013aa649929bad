"""The ``fiac`` command line: every subcommand, its files, and its one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv
from PIL import Image

from fiac.cli import main
from fiac.simulate import COLUMNS


@pytest.fixture(scope="module")
def models(fmu_paths: dict[str, Path]) -> str:
    """The folder holding the session's FMUs."""
    folder = fmu_paths["plant"].parent
    assert fmu_paths["controller"].parent == folder
    return str(folder)


def axes_of(path: Path) -> int:
    """Number of axes of a figure written by fiac.plots (kept in the PNG's text chunk)."""
    with Image.open(path) as image:
        assert image.width > 300 and image.height > 200
        pixels = np.asarray(image.convert("L"))
        assert pixels.std() > 5, f"{path} looks blank"
        return int(image.text["Axes"])


def one_error_line(captured: str) -> str:
    lines = [line for line in captured.splitlines() if line.strip()]
    assert len(lines) == 1, captured
    assert "Traceback" not in captured
    return lines[0]


def test_simulate_writes_csv_and_figure(models: str, tmp_path: Path, capsys):
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    code = main(["simulate", "--case", "2", "--stop-time", "2", "--models", models,
                 "--set", "k2=12", "--output", str(csv), "--plot", str(png)])
    assert code == 0
    out = capsys.readouterr().out
    assert "case 2, corrected" in out and "ok" in out
    data = read_csv(csv)
    assert data.dtype.names == ("time", *COLUMNS)
    assert len(data) == 2001 and data["time"][-1] == pytest.approx(2.0)
    assert axes_of(png) == 5  # x1, x2, log-scale errors and distances, u and its last 50 ms


def test_simulate_reports_an_early_stop_with_exit_1(models: str, tmp_path: Path, capsys):
    csv = tmp_path / "paper.csv"
    code = main(["simulate", "--case", "3", "--formulation", "paper", "--stop-time", "6",
                 "--models", models, "--output", str(csv)])
    assert code == 1
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert "stopped early" in line and "has left its band" in line
    data = read_csv(csv)
    assert 3.5 < data["time"][-1] < 5.0  # the partial result is kept


def test_cases_prints_the_table_and_draws_figs_4_to_7(models: str, tmp_path: Path, capsys):
    code = main(["cases", "--models", models, "--output-dir", str(tmp_path), "--stop-time",
                 "6"])
    assert code == 0
    out = capsys.readouterr().out
    for label in ("case 1", "case 2", "case 3", "margin x1", "max|u|", "RTF"):
        assert label in out
    expected = {"x1_cases.png": 3, "x2_cases.png": 3, "u_cases.png": 6,
                "adaptive_parameters.png": 3, "r_zeta.png": 2}
    for name, axes in expected.items():
        assert axes_of(tmp_path / name) == axes, name


def test_compare_runs_the_four_controllers(models: str, tmp_path: Path, capsys):
    code = main(["compare", "--case", "1", "--models", models, "--output-dir", str(tmp_path),
                 "--stop-time", "3", "--quiet"])
    assert code == 0
    assert capsys.readouterr().out == ""
    for name in ("compare_x1.png", "compare_x2.png"):
        assert axes_of(tmp_path / name) == 3
    assert axes_of(tmp_path / "compare_u.png") == 8
    code = main(["compare", "--case", "3", "--models", models, "--output-dir", str(tmp_path),
                 "--stop-time", "6"])
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.strip().startswith(("FIAC", "without"))]
    assert len(rows) == 4
    assert "left" in next(row for row in rows if "paper" in row)


def test_crosscheck_writes_valid_artefacts(models: str, tmp_path: Path, capsys):
    code = main(["crosscheck", str(tmp_path), "--models", models, "--stop-time", "2"])
    assert code == 0, capsys.readouterr().err
    for model, inputs in (("FIACPlant", ("u",)), ("FIACController", ("x1", "x2"))):
        folder = tmp_path / "fmus" / "2.0" / "cs" / "linux64" / "fiac" / "0.1.0" / model
        assert (folder / f"{model}.fmu").is_file()
        opt = (folder / f"{model}_ref.opt").read_text()
        for key in ("StartTime", "StopTime", "StepSize", "RelTol"):
            assert key in opt
        assert read_csv(folder / f"{model}_in.csv").dtype.names == ("time", *inputs)
        reference = read_csv(folder / f"{model}_ref.csv")
        assert len(reference) == 201 and np.all(np.isfinite(reference["time"]))


def test_host_env_prints_the_three_variables(capsys):
    assert main(["host-env"]) == 0
    out = capsys.readouterr().out
    for name in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH"):
        assert f"export {name}=" in out


@pytest.mark.parametrize(("argv", "text"), [
    (["simulate", "--set", "k0=abc"], "expected a Real"),
    (["simulate", "--set", "kk0=1"], "did you mean k0"),
    (["simulate", "--set", "k0"], "expected NAME=VALUE"),
    (["simulate", "--set", "use_rbfnn=maybe"], "expected a Boolean"),
    (["simulate", "--case", "7"], "invalid choice"),
    (["simulate", "--stop-time", "0.0105", "--step-size", "0.01"], "whole number of steps"),
    (["simulate", "--models", "/nonexistent"], "does not exist"),
    (["simulate", "--step-size", "0"], "expected a positive number of seconds"),
    (["simulate", "--stop-time", "nan"], "expected a positive number of seconds"),
    (["cases", "--step-size=-1e-3"], "expected a positive number of seconds"),
])
def test_errors_are_one_line_and_exit_1(argv: list[str], text: str, models: str, capsys):
    if "--models" not in argv:
        argv = [*argv, "--models", models]
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert text in one_error_line(captured.err)


def test_an_out_of_range_parameter_names_itself(models: str, capsys):
    code = main(["simulate", "--set", "k0=-1", "--models", models, "--stop-time", "1"])
    assert code == 1
    line = one_error_line(capsys.readouterr().err)
    assert "k0 = -1.0 is outside its allowed range [0, 1e+06]" in line


@pytest.mark.parametrize("command", ["simulate", "cases", "compare", "crosscheck", "host-env",
                                     "sweep"])
def test_every_subcommand_has_help(command: str):
    result = subprocess.run([sys.executable, "-m", "fiac.cli", command, "--help"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    assert "usage: fiac" in result.stdout


def test_usage_errors_exit_1_with_one_line():
    result = subprocess.run([sys.executable, "-m", "fiac.cli", "simulate", "--bogus"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "unrecognized arguments: --bogus" in one_error_line(result.stderr)
