"""The closed loop over every output, for instances of either FMI version (conftest's
``Instance`` and ``Instance3``: set/get by name, enter/exit initialisation, step returning the
status), and the measure the native tests compare two runs with."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

OK, DISCARD, ERROR = 0, 2, 3


def outputs_row(t: float, plant: object, controller: object) -> dict[str, float]:
    """``time`` and every scalar output of both, keyed ``plant.NAME`` and ``controller.NAME``."""
    values = {"time": t}
    values.update({f"plant.{k}": v for k, v in plant.outputs().items()})
    values.update({f"controller.{k}": v for k, v in controller.outputs().items()})
    return values


def continue_loop(plant: object, controller: object, t0: float, steps: int,
                  step_size: float) -> list[dict[str, float]]:
    """``steps`` steps of the Gauss-Seidel loop from ``t0``, at t_k = t0 + k h as the fiac
    master steps (the plant over [t_k, t_k + h] with u(t_k), then the controller given
    x(t_k + h)); :func:`outputs_row` after each."""
    rows = []
    for k in range(steps):
        t = t0 + k * step_size
        (u,) = controller.get("u")
        plant.set(u=u)
        assert plant.step(t, step_size) == OK
        x1, x2 = plant.get("x1", "x2")
        controller.set(x1=x1, x2=x2)
        assert controller.step(t, step_size) == OK
        rows.append(outputs_row(t0 + (k + 1) * step_size, plant, controller))
    return rows


def full_loop(plant: object, controller: object, steps: int, step_size: float,
              t0: float = 0.0, plant_values: Mapping[str, object] | None = None,
              controller_values: Mapping[str, object] | None = None,
              ) -> list[dict[str, float]]:
    """Initialise both (the controller sees the plant's x(t0) before it leaves
    initialisation), then :func:`continue_loop`: the rows from t0 on."""
    plant.start(t0, **(plant_values or {}))
    controller.enter(t0, **(controller_values or {}))
    x1, x2 = plant.get("x1", "x2")
    controller.set(x1=x1, x2=x2)
    controller.exit()
    return [outputs_row(t0, plant, controller),
            *continue_loop(plant, controller, t0, steps, step_size)]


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
