"""The dynamic signal r, Eqs. (20)/(62), and the term φ_ρ it feeds into the control, Eq. (51).

Standard library only (shipped inside the FMUs).
"""

from __future__ import annotations

import math


def rho(x1: float, x2: float) -> float:
    """ρ(x1, x2) = x1² + x2²   (Assumption 3)."""
    return x1 * x1 + x2 * x2


def dynamic_signal_rate(r: float, gamma0: float, rho_value: float) -> float:
    """ṙ = -γ0·r + ρ   (20), (62)."""
    return rho_value - gamma0 * r


def phi_rho(s: float, rho_value: float, eps_rho: float, gamma_r: float) -> float:
    """φ_ρ = 16·ρ·tanh²(s/ε_ρ) / (Γ_r·s)   (51), scalar form.

    Written as 16ρ/(Γ_r ε_ρ) · tanh(y) · tanh(y)/y with y = s/ε_ρ, so that s = 0 gives the
    limit 0 without dividing 0 by 0.
    """
    y = s / eps_rho
    if y == 0.0:
        return 0.0
    t = math.tanh(y)
    return 16.0 * rho_value / (gamma_r * eps_rho) * t * (t / y)
