"""Boundary conditions (paper §2.2): free-surface detection and the periodic wrap."""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import kernel
from .kernels import DUMMY


@kernel(parallel=True)
def free_surface(pnd, count, kind, n0, count0, beta_pnd, beta_count, surface):
    """Mixed free-surface criterion (§2.2.2, Lee et al. 2010): a fluid or wall particle is on the
    surface only if BOTH pnd < beta_pnd * n0 (Eq. 8, Koshizuka & Oka) AND its neighbour count with
    the Eq. 9 weight is < beta_count * N0 (Tanaka & Masunaga).  Surface particles get P = 0."""
    for i in prange(pnd.shape[0]):
        surface[i] = (kind[i] != DUMMY and pnd[i] < beta_pnd * n0
                      and count[i] < beta_count * count0)


@kernel()
def wrap_periodic(x, Lx):
    """Re-enter particles that left [0, Lx) on the opposite side (§2.2.3, Fig. 2a)."""
    for i in range(x.shape[0]):
        if x[i] >= Lx:
            x[i] -= Lx * np.floor(x[i] / Lx)
        elif x[i] < 0.0:
            x[i] -= Lx * np.floor(x[i] / Lx)
            if x[i] >= Lx:
                x[i] = 0.0
