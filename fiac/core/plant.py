"""The plant of the simulation study: Eq. (1) with (58)-(61).

    x1' = x2 + d1(t)
    x2' = f + Δf + Λ + B·(u + d2(t)),   f = 0.2 sin(x1 + x2)                     (1), (58)
    Λ   = -2 sin(t)·x1 + ζ·(x1 + x2) - sin(ζ)·u                                    (61)
    ζ'  = -12 ζ + x1² + x2²                                                        (60)

:class:`FIACPlant` steps the plant over a communication interval with u held (zero-order
hold), by classical RK4 on substeps no longer than ``plant_step_max``.
Standard library only (shipped inside the FMUs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from .disturbances import Disturbance, disturbance_for
from .errors import FiacError, NonFiniteInput
from .parameters import PLANT, resolve, retuned
from .substeps import substep_count


def nominal_dynamics(x1: float, x2: float) -> float:
    """The known smooth function f(x1, x2) = 0.2 sin(x1 + x2)   (58)."""
    return 0.2 * math.sin(x1 + x2)


def plant_derivatives(t: float, x1: float, x2: float, zeta: float, u: float, B: float,
                      disturbance: Disturbance) -> tuple[float, float, float]:
    """(x1', x2', ζ') of the plant   (1), (58)-(61)."""
    coupling = -2.0 * math.sin(t) * x1 + zeta * (x1 + x2) - math.sin(zeta) * u  # (61)
    return (
        x2 + disturbance.d1(t),  # (1)
        nominal_dynamics(x1, x2) + disturbance.delta_f(x1, x2) + coupling
        + B * (u + disturbance.d2(t)),  # (1), (58)
        -12.0 * zeta + x1 * x1 + x2 * x2,  # (60)
    )


class FIACPlant:
    """The plant as a stepping component: initialise, then step over [t, t + h] with u held."""

    def __init__(self, values: Mapping[str, object] | None = None) -> None:
        self.parameters = resolve(PLANT, values)
        self.disturbance = disturbance_for(int(self.parameters["disturbance_case"]),
                                           self.parameters)
        self.x1 = self.x2 = self.zeta = 0.0

    def set_parameter(self, name: str, value: object) -> None:
        """Change a tunable parameter during a run (it applies from the next step)."""
        self.parameters = retuned(PLANT, self.parameters, name, value)
        self.disturbance = disturbance_for(int(self.parameters["disturbance_case"]),
                                           self.parameters)

    def initialize(self, t0: float) -> None:
        """Set the states to their start values at ``t0``."""
        p = self.parameters
        self.x1, self.x2, self.zeta = (float(p["x1_start"]), float(p["x2_start"]),
                                       float(p["zeta_start"]))

    def step(self, t: float, h: float, u: float) -> None:
        """Integrate over [t, t + h] with u held (RK4 substeps of at most plant_step_max)."""
        if not math.isfinite(u):
            raise NonFiniteInput(t, "u", u)
        n = substep_count(h, float(self.parameters["plant_step_max"]))
        dt = h / n
        x1, x2, zeta = self.x1, self.x2, self.zeta
        try:
            x1, x2, zeta = self._integrate(t, dt, n, u, x1, x2, zeta)
        except (ArithmeticError, ValueError) as error:
            raise FiacError(f"t = {t + h:.6g} s: the plant diverged ({error})") from error
        if not (math.isfinite(x1) and math.isfinite(x2) and math.isfinite(zeta)):
            raise FiacError(f"t = {t + h:.6g} s: the plant diverged (x1 = {x1!r}, "
                            f"x2 = {x2!r}, zeta = {zeta!r})")
        self.x1, self.x2, self.zeta = x1, x2, zeta

    def _integrate(self, t: float, dt: float, n: int, u: float, x1: float, x2: float,
                   zeta: float) -> tuple[float, float, float]:
        """n classical RK4 steps of size dt from (x1, x2, ζ) at t with u held."""
        B = float(self.parameters["B"])
        d = self.disturbance
        f = plant_derivatives
        for i in range(n):
            ti = t + i * dt
            a1, a2, a3 = f(ti, x1, x2, zeta, u, B, d)
            tm = ti + 0.5 * dt
            b1, b2, b3 = f(tm, x1 + 0.5 * dt * a1, x2 + 0.5 * dt * a2, zeta + 0.5 * dt * a3, u,
                           B, d)
            c1, c2, c3 = f(tm, x1 + 0.5 * dt * b1, x2 + 0.5 * dt * b2, zeta + 0.5 * dt * b3, u,
                           B, d)
            e1, e2, e3 = f(ti + dt, x1 + dt * c1, x2 + dt * c2, zeta + dt * c3, u, B, d)
            x1 += dt / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + e1)
            x2 += dt / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + e2)
            zeta += dt / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + e3)
        return x1, x2, zeta

    def get_state(self) -> list[float]:
        """The complete state (x1, x2, ζ)."""
        return [self.x1, self.x2, self.zeta]

    def set_state(self, state: list[float]) -> None:
        """Restore a state returned by :meth:`get_state`."""
        self.x1, self.x2, self.zeta = (float(v) for v in state)
