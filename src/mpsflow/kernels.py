"""MPS weight functions (paper Eqs. 3 and 9) and the lattice constants n0, lambda (Eqs. 4, 7)."""
from __future__ import annotations

import math

import numpy as np

from .jit import kernel

FLUID, WALL, DUMMY = 0, 1, 2  # particle kinds (§2.2.1: wall layer + two dummy layers)


@kernel(inline="always")
def weight(r, re):
    """Kernel of Eq. 3: w = re/r - 1 for 0 < r < re, else 0."""
    if r >= re or r <= 0.0:
        return 0.0
    return re / r - 1.0


@kernel(inline="always")
def weight_count(r, re):
    """Step kernel of Eq. 9 (Tanaka & Masunaga): 1 for 0 < r < re, else 0."""
    if r >= re or r <= 0.0:
        return 0.0
    return 1.0


@kernel(inline="always")
def weight_hl(r, re):
    """Radial function of the Khayyer & Gotoh (2010) higher-order Laplacian in 2D.

    For w = re/r - 1: d2w/dr2 - (1/r) dw/dr = 3 re / r^3 (r < re).
    """
    if r >= re or r <= 0.0:
        return 0.0
    return 3.0 * re / (r * r * r)


def lattice_offsets(re_factor: float, dim: int = 2):
    """Offsets (in units of l0) of the neighbours of a particle of a full square lattice."""
    m = int(math.ceil(re_factor))
    rng = np.arange(-m, m + 1)
    if dim == 2:
        gx, gy = np.meshgrid(rng, rng, indexing="ij")
        off = np.stack([gx.ravel(), gy.ravel()], axis=1).astype(float)
    else:
        raise ValueError(f"dim={dim!r}: only 2D is implemented")
    r = np.hypot(off[:, 0], off[:, 1])
    keep = (r > 0) & (r < re_factor)
    return off[keep]


class LatticeConstants:
    """Reference values of a full-support square lattice (paper Eqs. 4 and 7).

    n0       particle number density pnd^0 (Eq. 4)
    lam      lambda of the Laplacian (Eq. 7), in m^2
    count0   neighbour count N0 with the Eq. 9 weight (free-surface criterion)
    hl_coef  normalisation of the higher-order Laplacian, calibrated on the lattice so that it is
             exact for quadratic fields like Eq. 6 (the continuum 1/n0 of Khayyer & Gotoh is not)
    """

    def __init__(self, l0: float, re_factor: float = 2.1, dim: int = 2):
        self.l0, self.re_factor, self.dim = l0, re_factor, dim
        self.re = re_factor * l0
        off = lattice_offsets(re_factor, dim) * l0
        r = np.hypot(off[:, 0], off[:, 1])
        w = self.re / r - 1.0
        self.n0 = float(w.sum())
        self.lam = float((r**2 * w).sum() / w.sum())
        self.count0 = int(len(r))
        self.hl_coef = float(2 * dim / (r**2 * 3.0 * self.re / r**3).sum())

    @property
    def laplacian_coef(self):
        """2d / (n0 lambda), the prefactor of Eq. 6."""
        return 2 * self.dim / (self.n0 * self.lam)

    @property
    def gradient_coef(self):
        """d / n0, the prefactor of the gradient (Eq. 5) and of the divergence."""
        return self.dim / self.n0

    def viscous_coef(self, laplacian: str):
        """The prefactor of ``Scheme.laplacian`` = ``laplacian`` in the viscous term: ``hl_coef``
        for 'khayyer_gotoh', else that of Eq. 6 (the least-squares weights fall back to Eq. 6)."""
        return self.hl_coef if laplacian == "khayyer_gotoh" else self.laplacian_coef

    def as_dict(self):
        return {"n0": self.n0, "lambda": self.lam, "count0": self.count0, "re": self.re}
