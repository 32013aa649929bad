"""The FIAC controller, Eqs. (12)-(33), in the two formulations of the spec.

``paper`` (formulation 1) implements the paper's equations exactly. Because s2 of (12) depends
only on x2 and its band, the virtual control x2c (16), the integral s0 and the observer
estimate d̂1 (17) never reach u in this formulation.

``corrected`` (formulation 2, the default) keeps stage 1 and every other part and makes stage 2
track the virtual control in the transformed coordinates: x2c is clipped into the band of x2
shrunk by the margin m, filtered by τ·x2f' = x2c_sat - x2f (dynamic surface control), and
z2 = T2(x2) - T2(x2f) takes the place of s2 in (31)-(33), with the cross term -μ1·s1·q/μ2
that cancels μ1·q·z2 in ṡ1. See the README's "Notes on the paper" for the derivation.

:class:`FIACController` is a sampled component: initialise at t0 from the measurement, then
step over [t, t + h] given the measurement at t + h. Its own states (s0, the observer state,
r, ε̂_v, ϑ̂, x2f and the 81 weights Θ̂) are integrated by explicit Euler on n substeps of
length h/n, n the smallest count with h/n <= ``controller_step_max``. Each substep uses the
rates of an evaluation at its start: the first one the rates of the last evaluation (at t,
with the measurement of t), each later one a new evaluation at t + i·h/n with the measurement
interpolated linearly between those of t and t + h. With h <= ``controller_step_max`` (n = 1)
that is one Euler step with the measurement held from the previous communication point.
u(t + h) is then evaluated from the new states and the new measurement.

Optional output limits (``use_u_limits``, not in the paper) clip u to [u_min, u_max]; with
conditional integration on, s0 is held while u is at a limit. Standard library only (shipped
inside the FMUs).
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping

from .bounds import bands
from .dynamic_signal import dynamic_signal_rate, phi_rho, rho
from .errors import FiacError, NonFiniteInput
from .observer import disturbance_estimate, initial_observer_state, observer_state_rate
from .parameters import CONTROLLER, resolve, retuned
from .plant import nominal_dynamics
from .rbfnn import NODES, BiasRBFNN
from .substeps import substep_count
from .transformation import (
    band_rate,
    band_rate_over_mu,
    checked_angle,
    difference_and_slope,
    mu,
)

PAPER = 1
CORRECTED = 2

#: Names of the scalar controller states, in the order of :meth:`FIACController.get_state`.
SCALAR_STATES = ("s0", "observer_state", "r", "epsv_hat", "vartheta_hat", "x2f")


class FIACController:
    """The FIAC controller as a stepping component (see the module docstring).

    After :meth:`initialize` or :meth:`step` the attributes named like the controller outputs
    of :data:`fiac.core.parameters.SIGNALS` (``u``, ``x_d``, ``s1``, ``x2c``, ...) hold their values
    at the current time. A step that raises leaves the controller as it was before the step.
    """

    def __init__(self, values: Mapping[str, object] | None = None) -> None:
        self.parameters = resolve(CONTROLLER, values)
        self._apply_parameters()
        self.time = 0.0
        self.x1_held = 0.0
        self.x2_held = 0.0
        self.s0 = self.observer_state = self.r = 0.0
        self.epsv_hat = self.vartheta_hat = self.x2f = 0.0
        self.theta_hat = [0.0] * NODES
        self._rates: tuple[float, ...] = (0.0,) * len(SCALAR_STATES)
        self._activations = [0.0] * NODES
        self._theta_drive = 0.0
        self.u = self.u_c = self.x_d = 0.0
        self.b1_lower = self.b1_upper = self.b2_lower = self.b2_upper = 0.0
        self.s1 = self.s2 = self.x2c = self.d1_hat = self.theta_hat_norm = 0.0
        self.initialized = False

    # -- parameters -------------------------------------------------------------------------

    def _apply_parameters(self) -> None:
        """Copy the parameter values into attributes read by the hot path."""
        p = self.parameters
        self.formulation = int(p["formulation"])
        self.network = BiasRBFNN(float(p["rbf_width"]), float(p["rbf_bias"]))
        for name in ("k0", "k1", "k2", "observer_gain", "B_nominal", "alpha", "eps_u",
                     "eps_rho", "gamma_r", "gamma0", "lambda_eps", "lambda_theta",
                     "lambda_vartheta", "gamma_theta", "gamma_vartheta", "saturation_margin",
                     "filter_tau", "controller_step_max", "u_min", "u_max"):
            setattr(self, name, float(p[name]))
        for name in ("use_rbfnn", "use_robust_input", "use_observer", "use_phi_rho",
                     "use_conditional_integration", "use_u_limits"):
            setattr(self, name, bool(p[name]))

    def set_parameter(self, name: str, value: object) -> None:
        """Change a tunable parameter during a run; it applies from the next evaluation."""
        self.parameters = retuned(CONTROLLER, self.parameters, name, value)
        self._apply_parameters()

    # -- stepping ---------------------------------------------------------------------------

    def initialize(self, t0: float, x1: float, x2: float) -> float:
        """Set the initial states at ``t0`` from the measurement (x1, x2); return u(t0).

        Raises ConstraintViolation if the measurement is outside its band (Assumption 5).
        """
        _check_finite(t0, x1, x2)
        self.time = t0
        self.x1_held, self.x2_held = x1, x2
        self.s0 = 0.0
        self.observer_state = initial_observer_state(self.observer_gain, x1)  # d̂1(0) = 0
        self.r = float(self.parameters["r_start"])
        self.epsv_hat = 0.0
        self.vartheta_hat = float(self.parameters["vartheta_start"])
        self.theta_hat = [0.0] * NODES
        # x2f(t0) = x2c_sat(t0), set by the first evaluation (x2f is unused by the paper's law)
        self.x2f = math.nan if self.formulation == CORRECTED else 0.0
        self._evaluate(t0, x1, x2)
        self.initialized = True
        return self.u

    def step(self, t: float, h: float, x1: float, x2: float) -> float:
        """Integrate the controller states over [t, t + h]; return u(t + h).

        (x1, x2) is the measurement at t + h. Raises NonFiniteInput, ConstraintViolation (a
        state at or beyond its band) or FiacError; the controller is then left unchanged.
        """
        if not self.initialized:
            raise FiacError("the controller must be initialised before it is stepped")
        _check_finite(t + h, x1, x2)
        saved = self._states()
        try:
            n = substep_count(h, self.controller_step_max)
            dt = h / n
            x1_start, x2_start = self.x1_held, self.x2_held
            for i in range(n):
                if i:
                    fraction = i / n
                    self._evaluate(t + i * dt, x1_start + fraction * (x1 - x1_start),
                                   x2_start + fraction * (x2 - x2_start))
                self._euler(dt)
            self._evaluate(t + h, x1, x2)
        except Exception as error:
            self._restore(saved)
            if isinstance(error, FiacError):
                raise
            raise FiacError(f"t = {t + h:.6g} s: numerical failure in the controller step "
                            f"({type(error).__name__}: {error})") from error
        self.time = t + h
        self.x1_held, self.x2_held = x1, x2
        return self.u

    def _states(self) -> tuple:
        """Everything a step changes, for :meth:`_restore` (the lists are replaced, not
        modified, so keeping references is enough)."""
        return (self.s0, self.observer_state, self.r, self.epsv_hat, self.vartheta_hat,
                self.x2f, self.theta_hat, self._activations, self._rates, self._theta_drive,
                self._outputs())

    def _restore(self, saved: tuple) -> None:
        (self.s0, self.observer_state, self.r, self.epsv_hat, self.vartheta_hat, self.x2f,
         self.theta_hat, self._activations, self._rates, self._theta_drive, outputs) = saved
        (self.u, self.u_c, self.x_d, self.b1_lower, self.b1_upper, self.b2_lower,
         self.b2_upper, self.s1, self.s2, self.x2c, self.d1_hat, self.theta_hat_norm) = outputs

    def _outputs(self) -> tuple[float, ...]:
        return (self.u, self.u_c, self.x_d, self.b1_lower, self.b1_upper, self.b2_lower,
                self.b2_upper, self.s1, self.s2, self.x2c, self.d1_hat, self.theta_hat_norm)

    def _euler(self, dt: float) -> None:
        """One explicit Euler step of every controller state with the cached rates."""
        s0_rate, observer_rate, r_rate, epsv_rate, vartheta_rate, x2f_rate = self._rates
        self.s0 += dt * s0_rate
        self.observer_state += dt * observer_rate
        self.r += dt * r_rate
        self.epsv_hat += dt * epsv_rate
        self.vartheta_hat += dt * vartheta_rate
        self.x2f += dt * x2f_rate
        if self.use_rbfnn:
            drive, decay = self._theta_hat_law()
            keep, push = 1.0 + dt * decay, dt * drive  # Θ̂ + dt·(drive·Φ + decay·Θ̂)
            self.theta_hat = [keep * w + push * phi
                              for w, phi in zip(self.theta_hat, self._activations, strict=True)]

    def _theta_hat_law(self) -> tuple[float, float]:
        """Θ̂' = Γ_Θ·Φ·z - Γ_Θ·λ_Θ·Θ̂   (33), as (drive, decay): Θ̂' = drive·Φ + decay·Θ̂."""
        return self.gamma_theta * self._theta_drive, -self.gamma_theta * self.lambda_theta

    def _evaluate(self, t: float, x1: float, x2: float) -> None:
        """Outputs and state rates at time t from the measurement and the current states."""
        band = bands(t)
        lo1, hi1, lo2, hi2 = band.b1_lower, band.b1_upper, band.b2_lower, band.b2_upper
        theta1 = checked_angle(t, "x1", x1, lo1, hi1)
        theta2 = checked_angle(t, "x2", x2, lo2, hi2)
        s1 = math.tan(theta1)  # (12)
        mu1 = mu(s1, lo1, hi1)
        s2 = math.tan(theta2)  # (12)
        mu2 = mu(s2, lo2, hi2)
        gain = self.observer_gain
        d1_hat = disturbance_estimate(self.observer_state, gain, x1) if self.use_observer else 0.0
        # (16) with L1 = L1^x + μ1·x_d' (the x_d' terms cancel)
        x2c = ((-self.k0 * self.s0 - self.k1 * s1) / mu1
               - band_rate_over_mu(x1, lo1, hi1, band.b1_lower_rate, band.b1_upper_rate) - d1_hat)
        s0_rate = s1  # (16): s0 = ∫ s1 dt
        # x2c' - μ2⁻¹·L2 of (31) equals -L2^x/μ2 (the x2c' inside L2 cancels)
        band_term = -band_rate_over_mu(x2, lo2, hi2, band.b2_lower_rate, band.b2_upper_rate)
        if self.formulation == PAPER:
            z = s2
            feedback = -self.k2 * s2
            cross = -mu1 * s1
            x2f_rate = 0.0
        else:
            width = hi2 - lo2
            margin = self.saturation_margin * width
            x2c_sat = min(max(x2c, lo2 + margin), hi2 - margin)
            if self.use_conditional_integration and (x2c - x2c_sat) * s1 < 0.0:
                s0_rate = 0.0  # hold s0 while x2c is clipped and s1 pushes it further out
            x2f = x2c_sat if math.isnan(self.x2f) else self.x2f  # x2f(t0) = x2c_sat(t0)
            x2f_rate = (x2c_sat - x2f) / self.filter_tau  # τ·x2f' = x2c_sat - x2f
            theta_f = checked_angle(t, "x2f", x2f, lo2, hi2)
            z, q = difference_and_slope(theta2, theta_f, x2, x2f, lo2, hi2)  # z2, q
            s2f = math.tan(theta_f)  # (12) of x2f
            mu2f = mu(s2f, lo2, hi2)
            lf = band_rate(x2f, s2f, lo2, hi2, band.b2_lower_rate, band.b2_upper_rate)
            feedback = -self.k2 * z / mu2
            band_term += (mu2f * x2f_rate + lf) / mu2
            cross = -mu1 * s1 * q / mu2
        rho_value = rho(x1, x2)
        if self.use_rbfnn:
            activations = self.network.evaluate(x1, x2, z, self.r)  # (8), (9)
            network_term = sum(map(operator.mul, self.theta_hat, activations))
        else:
            activations = self._activations
            network_term = 0.0
        phi = phi_rho(z, rho_value, self.eps_rho, self.gamma_r) if self.use_phi_rho else 0.0
        tanh_z = math.tanh(z / self.alpha)
        B = self.B_nominal
        u_c = (feedback - nominal_dynamics(x1, x2) - network_term - 0.25 * z - phi
               - self.epsv_hat * tanh_z + band_term + cross) / B  # (31)
        vartheta = self.vartheta_hat
        if self.use_robust_input:
            a = vartheta * B * u_c
            w = z * a
            u = -a * (w / math.hypot(w, self.eps_u))  # (32)
        else:
            u = u_c
        if self.use_u_limits:
            limited = min(max(u, self.u_min), self.u_max)
            if limited != u and self.use_conditional_integration:
                s0_rate = 0.0  # hold s0 while u is at a limit
            u = limited
        theta_hat_norm = math.sqrt(sum(map(operator.mul, self.theta_hat, self.theta_hat)))  # ‖Θ̂‖
        if not math.isfinite(u + u_c + x2c + s1 + z + d1_hat + theta_hat_norm + self.r
                             + self.epsv_hat + vartheta):
            raise FiacError(f"t = {t:.6g} s: the controller's signals are not finite (u = {u!r},"
                            f" u_c = {u_c!r}, x2c = {x2c!r}, r = {self.r!r}, "
                            f"epsv_hat = {self.epsv_hat!r}, vartheta_hat = {vartheta!r})")
        # Nothing raises past this point: the evaluation is committed.
        self._rates = (
            s0_rate,
            observer_state_rate(d1_hat, gain, x2) if self.use_observer else 0.0,  # (17)
            dynamic_signal_rate(self.r, self.gamma0, rho_value),  # (62)
            z * tanh_z - self.lambda_eps * self.epsv_hat,  # (33)
            -self.gamma_vartheta * (z * B * u_c + self.lambda_vartheta * vartheta),  # (33)
            x2f_rate,
        )
        self._activations = activations
        self._theta_drive = z
        if self.formulation == CORRECTED:
            self.x2f = x2f
        self.u, self.u_c = u, u_c
        self.x_d = band.x_d
        self.b1_lower, self.b1_upper, self.b2_lower, self.b2_upper = lo1, hi1, lo2, hi2
        self.s1, self.s2, self.x2c, self.d1_hat = s1, z, x2c, d1_hat
        self.theta_hat_norm = theta_hat_norm

    # -- state ------------------------------------------------------------------------------

    def get_state(self) -> list[float]:
        """The complete state: time, held measurement, scalar states, then the 81 weights."""
        return [self.time, self.x1_held, self.x2_held, self.s0, self.observer_state, self.r,
                self.epsv_hat, self.vartheta_hat, self.x2f, *self.theta_hat]

    def set_state(self, state: list[float]) -> None:
        """Restore a state from :meth:`get_state` (with the parameters in force then).

        The cached rates and the outputs are re-evaluated from it, which reproduces them bit
        for bit.
        """
        values = [float(v) for v in state]
        (self.time, self.x1_held, self.x2_held, self.s0, self.observer_state, self.r,
         self.epsv_hat, self.vartheta_hat, self.x2f) = values[:9]
        self.theta_hat = values[9:]
        self._evaluate(self.time, self.x1_held, self.x2_held)
        self.initialized = True

    def state_rates(self) -> list[float]:
        """d/dt of the states in :meth:`get_state` order without time and held measurement.

        Used by the continuous-time reference. Valid after an evaluation.
        """
        if self.use_rbfnn:
            drive, decay = self._theta_hat_law()
            weights = [drive * phi + decay * w
                       for w, phi in zip(self.theta_hat, self._activations, strict=True)]
        else:
            weights = [0.0] * NODES
        return [*self._rates, *weights]

    def evaluate_at(self, t: float, x1: float, x2: float, states: list[float]) -> float:
        """Set the states, evaluate at (t, x1, x2) and return u; for the continuous reference."""
        (self.s0, self.observer_state, self.r, self.epsv_hat, self.vartheta_hat,
         self.x2f) = states[:6]
        self.theta_hat = list(states[6:])
        self.time, self.x1_held, self.x2_held = t, x1, x2
        self._evaluate(t, x1, x2)
        return self.u


def _check_finite(t: float, x1: float, x2: float) -> None:
    if not math.isfinite(x1):
        raise NonFiniteInput(t, "x1", x1)
    if not math.isfinite(x2):
        raise NonFiniteInput(t, "x2", x2)
