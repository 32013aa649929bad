"""FMI 2.0 co-simulation FMU of the plant of the FIAC paper: input u; outputs x1, x2, zeta.

A thin wrapper: the dynamics are :class:`fiac.core.plant.FIACPlant`; the FMI variables, error
handling and FMU state come from :mod:`fiac_fmi`. Only one class is defined here (the
pythonfmu loader picks the Fmi2Slave subclass of this module).
"""

from __future__ import annotations

import fiac_fmi

import fiac.core.plant
from fiac.core.parameters import PLANT


class FIACPlant(fiac_fmi.FiacSlave):
    """The plant FMU: x1, x2, zeta integrated over each step with u held."""

    description = ("Plant of the FIAC paper (Eqs. 1, 58-61) with the disturbances of "
                   "Table 2: input u; outputs x1, x2, zeta")
    fmu = PLANT
    direct_feedthrough = False

    @staticmethod
    def _make_core(values: dict[str, object]) -> fiac.core.plant.FIACPlant:
        """The plant core for the resolved parameter ``values``."""
        return fiac.core.plant.FIACPlant(values)
