"""The core of fiac: what an FMU carries (parameters, bounds and error transformation, observer,
BIAS-RBFNN, dynamic signal, controller, plant, disturbance cases, errors).

Standard library only, and only relative imports inside the package, so that ``build_fmu.py``
can copy this folder whole into an FMU under a name of its own.
"""

__version__ = "0.1.0"
