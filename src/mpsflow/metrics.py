"""Error measures between a simulated and an analytic velocity profile, and the delta-nu fit.

All functions are pure (no I/O, no global state) and work on plain numpy arrays.

Definitions (also in ``docs/pipeline.md``):

``nrmse_pct``
    100 * sqrt(mean_i (v_sim_i - v_exact_i)^2) / max_i v_exact_i over the fluid layers i: the
    root-mean-square error normalised by the analytic maximum, in percent.  The paper calls its
    measure a "mean squared error" in percent without stating the normalisation; this is ours.
``rel_l2_pct``
    100 * sqrt(mean_i (v_sim_i - v_exact_i)^2) / sqrt(mean_i v_exact_i^2): the relative L2
    error in percent.  A profile that is uniformly a% too slow or fast reads a% (``nrmse_pct``
    reads less: a% times RMS(v_exact) / max(v_exact), 0.73 a% for a parabola).
``mse``
    mean_i (v_sim_i - v_exact_i)^2 in m2/s2 (unnormalised).
``mse_max2_pct``
    100 * mean_i (v_sim_i - v_exact_i)^2 / max_i v_exact_i^2: the mean squared error
    normalised by the squared analytic maximum, in percent (``nrmse_pct`` squared, over 100).
``fit_delta_nu``
    The viscosity nu_fit = nu + delta_nu for which the series solution (same y, t, F, L)
    fits the simulated profile best in least squares (paper §4.1), found by a bounded scalar
    minimisation over log(nu_fit) (``scipy.optimize.minimize_scalar(method='bounded')``).  A fit
    whose optimum lies on a bound is flagged (``at_bound``), not hidden.
``fit_order``
    The convergence order p of error ~ C dx^p, a least-squares line in log-log.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import minimize_scalar



def _pair(v_sim, v_exact):
    a = np.asarray(v_sim, dtype=float)
    b = np.asarray(v_exact, dtype=float)
    a, b = np.broadcast_arrays(a, b)
    ok = np.isfinite(a) & np.isfinite(b)
    return a[ok], b[ok]


def mse(v_sim, v_exact) -> float:
    """Mean squared difference (m2/s2) over the points where both profiles are finite.

    Returns NaN when no point is finite.
    """
    a, b = _pair(v_sim, v_exact)
    if a.size == 0:
        return float("nan")
    return float(np.mean((a - b) ** 2))


def nrmse_pct(v_sim, v_exact) -> float:
    """Normalised RMS error in percent: ``100 * RMS(v_sim - v_exact) / max(v_exact)``.

    Points where either profile is NaN (empty layers) are ignored.  Returns NaN when no point is
    finite or the analytic maximum is not positive.  ``nrmse_pct(v, v) == 0``.
    """
    a, b = _pair(v_sim, v_exact)
    if a.size == 0:
        return float("nan")
    vmax = float(np.max(b))
    if not vmax > 0:
        return float("nan")
    return float(100.0 * np.sqrt(np.mean((a - b) ** 2)) / vmax)


def rel_l2_pct(v_sim, v_exact) -> float:
    """Relative L2 error in percent: ``100 * RMS(v_sim - v_exact) / RMS(v_exact)``.

    Points where either profile is NaN are ignored; NaN when none is finite or the analytic
    profile is zero everywhere.
    """
    a, b = _pair(v_sim, v_exact)
    if a.size == 0:
        return float("nan")
    ref = float(np.sqrt(np.mean(b ** 2)))
    if not ref > 0:
        return float("nan")
    return float(100.0 * np.sqrt(np.mean((a - b) ** 2)) / ref)


def mse_max2_pct(v_sim, v_exact) -> float:
    """Mean squared error over the squared analytic maximum, in percent:
    ``100 * mean((v_sim - v_exact)^2) / max(v_exact)^2`` (``nrmse_pct`` squared over 100);
    NaN as :func:`nrmse_pct`."""
    return nrmse_pct(v_sim, v_exact) ** 2 / 100.0


#: The error measures of a profile comparison, by the name they carry in the summary:
#: (function, units, long name).  ``error_pct`` (the normalised RMS error) is the headline.
ERROR_MEASURES = {
    "error_pct": (nrmse_pct, "%",
                  "normalised RMS velocity error: 100 RMS(v_sim - v_exact) / max(v_exact)"),
    "rel_l2_pct": (rel_l2_pct, "%",
                   "relative L2 velocity error: 100 RMS(v_sim - v_exact) / RMS(v_exact)"),
    "mse_max2_pct": (mse_max2_pct, "%",
                     "mean squared velocity error over the squared maximum: "
                     "100 mean((v_sim - v_exact)^2) / max(v_exact)^2"),
    "mse": (mse, "m2 s-2", "mean squared velocity error over the fluid layers: "
            "mean((v_sim - v_exact)^2)"),
}


@dataclass(frozen=True)
class DeltaNuFit:
    """Result of :func:`fit_delta_nu`.

    nu_fit        best-fitting viscosity (m2/s)
    delta_nu      nu_fit - nu (m2/s); > 0 means the simulation behaves more viscous than nu
    delta_nu_rel  delta_nu / nu (dimensionless)
    at_bound      True when the optimum lies on (within ``bound_tol`` of) a search bound: the
                  true optimum may lie outside, the number is then a limit, not a fit
    rms           RMS residual of the best fit (m/s)
    success       optimiser status
    """

    nu_fit: float
    delta_nu: float
    delta_nu_rel: float
    at_bound: bool
    rms: float
    success: bool


def fit_delta_nu(
    y,
    v_sim,
    t,
    F: float,
    nu: float,
    L: float,
    case: str = "poiseuille",
    bounds: tuple[float, float] = (0.02, 50.0),
    xatol: float = 1e-9,
    bound_tol: float = 1e-4,
    solution: Callable | None = None,
) -> DeltaNuFit:
    """Fit nu + delta_nu so that the series solution best matches ``v_sim`` in least squares.

    Parameters
    ----------
    y : array (m)
        Heights of the profile points; ``y`` and ``v_sim`` have the same shape.
    v_sim : array (m/s)
        Simulated velocities; NaN points are ignored.
    t : float or array (s)
        Comparison time.  An array broadcasting against ``y`` (for example shape (nt, 1) with
        ``y`` of shape (nt, ny)) fits a *time-averaged* profile: the model is then the mean over
        the first axis of the series solution, and ``v_sim`` is the 1-D mean profile (ny,).
    F, nu, L : float
        Body force along the flow (m/s2), nominal viscosity (m2/s), channel width / film
        thickness (m) used in the series solution.
    case : a name of ``mpsflow.cases`` with a series solution ('poiseuille', 'falling_film')
        Selects the series solution (``Case.solution``; ignored if ``solution`` is given).
    bounds : (lo, hi)
        Search interval for nu_fit as multiples of ``nu``.
    xatol : float
        Absolute tolerance on log(nu_fit) (so a relative tolerance on nu_fit).
    bound_tol : float
        An optimum within this distance of a bound in log(nu_fit) is flagged ``at_bound``.
    solution : callable, optional
        ``solution(y, t, F, nu, L)``; defaults to ``mpsflow.cases.get(case).solution``.
    """
    if solution is None:
        from .cases import get

        solution = get(case).solution
    sol = solution
    lo, hi = bounds
    if not (0 < lo < 1 < hi):
        raise ValueError(f"bounds must satisfy 0 < lo < 1 < hi, got {bounds!r}")
    y = np.asarray(y, dtype=float)
    v = np.asarray(v_sim, dtype=float)
    t = np.asarray(t, dtype=float)
    averaged = t.ndim > 0 and t.size > 1
    ok = np.isfinite(v)
    if not averaged:
        ok &= np.isfinite(y)
    if not np.any(ok):
        nan = float("nan")
        return DeltaNuFit(nan, nan, nan, False, nan, False)

    def model(nu_trial):
        m = sol(y, t, F, nu_trial, L)
        if averaged:
            m = np.mean(m, axis=0)
        return m

    def objective(log_nu):
        r = model(np.exp(log_nu)) - v
        return float(np.mean(r[ok] ** 2))

    a, b = np.log(nu * lo), np.log(nu * hi)
    res = minimize_scalar(objective, bounds=(a, b), method="bounded",
                          options={"xatol": xatol, "maxiter": 500})
    x = float(res.x)
    at_bound = bool(x - a < bound_tol or b - x < bound_tol)
    nu_fit = float(np.exp(x))
    return DeltaNuFit(
        nu_fit=nu_fit,
        delta_nu=nu_fit - nu,
        delta_nu_rel=(nu_fit - nu) / nu,
        at_bound=at_bound,
        rms=float(np.sqrt(res.fun)),
        success=bool(res.success),
    )


def fit_order(spacing, error) -> tuple[float, float]:
    """Convergence order: least-squares fit of ``log(error) = log(C) + p log(spacing)``.

    Uses the points where both are finite and positive; returns ``(p, C)``, or ``(nan, nan)``
    with fewer than two such points.  A positive p means the error falls as the spacing does.
    """
    s = np.asarray(spacing, dtype=float)
    e = np.asarray(error, dtype=float)
    ok = np.isfinite(s) & np.isfinite(e) & (s > 0) & (e > 0)
    if np.count_nonzero(ok) < 2 or np.unique(s[ok]).size < 2:
        return float("nan"), float("nan")
    p, logc = np.polyfit(np.log(s[ok]), np.log(e[ok]), 1)
    return float(p), float(np.exp(logc))
