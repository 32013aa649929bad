"""The disturbance observer for the mismatched disturbance d1, Eq. (17).

    d̂1 = α_d1 + L·x1,    α̇_d1 = -L·d̂1 - L·x2

so that d̂1' = -L·(d̂1 - d1): the estimate follows d1 with time constant 1/L.
Standard library only (shipped inside the FMUs).
"""

from __future__ import annotations


def disturbance_estimate(observer_state: float, gain: float, x1: float) -> float:
    """d̂1 = α_d1 + L·x1   (17)."""
    return observer_state + gain * x1


def observer_state_rate(estimate: float, gain: float, x2: float) -> float:
    """α̇_d1 = -L·d̂1 - L·x2   (17)."""
    return -gain * (estimate + x2)


def initial_observer_state(gain: float, x1: float) -> float:
    """α_d1(0) such that d̂1(0) = 0."""
    return -gain * x1
