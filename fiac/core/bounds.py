"""The time-varying state constraints and the desired signal of the simulation study, Eq. (63).

Standard library only: this module is shipped inside the FMUs.
"""

from __future__ import annotations

import math
from typing import NamedTuple


class Bands(NamedTuple):
    """The bands of x1 and x2, the reference x_d, and their time derivatives at one instant."""

    b1_lower: float
    b1_upper: float
    b2_lower: float
    b2_upper: float
    x_d: float
    b1_lower_rate: float
    b1_upper_rate: float
    b2_lower_rate: float
    b2_upper_rate: float
    x_d_rate: float


def bands(t: float) -> Bands:
    """Eq. (63) and its time derivative at time ``t``."""
    e = math.exp(-t)
    return Bands(
        -e - 1.0,  # b1_lower = -e^{-t} - 1   (63)
        5.0 * e + 1.0,  # b1_upper = 5 e^{-t} + 1
        -6.0 * e - 1.0,  # b2_lower = -6 e^{-t} - 1
        2.0 * e + 1.0,  # b2_upper = 2 e^{-t} + 1
        2.0 * e,  # x_d = 2 e^{-t}
        e,
        -5.0 * e,
        6.0 * e,
        -2.0 * e,
        -2.0 * e,
    )
