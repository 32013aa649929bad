"""The nonlinear error transformation, Eq. (12), with its derivatives μ and L (15), (19).

The paper writes s_i with the error e_i and the error bounds (11). The reference (or the
virtual control) cancels between numerator and denominator, so

    s_i = tan( π/2 · (2 x_i - b̄_i - b̲_i) / (b̄_i - b̲_i) )

depends only on the state and its own band. Every function here takes the state value ``v``
and the band (lower, upper) with their rates. Standard library only (shipped inside the FMUs).
"""

from __future__ import annotations

import math

from .errors import ConstraintViolation

HALF_PI = 0.5 * math.pi


def angle(v: float, lower: float, upper: float) -> float:
    """The argument of tan in (12); inside the band it lies in (-π/2, π/2)."""
    return HALF_PI * (2.0 * v - upper - lower) / (upper - lower)


def checked_angle(time: float, state: str, v: float, lower: float, upper: float) -> float:
    """The angle of (12), or ConstraintViolation when ``v`` is at or beyond its band.

    tan past ±π/2 wraps round and flips sign silently, so this is checked at every use.
    """
    theta = angle(v, lower, upper)
    if not -HALF_PI < theta < HALF_PI or not lower < v < upper:
        raise ConstraintViolation(time, state, v, lower, upper)
    return theta


def mu(s: float, lower: float, upper: float) -> float:
    """μ = ∂s/∂v = (1 + s²)·π / (b̄ - b̲)   (∂s_i/∂e_i of (15), (19))."""
    return (1.0 + s * s) * math.pi / (upper - lower)


def band_rate_over_mu(v: float, lower: float, upper: float, lower_rate: float,
                      upper_rate: float) -> float:
    """L^x/μ in its bounded form: ((b̲ - v)·b̄' + (v - b̄)·b̲') / (b̄ - b̲).

    L^x = ∂s/∂b̄ · b̄' + ∂s/∂b̲ · b̲' is the part of ṡ due to the moving band (15), (19). The
    quotient L^x/μ stays bounded near the band where L^x and μ both grow like s².
    """
    return ((lower - v) * upper_rate + (v - upper) * lower_rate) / (upper - lower)


def band_rate(v: float, s: float, lower: float, upper: float, lower_rate: float,
              upper_rate: float) -> float:
    """L^x = μ · (L^x/μ)."""
    return mu(s, lower, upper) * band_rate_over_mu(v, lower, upper, lower_rate, upper_rate)


def difference_and_slope(theta_a: float, theta_b: float, a: float, b: float, lower: float,
                         upper: float) -> tuple[float, float]:
    """z = T(a) - T(b) and q = (a - b)/z, both without cancellation.

    tan θa - tan θb = sin(θa - θb)/(cos θa cos θb) with θa - θb = k (a - b), k = π/(b̄ - b̲).
    Hence q = cos θa cos θb / k · (k Δ / sin(k Δ)); at a = b, z = 0 exactly and q takes its
    limit 1/μ(a) = cos²θa / k. Used by the corrected formulation.
    """
    k = math.pi / (upper - lower)
    cos_product = math.cos(theta_a) * math.cos(theta_b)
    y = k * (a - b)
    sin_y = math.sin(y)
    z = sin_y / cos_product
    ratio = 1.0 if y == 0.0 else y / sin_y
    return z, cos_product / k * ratio
