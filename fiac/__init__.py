"""fiac: the full-state-constrained intelligent adaptive controller (FIAC) of the paper.

:mod:`fiac.core` is what the FMUs carry (standard library only). The simulators, the
co-simulation masters and the command line around it use numpy and fmpy.
"""

from fiac.core import __version__

__all__ = ["__version__"]
