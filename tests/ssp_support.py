"""Helpers of test_ssp.py and test_libcosim.py: package variants and the Jacobi loop on the
cores (no FMI) that fmpy's and libcosim's masters run."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from fiac.core.controller import FIACController
from fiac.core.parameters import BY_NAME
from fiac.core.plant import FIACPlant


def variant(ssp: Path, path: Path, **replacements: tuple[str, str]) -> Path:
    """A copy of the package at ``path`` with ``old`` replaced by ``new`` in the named entries
    (``entry=(old, new)``; in an entry's name "/" is written "__" and "." "_")."""
    with zipfile.ZipFile(ssp) as source, zipfile.ZipFile(path, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            key = item.filename.replace("/", "__").replace(".", "_")
            if key in replacements:
                old, new = replacements[key]
                assert old.encode() in data, (item.filename, old)
                data = data.replace(old.encode(), new.encode())
            target.writestr(item, data)
    return path


def jacobi(steps: int, step_size: float, case: int, *, zero_start: bool,
           ) -> np.ndarray:
    """The loop on the cores (no FMI) in the Jacobi order: both step from the values of the
    previous communication point. ``zero_start``: as fmpy, the first step gets u = 0 and
    x = (0, 0), the controller is initialised with its inputs' start values and the time is
    accumulated step by step. Rows (x1, x2, u) at the end of each step."""
    plant = FIACPlant({"disturbance_case": case})
    controller = FIACController()
    plant.initialize(0.0)
    if zero_start:
        u = controller.initialize(0.0, BY_NAME["x1_start"].default, BY_NAME["x2_start"].default)
        u, x = 0.0, (0.0, 0.0)
    else:
        u = controller.initialize(0.0, plant.x1, plant.x2)
        x = (plant.x1, plant.x2)
    rows, t = [], 0.0
    for k in range(steps):
        if not zero_start:
            t = k * step_size
        plant.step(t, step_size, u)
        u = controller.step(t, step_size, *x)
        x = (plant.x1, plant.x2)
        rows.append((plant.x1, plant.x2, u))
        if zero_start:
            t += step_size
    return np.array(rows)
