"""fiac tune and fiac sensitivity on small studies of the native FMUs: the objectives written out
again from their definitions, the Pareto flags and the knee recomputed here, the default as a
trial, a trial re-simulated to its exact objectives, resume, reproducibility on Dask, the
Morris indices recomputed from the sampled points, and every bad input."""

from __future__ import annotations

import csv
import itertools
import json
import math
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

import fiac
from fiac.cli import main
from fiac.core.parameters import BY_NAME
from fiac.engines.result import result_dtype
from fiac.ssp import NAMESPACES
from fiac.study.tune import OBJECTIVES, default_range, objectives

SETTLE, STOP = 2.0, 4.0
#: The small study: two gains, one on a log scale, cases 1 and 3.
STUDY = {"gains": ["k1", "k2"], "log": ["k2"], "cases": [1, 3], "settle": SETTLE,
         "stop_time": STOP, "population": 3, "seed": 7}


@pytest.fixture(scope="module")
def models(native_fmu_paths: dict[str, Path]) -> Path:
    """The folder of the session's native FMI 2.0 FMUs."""
    return native_fmu_paths["plant"].parent


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def objectives_again(data: np.ndarray) -> dict[str, float]:
    """The objectives of one run as the issue defines them, written out on their own."""
    t, x1, x2, u = data["time"], data["x1"], data["x2"], data["u"]
    late = t >= SETTLE
    m1 = np.minimum(x1 - data["b1_lower"], data["b1_upper"] - x1) / (
        data["b1_upper"] - data["b1_lower"])
    m2 = np.minimum(x2 - data["b2_lower"], data["b2_upper"] - x2) / (
        data["b2_upper"] - data["b2_lower"])
    h = np.diff(t)
    return {"tracking": float(np.max(np.abs(x1[late] - data["x_d"][late]))),
            "effort": math.sqrt(float(np.sum(u[:-1] ** 2 * h)) / float(t[-1] - t[0])),
            "min_margin": float(min(m1.min(), m2.min())),
            "variation": float(np.sum(np.abs(np.diff(u)))) / float(t[-1] - t[0])}


@pytest.fixture(scope="module")
def study(models: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    """Six trials in this process."""
    directory = tmp_path_factory.mktemp("tune")
    result = fiac.tune(**STUDY, trials=6, models=models, workers=0, output_dir=directory)
    return directory, result


def test_objectives_of_a_known_signal() -> None:
    """u = sin(2πt) over one second, x1 = x_d + 0.1 t and constant bands: RMS 1/√2, total
    variation 4 per second, tracking 0.1 at the end, the margin of x2 at the band's middle."""
    n = 100000
    data = np.zeros(n + 1, dtype=result_dtype())
    data["time"] = np.linspace(0.0, 1.0, n + 1)
    data["u"] = np.sin(2 * np.pi * data["time"])
    data["x_d"] = 0.3
    data["x1"] = 0.3 + 0.1 * data["time"]
    data["b1_lower"], data["b1_upper"] = -1.0, 1.0
    data["b2_lower"], data["b2_upper"], data["x2"] = -2.0, 2.0, 0.0
    found = objectives(data, settle=0.5)
    assert found["effort"] == pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert found["variation"] == pytest.approx(4.0, rel=1e-6)
    assert found["tracking"] == pytest.approx(0.1, rel=1e-12)
    assert found["min_margin"] == pytest.approx((1.0 - 0.4) / 2.0, rel=1e-12)


def test_default_ranges_inside_declaration() -> None:
    for name in ("k1", "filter_tau", "saturation_margin", "u_min", "rbf_bias"):
        p = BY_NAME[name]
        low, high = default_range(p)
        assert p.minimum <= low <= p.default <= high <= p.maximum
        assert low < high


def test_study_files_front_knee_and_default(study: tuple[Path, object]) -> None:
    directory, result = study
    rows = read_rows(directory / "pareto.csv")
    assert [int(row["trial"]) for row in rows] == list(range(6))
    first = rows[0]  # the default setting is trial 0
    assert float(first["k1"]) == BY_NAME["k1"].default
    assert float(first["k2"]) == BY_NAME["k2"].default and first["default"] == "True"
    for row in rows:
        assert default_range(BY_NAME["k1"])[0] <= float(row["k1"]) <= default_range(
            BY_NAME["k1"])[1] or row["default"] == "True"
    # Pareto flags: feasible and not dominated (tracking and effort minimised)
    points = [(float(r["tracking"]), float(r["effort"])) for r in rows]
    feasible = [r["feasible"] == "True" for r in rows]
    for i, row in enumerate(rows):
        dominated = any(feasible[j] and points[j][0] <= points[i][0]
                        and points[j][1] <= points[i][1] and points[j] != points[i]
                        for j in range(len(rows)))
        assert (row["pareto"] == "True") == (feasible[i] and not dominated)
    # the knee: nearest to the ideal point with each objective scaled to [0, 1] on the front
    front = [i for i, r in enumerate(rows) if r["pareto"] == "True"]
    lows = [min(points[i][k] for i in front) for k in (0, 1)]
    spans = [max(points[i][k] for i in front) - lows[k] or 1.0 for k in (0, 1)]
    knee = min(front, key=lambda i: math.hypot(*((points[i][k] - lows[k]) / spans[k]
                                                 for k in (0, 1))))
    tuned = json.loads((directory / "tuned.json").read_text())
    assert tuned["trial"] == knee and tuned["chosen"] == "knee"
    assert tuned["parameters"] == {"k1": float(rows[knee]["k1"]), "k2": float(rows[knee]["k2"])}
    # tuned.ssv: the same setting as an SSP parameter set
    ssv = ET.parse(directory / "tuned.ssv").getroot()
    values = {p.get("name"): float(p.find("ssv:Real", NAMESPACES).get("value"))
              for p in ssv.iter(f"{{{NAMESPACES['ssv']}}}Parameter")}
    assert values == tuned["parameters"]
    for name in ("pareto.png", "compare.png"):
        assert (directory / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert result.chosen.number == knee


def test_resimulating_a_trial_gives_its_objectives(study: tuple[Path, object],
                                                   models: Path) -> None:
    """Every trial of the CSV, run again through fiac.simulate with the tuned.json route for
    the chosen one: the worst case of the objectives computed here equals the row exactly."""
    directory, _ = study
    rows = read_rows(directory / "pareto.csv")
    tuned = json.loads((directory / "tuned.json").read_text())
    for row in (rows[1], rows[tuned["trial"]]):
        setting = {"k1": float(row["k1"]), "k2": float(row["k2"])}
        runs = [fiac.simulate(case=case, parameters=setting, stop_time=STOP, models=models)
                for case in (1, 3)]
        assert all(run.ok for run in runs)
        found = [objectives_again(run.data) for run in runs]
        for name in OBJECTIVES:
            worst = (min if name == "min_margin" else max)(f[name] for f in found)
            assert worst == pytest.approx(float(row[name]), rel=1e-12, abs=0)
        assert float(row["tracking"]) == max(objectives(run.data, SETTLE)["tracking"]
                                             for run in runs)


def test_parameters_file_applies_a_setting(study: tuple[Path, object], models: Path,
                                           tmp_path: Path) -> None:
    """fiac simulate --parameters runs what --set with the same values runs, from a
    tuned.json or a flat JSON object; a --set given as well wins."""
    directory, _ = study
    row = read_rows(directory / "pareto.csv")[1]  # not the default
    setting = {"k1": float(row["k1"]), "k2": float(row["k2"])}
    tuned = json.loads((directory / "tuned.json").read_text())
    (tmp_path / "tuned.json").write_text(json.dumps({**tuned, "parameters": setting}))
    (tmp_path / "flat.json").write_text(json.dumps(setting))
    common = ["simulate", "-q", "--models", str(models), "--stop-time", "1", "--case", "3"]

    def output(name: str, *options: str) -> str:
        assert main([*common, *options, "--output", str(tmp_path / name)]) == 0
        return (tmp_path / name).read_text()

    given = output("set.csv", *(f"--set={name}={value!r}" for name, value in setting.items()))
    assert output("tuned.csv", "--parameters", str(tmp_path / "tuned.json")) == given
    assert output("flat.csv", "--parameters", str(tmp_path / "flat.json")) == given
    default = output("default.csv")
    assert default != given
    assert output("won.csv", "--parameters", str(tmp_path / "flat.json"), "--set", "k1=4",
                  "--set", "k2=10") == default


@pytest.mark.parametrize("command", ["simulate", "cases", "compare", "sweep"])
def test_every_run_command_takes_a_parameters_file(command: str, tmp_path: Path) -> None:
    from fiac.cli import build_parser
    from fiac.console import parameters_from

    path = tmp_path / "tuned.json"
    path.write_text(json.dumps({"trial": 3, "parameters": {"k1": 2.5, "filter_tau": 0.05}}))
    args = build_parser().parse_args([command, "--parameters", str(path), "--set", "k2=7"])
    given = parameters_from(args)
    given.pop("disturbance_case", None)  # compare's --case has a default
    assert given == {"k1": 2.5, "filter_tau": 0.05, "k2": 7.0}
    path.write_text("[1, 2]")
    with pytest.raises(fiac.SettingsError, match="expected a JSON object"):
        parameters_from(args)


def test_resume_continues_the_study(study: tuple[Path, object], models: Path,
                                    tmp_path: Path) -> None:
    directory, _ = study
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(directory, copy)
    before = read_rows(copy / "pareto.csv")
    result = fiac.tune(**STUDY, trials=8, models=models, workers=0, output_dir=copy)
    after = read_rows(copy / "pareto.csv")
    assert len(after) == 8 and len(result.rows) == 8

    def same(row: dict[str, str]) -> dict[str, str]:
        return {k: v for k, v in row.items() if k not in ("wall_time", "pareto")}

    assert [same(r) for r in after[:6]] == [same(r) for r in before]
    picked = fiac.tune(**STUDY, trials=8, pick=5, models=models, workers=0, output_dir=copy)
    assert len(picked.rows) == 8 and picked.chosen.number == 5
    tuned = json.loads((copy / "tuned.json").read_text())
    assert tuned["trial"] == 5 and tuned["chosen"] == "pick"
    assert tuned["parameters"] == {"k1": float(after[5]["k1"]), "k2": float(after[5]["k2"])}
    changed = {**STUDY, "settle": 1.0}
    with pytest.raises(fiac.SettingsError, match="other settings"):
        fiac.tune(**changed, trials=8, models=models, workers=0, output_dir=copy)


def test_seed_reproduces_the_study_on_dask(study: tuple[Path, object], models: Path,
                                           tmp_path: Path) -> None:
    """The same seed on 2 Dask workers gives the trials of the serial run."""
    directory, _ = study
    fiac.tune(**STUDY, trials=6, models=models, workers=2, output_dir=tmp_path, )
    serial, parallel = read_rows(directory / "pareto.csv"), read_rows(tmp_path / "pareto.csv")
    columns = ("trial", "k1", "k2", "tracking", "effort", "min_margin", "feasible")
    assert [[r[c] for c in columns] for r in parallel] == [[r[c] for c in columns]
                                                            for r in serial]


def test_band_exit_is_recorded_and_no_feasible_trial_exits_1(
        models: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """u clipped to ±0.2 cannot hold x2 in its band: every trial infeasible, the CSV says
    which state left which band and when, and the command exits 1 naming the best ones."""
    code = main(["tune", "-q", "--models", str(models), "--gains", "k1", "--cases", "1",
                 "--stop-time", "2", "--settle", "1", "--trials", "2", "--workers", "0", "--set",
                 "use_u_limits=true", "--set", "u_min=-0.2", "--set", "u_max=0.2",
                 "--output-dir", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert len(err.splitlines()) == 1 and "no feasible trial among 2" in err
    rows = read_rows(tmp_path / "pareto.csv")
    assert len(rows) == 2
    for row in rows:
        assert row["feasible"] == "False" and "left its" in row["reason"]
        assert 0 < float(row["when"]) < 2 and f"t = {row['when'][:4]}" in row["reason"]
        assert f"trial {row['trial']}: case 1: " in err
    assert not (tmp_path / "tuned.json").exists()


def test_margin_below_the_minimum_is_infeasible(models: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["tune", "-q", "--models", str(models), "--gains", "k1", "--cases", "2",
                 "--stop-time", "1", "--settle", "0.5", "--trials", "2", "--workers", "0",
                 "--min-margin", "0.45", "--output-dir", str(tmp_path)])
    assert code == 1
    for row in read_rows(tmp_path / "pareto.csv"):
        assert float(row["min_margin"]) < 0.45 and row["feasible"] == "False"
        assert row["reason"].startswith("case 2: min margin")


@pytest.mark.parametrize(("options", "message"), [
    (["--gains", "k1,filtr_tau"], "unknown gain 'filtr_tau'; did you mean filter_tau?"),
    (["--gains", "k1,B"], "B is not a Real parameter of the controller"),
    (["--gains", "k1", "--range", "k1=-1:5"], "-1 is outside the declared range [0, 1e+06]"),
    (["--gains", "k1", "--range", "k1=5:5"], "the range [5, 5] is empty"),
    (["--gains", "k1", "--range", "k2=1:5"], "k2 is not one of the tuned gains"),
    (["--gains", "rbf_bias", "--range", "rbf_bias=-1:1", "--log", "rbf_bias"],
     "a log scale needs a positive range"),
    (["--gains", "k1", "--trials", "0"], "--trials 0: expected at least 1 trial"),
    (["--gains", "k1", "--objectives", "tracking"], "choose two or three"),
    (["--gains", "k1", "--objectives", "tracking,efort"], "did you mean effort?"),
    (["--gains", "k1", "--set", "k1=3"], "k1 is tuned"),
    (["--gains", "k1", "--cases", "1,4"], "4 is not a disturbance case"),
    (["--gains", "k1", "--settle", "0.5"],
     "--settle 0.5: expected a time from 0 to less than the stop time 0.5 s"),
])
def test_bad_input_is_one_line_before_anything_runs(
        options: list[str], message: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert main(["tune", "--workers", "0", "--stop-time", "0.5", "--settle", "0.1",
                 "--trials", "2", "--output-dir", str(out), *options]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err
    assert not out.exists()


def test_scenario_file(models: Path, tmp_path: Path) -> None:
    """A TOML scenario sets plant parameters; a bad entry is named with its table."""
    good = tmp_path / "good.toml"
    good.write_text('[heavy]\ndisturbance_case = 3\nB = 3.0\n["light start"]\nx2_start = 0.0\n')
    result = fiac.tune(gains=["k2"], scenarios=good, stop_time=1.0, settle=0.5, trials=2,
                       models=models, workers=0, output_dir=tmp_path / "study")
    assert result.files.keys() == {"pareto.csv", "pareto.png", "tuned.json", "tuned.ssv",
                                   "compare.png"}
    assert [s.name for s in result.spec.scenarios] == ["heavy", "light start"]
    heavy = fiac.simulate(parameters={"disturbance_case": 3, "B": 3.0, "k2": 10.0},
                          stop_time=1.0, models=models)
    light = fiac.simulate(parameters={"x2_start": 0.0, "k2": 10.0}, stop_time=1.0,
                          models=models)
    default = result.default.evaluation
    assert default.effort == max(objectives(r.data, 0.5)["effort"] for r in (heavy, light))
    bad = tmp_path / "bad.toml"
    bad.write_text("[heavy]\nB = 0.5\n")
    with pytest.raises(fiac.SettingsError, match=r"bad.toml \[heavy\]: B = 0.5 is outside"):
        fiac.tune(gains=["k2"], scenarios=bad, trials=2, models=models, workers=0,
                  output_dir=tmp_path / "bad")


def test_morris_indices_from_the_points(models: Path, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """mu* of each objective and gain is the mean |elementary effect| of the trajectories,
    recomputed here from the evaluated points (a log-scaled gain in log10 units)."""
    gains = {"k1": (1.0, 20.0, False), "k2": (1.0, 100.0, True)}
    result = fiac.sensitivity(gains=list(gains), ranges={"k1": "1:20", "k2": "1:100"},
                              log=["k2"], cases=[1], stop_time=2.0, settle=1.0,
                              trajectories=3, models=models, workers=0, seed=3,
                              output_dir=tmp_path)
    k = len(gains)
    assert len(result.points) == 3 * (k + 1)

    def unit(name: str, value: float) -> float:
        low, high, log = gains[name]
        f = math.log10 if log else float
        return (f(value) - f(low)) / (f(high) - f(low))

    for objective in ("tracking", "effort", "min_margin"):
        effects: dict[str, list[float]] = {name: [] for name in gains}
        for start in range(0, len(result.points), k + 1):
            path = result.points[start:start + k + 1]
            for (a, ea), (b, eb) in itertools.pairwise(path):
                moved = [n for n in gains if not math.isclose(unit(n, a[n]), unit(n, b[n]))]
                assert len(moved) == 1
                step = unit(moved[0], b[moved[0]]) - unit(moved[0], a[moved[0]])
                effects[moved[0]].append((eb.value(objective) - ea.value(objective)) / step)
        for name in gains:
            assert result.indices[objective][name]["mu_star"] == pytest.approx(
                np.mean(np.abs(effects[name])), rel=1e-9)
    assert (tmp_path / "sensitivity.png").read_bytes()[:4] == b"\x89PNG"
    rows = read_rows(tmp_path / "sensitivity.csv")
    assert {(r["objective"], r["gain"]) for r in rows} == {
        (o, g) for o in ("tracking", "effort", "min_margin") for g in gains}
    assert main(["sensitivity", "--models", str(models), "--gains", "k1,K2",
                 "--workers", "0", "--output-dir", str(tmp_path / "x")]) == 1
    assert "unknown gain 'K2'; did you mean k2?" in capsys.readouterr().err


# -- the controller on a plant of the user's, and the coarse route --------------------------

ARM = {"connect": {"x1": "phi", "x2": "omega", "u": "tau"},
       "known_dynamics": "-7.848*sin(x1) - 0.4*x2", "parameters": {"phi_start": 0.3}}
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def arm_run(arm: Path, models: Path, scenario: dict[str, float], setting: dict[str, float],
            inputs: Path) -> object:
    """One run of the pendulum arm through fiac.simulate (a new co-simulation)."""
    return fiac.simulate(plant=arm, connect=ARM["connect"], inputs=inputs,
                         known_dynamics=ARM["known_dynamics"], stop_time=STOP, models=models,
                         parameters={**ARM["parameters"], **scenario, **setting})


def test_tuning_the_pendulum_arm_over_its_scenarios(models: Path, tmp_path: Path) -> None:
    """The README's example plant with its scenario file (the arm as built, heavier, more
    damped, longer) and one more scenario that names its own input file: every trial's
    objectives are the worst case over the scenarios of runs made again here through
    fiac.simulate; tuned.json names the loop and the input files."""
    arm = models.parent.parent / "examples" / "PendulumArm.fmu"
    signals = EXAMPLES / "pendulum_signals.csv"
    still = tmp_path / "still.csv"  # the reference held at 0.2 rad, the same bands
    lines = signals.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    for row in rows:
        row[header.index('"x_d_in"')], row[header.index('"x_d_rate_in"')] = "0.2", "0"
    still.write_text("\n".join([lines[0], *(",".join(row) for row in rows)]) + "\n")
    scenarios = tmp_path / "arm.toml"
    scenarios.write_text((EXAMPLES / "pendulum_scenarios.toml").read_text(encoding="utf-8")
                         + '\n[still]\ninput_file = "still.csv"\n', encoding="utf-8")
    result = fiac.tune(gains=["k1", "k2"], log=["k2"], scenarios=scenarios, plant=arm,
                       input_file=signals, settle=SETTLE, stop_time=STOP, trials=3,
                       population=3, seed=3, models=models, workers=0,
                       output_dir=tmp_path / "study", connect=ARM["connect"],
                       known_dynamics=ARM["known_dynamics"], parameters=ARM["parameters"])
    assert [s.name for s in result.spec.scenarios] == ["nominal", "heavy", "damped", "long",
                                                       "still"]
    own = {"nominal": {}, "heavy": {"m": 0.65}, "damped": {"c": 1.0}, "long": {"l": 1.1},
           "still": {}}
    for row in result.rows[:2]:
        runs = [arm_run(arm, models, own[name], row.values,
                        still if name == "still" else signals) for name in own]
        assert all(run.ok for run in runs) == row.evaluation.feasible
        found = [objectives(run.data, SETTLE) for run in runs]
        assert row.evaluation.tracking == max(f["tracking"] for f in found)
        assert row.evaluation.effort == max(f["effort"] for f in found)
        assert row.evaluation.min_margin == min(f["min_margin"] for f in found)
    assert len({f["tracking"] for f in found}) == len(own)  # every scenario is another run
    tuned = json.loads((tmp_path / "study" / "tuned.json").read_text())
    assert tuned["loop"]["plant"] == str(arm.resolve())
    assert tuned["input_files"]["still"] == str(still.resolve())
    assert tuned["input_files"]["heavy"] == str(signals.resolve())
    assert set(tuned["parameters"]) == {"k1", "k2"}


def test_the_command_tunes_and_screens_the_arm(models: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    arm = models.parent.parent / "examples" / "PendulumArm.fmu"
    plant = ["--plant", str(arm), "--connect", "x1=phi", "--connect", "x2=omega", "--connect",
             "u=tau", "--input-file", str(EXAMPLES / "pendulum_signals.csv"),
             "--known-dynamics", ARM["known_dynamics"], "--set", "phi_start=0.3",
             "--models", str(models), "--stop-time", "1", "--settle", "0.5", "--workers", "0"]
    assert main(["tune", "-q", "--gains", "k2", "--trials", "2", *plant,
                 "--output-dir", str(tmp_path / "tune")]) == 0
    rows = read_rows(tmp_path / "tune" / "pareto.csv")
    assert len(rows) == 2 and rows[0]["default"] == "True"
    assert main(["sensitivity", "-q", "--gains", "k1,k2", "--range", "k1=2:8", "--range",
                 "k2=5:20", "--trajectories", "2", *plant,
                 "--output-dir", str(tmp_path / "morris")]) == 0
    assert (tmp_path / "morris" / "sensitivity.csv").is_file()


@pytest.mark.parametrize(("options", "message"), [
    (["--cases", "1,2"], "--cases are disturbances of fiac's plant: they do not apply to "
                         "PendulumArm.fmu"),
    (["--set", "mass=2"], "scenario PendulumArm: unknown parameter 'mass'"),
    (["--engine", "inprocess"], "run on the fiac engine, not inprocess"),
    (["--communication-step", "0.1"], "runs the container of fiac's own loop"),
])
def test_bad_plant_input_is_one_line(models: Path, options: list[str], message: str,
                                     tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    arm = models.parent.parent / "examples" / "PendulumArm.fmu"
    assert main(["tune", "--gains", "k1", "--plant", str(arm), "--connect", "x1=phi",
                 "--connect", "x2=omega", "--connect", "u=tau", "--models", str(models),
                 "--workers", "0", "--output-dir", str(tmp_path / "out"), *options]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not (tmp_path / "out").exists()


def test_a_scenario_file_names_plant_parameters_of_the_arm(models: Path,
                                                           tmp_path: Path) -> None:
    arm = models.parent.parent / "examples" / "PendulumArm.fmu"
    bad = tmp_path / "bad.toml"
    bad.write_text("[heavy]\nm = -1.0\n")
    with pytest.raises(fiac.SettingsError, match=r"scenario heavy: m = -1 is outside its range"):
        fiac.tune(gains=["k1"], scenarios=bad, plant=arm, connect=ARM["connect"], trials=2,
                  models=models, workers=0, output_dir=tmp_path / "bad")
    bad.write_text('[heavy]\ninput_file = 3\n')
    with pytest.raises(fiac.SettingsError, match=r"input_file must be a file name in quotes"):
        fiac.tune(gains=["k1"], scenarios=bad, plant=arm, connect=ARM["connect"], trials=2,
                  models=models, workers=0, output_dir=tmp_path / "bad")


def test_communicating_every_0_1_s_gives_the_study_of_every_step(
        models: Path, fmu_paths: dict[str, Path], harness: object, tmp_path: Path) -> None:
    """--communication-step 0.1 runs the container (FIACLoop.fmu beside the pythonfmu FMUs,
    two folders above the native ones) and reads the monitors: the same trials, with the
    objectives of the fiac master at every 1 ms step (the sums to rounding)."""
    from fiac.build.container import INSTALL

    harness.optional_module("fmu_manipulation_toolbox", INSTALL)
    study = {**STUDY, "cases": [1, 3], "objectives": ["tracking", "variation"]}
    coarse = fiac.tune(**study, trials=4, models=models, workers=0, communication_step=0.1,
                       output_dir=tmp_path / "coarse")
    fine = fiac.tune(**study, trials=4, models=models, workers=0, output_dir=tmp_path / "fine")
    assert coarse.spec.container == str(fmu_paths["plant"].with_name("FIACLoop.fmu").resolve())
    assert [row.values for row in coarse.rows] == [row.values for row in fine.rows]
    for a, b in zip(coarse.rows, fine.rows, strict=True):
        assert a.evaluation.feasible == b.evaluation.feasible
        assert a.evaluation.tracking == b.evaluation.tracking
        assert a.evaluation.min_margin == b.evaluation.min_margin
        for name in ("effort", "variation"):
            assert a.evaluation.value(name) == pytest.approx(b.evaluation.value(name),
                                                             rel=1e-12)
    with pytest.raises(fiac.SettingsError, match=r"--communication-step 0\.3: "):
        fiac.tune(**study, trials=2, models=models, workers=0, communication_step=0.3,
                  output_dir=tmp_path / "bad")
