"""Transient series solutions of the paper's two benchmark flows (Eqs. 10 and 11).

The paper prints both equations with the sign of each term flipped (a positive force would give
a negative velocity).  The functions here solve, for a fluid starting from rest,

    dv/dt = nu d2v/dy2 + F,   v(y, 0) = 0,

with v(0) = v(L) = 0 (Poiseuille, Eq. 10) or v(0) = 0, dv/dy(L) = 0 (falling film, Eq. 11), so
that v > 0 for F > 0.  The film of thickness L is half of a channel of width 2L, which is how
Eq. 11 follows from Eq. 10.

For nu t / L^2 >= 1e-3 the Fourier series is summed until its terms fall below exp(-60) of the
first; for earlier times, where the series converges slowly, the exact short-time form (two
independent Stokes layers, each ``4 F t i2erfc(eta)``) is used.  Both are accurate to better than
1e-10 of the local velocity; ``tests/test_analytic.py`` checks the two against each other.
"""
from __future__ import annotations

import numpy as np
from scipy.special import erfcx

_SHORT_TIME = 1e-3  # nu t / L^2 below which the Stokes-layer form is used


def _i2erfc(x):
    """Second repeated integral of erfc, written with erfcx to avoid under/overflow."""
    x = np.asarray(x, dtype=float)
    return 0.25 * np.exp(-x * x) * ((1.0 + 2.0 * x * x) * erfcx(x) - 2.0 * x / np.sqrt(np.pi))


def _check(F, nu, L):
    if not (np.isfinite(nu) and nu > 0):
        raise ValueError(f"nu must be a positive number, got {nu!r}")
    if not (np.isfinite(L) and L > 0):
        raise ValueError(f"L must be a positive number, got {L!r}")
    if not np.isfinite(F):
        raise ValueError(f"F must be finite, got {F!r}")


def poiseuille(y, t, F, nu, L):
    """Start-up Poiseuille flow between plates at y = 0 and y = L (paper Eq. 10, sign-corrected).

    ``y`` (m) and ``t`` (s) broadcast against each other; returns v_x in m/s.
    """
    _check(F, nu, L)
    y, t = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(t, dtype=float))
    if np.any(t < 0):
        raise ValueError("t must be >= 0")
    out = np.zeros(y.shape)
    tau = nu * t / (L * L)
    short = (tau < _SHORT_TIME) & (t > 0)
    if np.any(short):
        ts, ys = t[short], y[short]
        s = 2.0 * np.sqrt(nu * ts)
        out[short] = F * ts * (1.0 - 4.0 * _i2erfc(ys / s) - 4.0 * _i2erfc((L - ys) / s))
    long_ = tau >= _SHORT_TIME
    if np.any(long_):
        tl, yl = t[long_], y[long_]
        kmax = int(np.ceil(np.sqrt(60.0 / (np.pi**2 * tau[long_].min()))))
        k = np.arange(1, kmax + 2, 2, dtype=float)  # odd wave numbers 2n+1
        steady = F / (2.0 * nu) * yl * (L - yl)
        coef = 4.0 * F * L * L / (nu * np.pi**3 * k**3)
        terms = coef * np.sin(np.pi * yl[..., None] * k / L) * np.exp(
            -(k**2) * np.pi**2 * nu * tl[..., None] / (L * L)
        )
        out[long_] = steady - terms.sum(axis=-1)
    return out


def falling_film(y, t, F, nu, L):
    """Start-up falling film of thickness L on a plate at y = 0 (paper Eq. 11, sign-corrected).

    No slip at y = 0, no shear at the free surface y = L; identical to half a channel of width 2L.
    """
    return poiseuille(y, t, F, nu, 2.0 * L)


def steady_max(case: str, F, nu, L):
    """Maximum steady velocity of ``case`` (``Case.steady_max``): F L^2 / (8 nu) in the
    channel, F L^2 / (2 nu) at the film surface."""
    from .cases import get

    fn = get(case).steady_max
    if fn is None:
        raise ValueError(f"case {case!r} has no steady maximum")
    return fn(F, nu, L)
