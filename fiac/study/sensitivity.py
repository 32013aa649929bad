"""``fiac sensitivity``: Morris elementary effects of each objective to each gain (SALib).

The gains, their ranges and log scales, the scenarios and the objectives are those of
``fiac tune`` (:mod:`fiac.study.tune`); SALib's Morris method draws ``trajectories`` one-at-a-time
paths through the ranges (a gain on a log scale moves in log space), every point is evaluated
on the same engine as a tuning trial (on Dask or in this process), and
``SALib.analyze.morris`` gives, per objective and gain, mu* (the mean absolute elementary
effect: how much the gain matters), its confidence interval and sigma (how much the effect
changes across the range: non-linearity or interaction). A point where a scenario stopped
early has the objectives of what it ran; the table says how many points did.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fiac.study.tune import (
    Evaluation,
    Gain,
    TuneSpec,
    close_cached,
    evaluator,
    study_files,
    with_container,
)
from fiac.validation import SettingsError

#: The columns of sensitivity.csv after objective and gain.
COLUMNS = ("mu_star", "mu_star_conf", "mu", "sigma")


def problem(gains: list[Gain]) -> dict[str, object]:
    """SALib's problem: the gains with their ranges (log10 of the range on a log scale)."""
    return {"num_vars": len(gains), "names": [gain.name for gain in gains],
            "bounds": [[math.log10(g.low), math.log10(g.high)] if g.log else [g.low, g.high]
                       for g in gains]}


def values_of(gains: list[Gain], point: np.ndarray) -> dict[str, float]:
    """The gains of one sample point (10 ** x on a log scale)."""
    return {gain.name: float(10.0 ** x if gain.log else x)
            for gain, x in zip(gains, point, strict=True)}


@dataclass
class SensitivityResult:
    """Morris indices: ``indices[objective][gain]`` is a dict of :data:`COLUMNS`; ``points``
    the sampled settings with their evaluations; ``stopped`` how many of them stopped early."""

    spec: TuneSpec
    indices: dict[str, dict[str, dict[str, float]]]
    points: list[tuple[dict[str, float], Evaluation]] = field(repr=False)
    files: dict[str, Path]
    elapsed: float

    @property
    def stopped(self) -> int:
        """Sample points where a scenario stopped early."""
        return sum(evaluation.stopped for _, evaluation in self.points)

    def table(self) -> str:
        """The indices as a plain-text table, one line per objective and gain, largest mu*
        first within each objective."""
        lines = [f"{'objective':>10}  {'gain':>16}  {'mu*':>10}  {'mu* 95%':>10}  "
                 f"{'mu':>10}  {'sigma':>10}"]
        lines.append("  ".join("-" * w for w in (10, 16, 10, 10, 10, 10)))
        for objective, by_gain in self.indices.items():
            for gain, index in sorted(by_gain.items(), key=lambda item: -item[1]["mu_star"]):
                lines.append(f"{objective:>10}  {gain:>16}  " + "  ".join(
                    f"{index[column]:>10.4g}" for column in COLUMNS))
        return "\n".join(lines)


def sensitivity(spec: TuneSpec, directory: str | Path, trajectories: int = 10, *,
                levels: int = 4, seed: int = 0, fmus: str = "python", fmi: int = 2,
                engine: str = "fiac", models: str | Path | None = None,
                scheduler: str | None = None, workers: int | None = None,
                progress: Callable[[int, int], object] | None = None) -> SensitivityResult:
    """Morris indices of ``spec``'s objectives to its gains; see :func:`fiac.api.sensitivity`."""
    spec.check()
    spec.check_engine(engine)
    if isinstance(trajectories, bool) or not isinstance(trajectories, int) or trajectories < 2:
        raise SettingsError(f"--trajectories {trajectories}: expected at least 2")
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 2 or levels % 2:
        raise SettingsError(f"--levels {levels}: expected an even number, at least 2")
    if seed < 0:
        raise SettingsError(f"--seed {seed}: expected 0 or more")
    files = study_files("fiac sensitivity", ["SALib"], engine, fmus, fmi, models, scheduler,
                        workers)
    spec = with_container(spec, fmus, fmi, models)
    from SALib.analyze import morris as analyse
    from SALib.sample import morris as sample

    salib = problem(spec.gains)
    X = sample.sample(salib, trajectories, num_levels=levels, seed=seed)
    settings = [values_of(spec.gains, point) for point in X]
    evaluations: dict[int, Evaluation] = {}

    def finished(number: int, evaluation: Evaluation) -> None:
        evaluations[number] = evaluation
        if progress is not None:
            progress(len(evaluations), len(settings))

    clock = time.perf_counter()
    tasks = [(i, spec.setting(values)) for i, values in enumerate(settings)]
    try:
        with evaluator(files, engine, spec, scheduler, workers) as running:
            running.map(tasks, finished)
    finally:
        close_cached()
    elapsed = time.perf_counter() - clock
    indices: dict[str, dict[str, dict[str, float]]] = {}
    for objective in spec.objectives:
        Y = np.array([evaluations[i].value(objective) for i in range(len(settings))])
        if not np.all(np.isfinite(Y)):
            continue  # an objective that some points could not compute (a stop before settle)
        found = analyse.analyze(salib, X, Y, num_levels=levels, seed=seed)
        indices[objective] = {name: {column: float(found[column][k]) for column in COLUMNS}
                              for k, name in enumerate(salib["names"])}
    if not indices:
        raise SettingsError("no objective could be computed at every sample point")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    result = SensitivityResult(spec, indices, [(settings[i], evaluations[i])
                                               for i in range(len(settings))], {}, elapsed)
    result.files["sensitivity.csv"] = write_indices(result, directory / "sensitivity.csv")
    result.files["sensitivity.png"] = bar_chart(result, directory / "sensitivity.png")
    return result


def write_indices(result: SensitivityResult, path: Path) -> Path:
    """sensitivity.csv: one row per objective and gain."""
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["objective", "gain", *COLUMNS])
        for objective, by_gain in result.indices.items():
            for gain, index in by_gain.items():
                writer.writerow([objective, gain, *(index[column] for column in COLUMNS)])
    return path


def bar_chart(result: SensitivityResult, path: Path) -> Path:
    """One panel per objective: mu* of each gain (with its 95 % interval) beside sigma."""
    from fiac.plots import plt, save_figure
    from fiac.study.tune_plots import OBJECTIVE_LABELS

    names = [gain.name for gain in result.spec.gains]
    objectives = list(result.indices)
    figure, axes = plt.subplots(1, len(objectives), figsize=(3.6 * len(objectives) + 1, 3.8),
                                squeeze=False)
    position = np.arange(len(names))
    for panel, objective in zip(axes[0], objectives, strict=True):
        index = result.indices[objective]
        panel.bar(position - 0.2, [index[n]["mu_star"] for n in names], 0.4,
                  yerr=[index[n]["mu_star_conf"] for n in names], capsize=3, label="mu*")
        panel.bar(position + 0.2, [index[n]["sigma"] for n in names], 0.4, color="tab:gray",
                  label="sigma")
        if not any(index[n]["mu_star"] or index[n]["sigma"] for n in names):
            panel.text(0.5, 0.75, "no effect:\nevery elementary effect is 0",
                       transform=panel.transAxes, ha="center", va="center", color="0.4")
        panel.set_xticks(position, names, rotation=30, ha="right")
        panel.set_title(OBJECTIVE_LABELS[objective].split(":")[0], fontsize="medium")
        panel.grid(True, axis="y", alpha=0.3)
    axes[0][0].set_ylabel("elementary effect (objective's units)")
    axes[0][0].legend(fontsize="small")
    scenarios = len(result.spec.scenarios)
    figure.suptitle(f"Morris elementary effects, {len(result.points)} runs over {scenarios} "
                    f"scenario{'s' if scenarios != 1 else ''} ({result.stopped} stopped early)",
                    fontsize="medium")
    return save_figure(figure, path)
