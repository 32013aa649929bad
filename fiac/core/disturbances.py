"""The disturbance cases of the simulation study, Table 2, and custom amplitudes.

    d1(t) = A1·sin(ω1 t),   d2(t) = A2·sin(ω2 t),   Δf(x1, x2) = A3·sin(0.2 x1 + 0.1 x2)

Standard library only (shipped inside the FMUs).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

from .errors import ParameterError


class Disturbance(NamedTuple):
    """Amplitudes and angular frequencies of d1, d2 and the amplitude of Δf."""

    d1_amplitude: float
    d1_frequency: float
    d2_amplitude: float
    d2_frequency: float
    df_amplitude: float

    def d1(self, t: float) -> float:
        """Mismatched disturbance d1(t)   (59), Table 2."""
        return self.d1_amplitude * math.sin(self.d1_frequency * t)

    def d2(self, t: float) -> float:
        """Matched disturbance d2(t)   (59), Table 2."""
        return self.d2_amplitude * math.sin(self.d2_frequency * t)

    def delta_f(self, x1: float, x2: float) -> float:
        """Model uncertainty Δf(x1, x2)   (58), Table 2."""
        return self.df_amplitude * math.sin(0.2 * x1 + 0.1 * x2)


#: Table 2 of the paper: the three cases.
TABLE_2: dict[int, Disturbance] = {
    1: Disturbance(0.1, 0.1, 0.2, 0.2, 0.1),
    2: Disturbance(0.5, 0.1, 1.0, 0.2, 0.5),
    3: Disturbance(1.0, 0.1, 2.0, 0.2, 1.0),
}

CUSTOM = 0


def ignored_settings(case: int, values: Mapping[str, float],
                     defaults: Mapping[str, float]) -> list[str]:
    """The custom amplitude and frequency parameters that differ from their ``defaults``
    although ``case`` (1-3) selects Table 2, which then ignores them (only case 0 uses them)."""
    if case == CUSTOM:
        return []
    return [name for name in Disturbance._fields if values[name] != defaults[name]]


def disturbance_for(case: int, values: Mapping[str, float]) -> Disturbance:
    """The disturbance of a case: Table 2 for 1-3, the amplitude/frequency values for 0."""
    if case == CUSTOM:
        return Disturbance(*(float(values[name]) for name in Disturbance._fields))
    if case in TABLE_2:
        return TABLE_2[case]
    raise ParameterError("disturbance_case", case, "{0, 1, 2, 3}")
