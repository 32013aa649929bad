"""The BIAS-RBFNN, Eqs. (8)-(9): 81 Gaussian nodes on the grid {-1, 0, 1}^4, plus a bias.

    S_j(Z) = exp(-|Z - c_j|² / σ²),    Φ_j(Z) = S_j(Z) + b

The Gaussian factors over the four inputs, so the 81 activations cost 12 exponentials and
81 products. Node j has centre (c[a], c[b], c[c], c[d]) with j = 27a + 9b + 3c + d.
Standard library only (shipped inside the FMUs).
"""

from __future__ import annotations

import itertools
import math

#: Node positions of each input channel (Section 4).
NODE_POSITIONS = (-1.0, 0.0, 1.0)
INPUTS = 4
NODES = len(NODE_POSITIONS) ** INPUTS

#: The 81 centres c_j, in the order of the activations.
CENTRES: tuple[tuple[float, ...], ...] = tuple(itertools.product(NODE_POSITIONS, repeat=INPUTS))


class BiasRBFNN:
    """Evaluates the activations Φ(Z) into a preallocated list (no per-call allocation)."""

    __slots__ = ("activations", "bias", "inverse_width_squared")

    def __init__(self, width: float, bias: float) -> None:
        self.inverse_width_squared = 1.0 / (width * width)
        self.bias = bias
        self.activations = [0.0] * NODES

    def evaluate(self, z1: float, z2: float, z3: float, z4: float) -> list[float]:
        """Φ(Z) for Z = (z1, z2, z3, z4): fills and returns :attr:`activations`   (8), (9)."""
        k = self.inverse_width_squared
        b = self.bias
        exp = math.exp
        g1 = [exp(-k * (z1 - c) * (z1 - c)) for c in NODE_POSITIONS]
        g2 = [exp(-k * (z2 - c) * (z2 - c)) for c in NODE_POSITIONS]
        g3 = [exp(-k * (z3 - c) * (z3 - c)) for c in NODE_POSITIONS]
        g4 = [exp(-k * (z4 - c) * (z4 - c)) for c in NODE_POSITIONS]
        pair12 = [a * c for a in g1 for c in g2]
        pair34 = [a * c for a in g3 for c in g4]
        out = self.activations
        j = 0
        for p in pair12:
            for q in pair34:
                out[j] = p * q + b
                j += 1
        return out
