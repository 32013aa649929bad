"""The substeps of a communication step, shared by the controller and the plant.

Both cores integrate a communication step of length h on n equal substeps no longer than
their ``controller_step_max`` or ``plant_step_max``. A step that would need more than
:data:`MAX_SUBSTEPS` of them is refused rather than left to run for hours.

Standard library only (shipped inside the FMUs).
"""

from __future__ import annotations

import math

from .errors import FiacError

#: The most substeps one communication step may take (about 20 s of the Python core, 0.4 s
#: of the C core).
MAX_SUBSTEPS = 1_000_000


def substep_count(h: float, step_max: float) -> int:
    """n = max(1, ⌈h/step_max - 1e-9⌉), the 1e-9 keeping h = k·step_max at k substeps.

    Raises FiacError when h/step_max is not a number or n would exceed MAX_SUBSTEPS.
    """
    ratio = h / step_max - 1e-9
    if ratio <= 1.0:
        return 1
    if ratio <= MAX_SUBSTEPS:
        return math.ceil(ratio)
    raise FiacError(f"cannot divide a step of {h:g} s into substeps of at most {step_max:g} s "
                    f"(more than {MAX_SUBSTEPS} substeps)")
