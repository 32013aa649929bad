"""The plant step against a tight scipy solution of the same interval with u held."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fiac.core.plant import FIACPlant, plant_derivatives


@pytest.mark.parametrize("case", [1, 2, 3])
@pytest.mark.parametrize(("t", "h", "u"), [(0.0, 1e-3, 5.0), (3.7, 1e-2, -40.0),
                                           (12.0, 0.05, 1.5), (0.2, 0.2, -3.0)])
def test_plant_step_matches_a_tight_reference(case: int, t: float, h: float, u: float):
    plant = FIACPlant({"disturbance_case": case, "x1_start": 0.8, "x2_start": -0.4,
                       "zeta_start": 0.6})
    plant.initialize(t)
    start = plant.get_state()
    plant.step(t, h, u)
    B, disturbance = float(plant.parameters["B"]), plant.disturbance
    reference = solve_ivp(lambda time, y: plant_derivatives(time, *y, u, B, disturbance),
                          (t, t + h), start, method="DOP853", rtol=1e-13, atol=1e-15)
    assert np.max(np.abs(np.array(plant.get_state()) - reference.y[:, -1])) < 1e-9


def test_plant_equations_as_the_paper_writes_them():
    """(1) with (58)-(61) at one point, term by term."""
    plant = FIACPlant({"disturbance_case": 2})
    d = plant.disturbance
    x1, x2, zeta, u, t = 0.3, -0.2, 0.9, 1.7, 2.5
    dx1, dx2, dzeta = plant_derivatives(t, x1, x2, zeta, u, 2.0, d)
    assert dx1 == pytest.approx(x2 + 0.5 * np.sin(0.1 * t))
    coupling = -2 * np.sin(t) * x1 + zeta * (x1 + x2) - np.sin(zeta) * u
    assert dx2 == pytest.approx(0.2 * np.sin(x1 + x2) + 0.5 * np.sin(0.2 * x1 + 0.1 * x2)
                                + coupling + 2.0 * (u + 1.0 * np.sin(0.2 * t)))
    assert dzeta == pytest.approx(-12 * zeta + x1**2 + x2**2)


def test_a_diverging_plant_is_reported_and_its_state_kept():
    from fiac.core.errors import FiacError

    plant = FIACPlant()
    plant.initialize(0.0)
    before = plant.get_state()
    with pytest.raises(FiacError, match="diverged"):
        plant.step(0.0, 1.0, 1e300)
    assert plant.get_state() == before
