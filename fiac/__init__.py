"""fiac: the full-state-constrained intelligent adaptive controller (FIAC) of the paper.

The core modules (parameters, bounds, transformation, observer, rbfnn, dynamic_signal,
controller, plant, disturbances) use the Python standard library only: they are shipped inside
the FMUs. The simulators, the co-simulation master and the command line use numpy and fmpy.
"""

__version__ = "0.1.0"
