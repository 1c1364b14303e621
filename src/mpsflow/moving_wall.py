"""Moving walls in the viscous term: the velocity a moving wall's particles carry.

A wall or dummy particle j of a wall moving at U_j (``Layout.wall_u``) shows fluid particle i
the velocity u_j = U_j ('zero': the wall's own velocity) or u_j = U_j - (h_j/h_i)(u_i - U_j)
('mirror': the antisymmetric image about the moving wall, ``viscosity.wall_image_heights``).  The part
of u_j that U_j gives does not depend on the fluid's velocity, so the viscous term of i is the
operator of a wall at rest (``viscosity.viscous_operator``) plus the source

    s_i = sum_j c_ij U_j f_ij,   f = 1 ('zero') or 1 + h_j/h_i ('mirror'),

over the wall/dummy neighbours j, with the Laplacian's pair weights c_ij.  Positions do not move
within the viscous stage, so s is built once per step; ``Simulation`` adds h nu s after each
explicit sub-step of length h (exactly the sub-step with the moving wall's velocity in the sum)
or dt nu s to the implicit solve's right-hand side.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from . import operators
from .jit import kernel
from .kernels import FLUID
from .viscosity import WALLV_ZERO, wall_image_heights


@kernel(parallel=True)
def wall_source(pstart, pend, pj, c, y, kind, plane, normal, wall_u, wall_mode, l0):
    """s_i of the module docstring at every particle (0 off the fluid); pairs and weights of
    ``operators.active_pairs`` / ``operators.laplacian_weights`` (dummy neighbours included)."""
    n = kind.shape[0]
    s = np.zeros(n)
    for i in prange(n):
        if kind[i] != FLUID:
            continue
        acc = 0.0
        for k in range(pstart[i], pend[i]):
            j = pj[k]
            if kind[j] != FLUID and wall_u[j] != 0.0:
                f = 1.0
                if wall_mode != WALLV_ZERO:
                    hj, hi = wall_image_heights(y[i], y[j], plane[j], normal[j], l0)
                    f = 1.0 + hj / hi
                acc += c[k] * wall_u[j] * f
        s[i] = acc
    return s


@kernel()
def source_at(x, y, kind, plane, normal, start, nbr, re, Lx, lap_coef, lap_mode, wall_mode, l0,
              surface, wall_u):
    """``wall_source`` at the current positions with the viscous term's Laplacian."""
    pairs = operators.active_pairs(x, y, kind, start, nbr, re, Lx)
    c = operators.laplacian_weights(pairs, kind, surface, re, lap_coef, lap_mode, l0, True)
    ps, pe, pj, dx, dy, r, w, f = pairs
    return wall_source(ps, pe, pj, c, y, kind, plane, normal, wall_u, wall_mode, l0)


@kernel(parallel=True)
def add_source(u, s, scale):
    """u += scale * s."""
    for i in prange(u.shape[0]):
        u[i] += scale * s[i]
