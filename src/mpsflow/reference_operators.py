"""Reference forms of operators the solver computes in a fused or sparse form.

The tests check the solver's forms against these (and ``diagnostics`` evaluates the Laplacian
with ``laplacian_scalar``); the time step calls none of them.

* ``particle_number_density``: Eq. 4 from the pairs (the solver sums it inside
  ``operators.pair_geometry``);
* ``laplacian_velocity``: the viscous term pair by pair (the solver applies the sparse
  operator of ``viscosity.py``), and ``laplacian_scalar`` for a scalar field;
* ``assemble_ppe``: the PPE matrix in CSR form (the solver assembles the ELL form);
* ``explicit_viscous_substeps``: the sub-steps on the padded ELL operator (the solver groups
  the rows by width);
* ``brute_force_pairs``: the O(N^2) neighbour search (the solver uses the cell list).
"""
from __future__ import annotations

import numpy as np
from numba import prange

from .jit import kernel
from .kernels import DUMMY, FLUID
from .ppe import assemble_ppe_ell
from .sparse import ell_to_csr
from .viscosity import (WALLV_ZERO, explicit_viscous_substeps_grouped, wall_image_heights,
                        width_groups)


@kernel(parallel=True)
def particle_number_density(pstart, pend, w, kind, pnd, count):
    """PND of Eq. 4 and the neighbour count with the Eq. 9 weight (fluid and wall particles)."""
    for i in prange(pnd.shape[0]):
        s = 0.0
        for k in range(pstart[i], pend[i]):
            s += w[k]
        pnd[i] = s
        count[i] = pend[i] - pstart[i]


@kernel(inline="always")
def _wall_value(ui, yi, yj, plane, normal, mode, l0):
    """Velocity a wall/dummy particle j shows to fluid particle i in the viscous term.

    'zero' (paper): 0.  'mirror': the antisymmetric image across the wall plane, u_j = -(h_j/h_i) u_i
    with h the distances to the plane (Morris, Fox & Zhu 1997, the paper's ref. [4]); h_i is kept
    >= l0/2 so a particle near the wall cannot make the image blow up.
    """
    if mode == WALLV_ZERO:
        return 0.0
    hj, hi = wall_image_heights(yi, yj, plane, normal, l0)
    return -ui * hj / hi


@kernel(parallel=True)
def laplacian_velocity(pstart, pend, pj, c, y, u, v, kind, plane, normal, wall_mode, l0, lu, lv):
    """Laplacian of the velocity at fluid particles (reference form of the viscous term), with
    the pair weights c of ``operators.laplacian_weights``.  Wall and dummy particles enter with
    the velocity of ``_wall_value``.  The solver uses the equivalent sparse form
    ``viscosity.viscous_operator``.
    """
    for i in prange(u.shape[0]):
        lu[i] = 0.0
        lv[i] = 0.0
        if kind[i] != FLUID:
            continue
        su = 0.0
        sv = 0.0
        for k in range(pstart[i], pend[i]):
            j = pj[k]
            if kind[j] == FLUID:
                uj = u[j]
                vj = v[j]
            else:
                uj = _wall_value(u[i], y[i], y[j], plane[j], normal[j], wall_mode, l0)
                vj = _wall_value(v[i], y[i], y[j], plane[j], normal[j], wall_mode, l0)
            su += (uj - u[i]) * c[k]
            sv += (vj - v[i]) * c[k]
        lu[i] = su
        lv[i] = sv


@kernel(parallel=True)
def laplacian_scalar(pstart, pend, pj, c, phi, kind, out):
    """Laplacian of a scalar at non-dummy particles with the pair weights c of
    ``operators.laplacian_weights`` (computed with with_dummy=False)."""
    for i in prange(phi.shape[0]):
        s = 0.0
        for k in range(pstart[i], pend[i]):
            j = pj[k]
            if kind[j] != DUMMY:
                s += (phi[j] - phi[i]) * c[k]
        out[i] = s


@kernel()
def assemble_ppe(pstart, pend, pj, w, kind, row, nrow, coef, diag_extra):
    """CSR arrays (indptr, indices, data) of the PPE matrix, the diagonal stored first: the
    ``ell_to_csr`` of ``ppe.assemble_ppe_ell``."""
    return ell_to_csr(*assemble_ppe_ell(pstart, pend, pj, w, kind, row, nrow, coef, diag_extra))


@kernel()
def explicit_viscous_substeps(cols, vals, diag, uf, vf, nu, dts, nsub, fx, fy):
    """``viscosity.explicit_viscous_substeps_grouped`` with the operator in padded ELL form
    (cols, vals: ``sparse.csr_to_ell`` of ``viscosity.viscous_operator``'s arrays): every row at the full width, the padding
    adding zeros."""
    m, w = cols.shape
    first = np.arange(m) * w
    count = np.full(m, w, dtype=np.int64)
    groups = width_groups(cols.reshape(-1), vals.reshape(-1), first, count)
    explicit_viscous_substeps_grouped(groups, diag, uf, vf, nu, dts, nsub, fx, fy)


def brute_force_pairs(x, y, Lx, cutoff):
    """O(N^2) reference for tests: the set of (i, j) pairs closer than cutoff."""
    dx = x[None, :] - x[:, None]
    dx = dx - Lx * np.round(dx / Lx)
    dy = y[None, :] - y[:, None]
    close = (dx * dx + dy * dy < cutoff * cutoff) & ~np.eye(len(x), dtype=bool)
    i, j = np.nonzero(close)
    return set(zip(i.tolist(), j.tolist()))
