"""FMI 2.0 co-simulation FMU of the FIAC controller: inputs x1, x2; output u and monitoring.

A thin wrapper: the control law is :class:`fiac.core.controller.FIACController`; the FMI variables,
error handling and FMU state come from :mod:`fiac_fmi`. Only one class is defined here (the
pythonfmu loader picks the Fmi2Slave subclass of this module).
"""

from __future__ import annotations

import fiac_fmi

import fiac.core.controller
from fiac.core.parameters import CONTROLLER


class FIACController(fiac_fmi.FiacSlave):
    """The controller FMU: u(t) from the measured x1(t), x2(t)."""

    description = ("Full-state-constrained intelligent adaptive controller (FIAC): "
                   "inputs x1, x2; output the control u and monitoring signals")
    fmu = CONTROLLER
    direct_feedthrough = True

    @staticmethod
    def _make_core(values: dict[str, object]) -> fiac.core.controller.FIACController:
        """The controller core for the resolved parameter ``values``."""
        return fiac.core.controller.FIACController(values)
