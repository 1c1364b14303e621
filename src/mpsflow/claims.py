"""The paper's claims (Motezuki & Cheng §4-5) as computed criteria over a summary.

Each :class:`Claim` quotes the paper, names the cells of the summary it rests on and tests them
with a numeric criterion, cell by cell (or group by group: one angle, one spacing).  The
verdict follows from the fraction f of cells or groups where the criterion holds:

* ``agrees``    f >= 0.75
* ``partly``    0.25 <= f < 0.75
* ``disagrees`` f < 0.25

The paper's Figs. 5 and 9 plot a "mean squared error" quoted in percent ("limited around 5 %")
without its normalisation.  The claims use the relative L2 error ``rel_l2_pct``
(RMS(v_sim - v_exact) / RMS(v_exact)), the only one of the three candidates
(``metrics.ERROR_MEASURES``) under which a percentage means "the profile is that much off"
whatever its shape: a profile uniformly 5 % slow reads 5 %, where the normalised RMS error
reads 3.8 % and the MSE over max^2 0.15 % (a 5 % of the latter would be a 22 % RMS error, not
"a good agreement").  :func:`claims_table` also reports each verdict under the other two
measures and for the other comparisons (window mean, spin-up), so a reader sees which verdicts
depend on that choice.

A claim whose cells the summary lacks (no such angle, spacing or case, or a NaN where a run
should be) raises :class:`MissingCells` naming them; :func:`claims_table` turns it into the
verdict ``not evaluated`` with the missing cells in the row, never into a silent NaN.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd
import xarray as xr
from scipy.stats import spearmanr

#: error measure and comparison of the headline verdict (see the module docstring)
MEASURE = "rel_l2_pct"
COMPARISON = "snapshot"
AGREE_AT, PARTLY_AT = 0.75, 0.25
#: relative delta-nu below which the flow counts as undamped (the ``vanishes`` claim)
UNDAMPED = 0.05


class MissingCells(ValueError):
    """A claim's cells are not (all) in the summary; the message names them."""


@dataclass(frozen=True)
class Claim:
    """One claim: where the paper makes it, its words, and how it is decided."""

    id: str
    section: str
    text: str
    quantity: str
    criterion: str
    evaluate: Callable  # (Evidence) -> (list of bool per cell or group, measured text)
    needs_normal_gravity: bool = False


@dataclass
class Evidence:
    """What a claim is decided on: the summary, optionally the normal-gravity series (dims
    normal_gravity_scale, case, angle, spacing), the measure and the comparison."""

    summary: xr.Dataset
    normal_gravity: xr.Dataset | None = None
    measure: str = MEASURE
    comparison: str = COMPARISON

    def values(self, var, case, ds=None, **sel):
        """``var`` of one case at this comparison, as a DataArray over the remaining dims;
        MissingCells when a selected value or the case is absent or a cell is NaN."""
        ds = self.summary if ds is None else ds
        want = {"case": case, **sel}
        for dim, val in want.items():
            if dim not in ds.dims:
                raise MissingCells(f"the summary has no dimension {dim!r}")
            vals = [val] if np.isscalar(val) else list(val)
            have = ds[dim].values
            absent = [v for v in vals if not any(_same(v, h) for h in have)]
            if absent:
                raise MissingCells(f"{dim}={_fmt_list(absent)} not in the summary "
                                   f"(it has {_fmt_list(list(have))})")
        if self.comparison not in ds["comparison"].values:
            raise MissingCells(f"comparison={self.comparison!r} not in the summary")
        da = ds[var].sel(comparison=self.comparison).sel(
            {k: v for k, v in want.items()}, method=None)
        bad = np.argwhere(~np.isfinite(np.atleast_1d(da.values)))
        if bad.size:
            dims = da.dims or ()
            first = tuple(int(i) for i in bad[0])
            where = ", ".join(f"{d}={_fmt(da[d].values[i])}" for d, i in zip(dims, first))
            raise MissingCells(f"{var} is NaN (no run) at case={case}"
                               + (f", {where}" if where else "")
                               + f" ({len(bad)} cell(s) in all)")
        return da

    def error(self, case, **sel):
        return self.values(self.measure, case, **sel)


def _same(a, b):
    try:
        return abs(float(a) - float(b)) <= 1e-9 * max(1.0, abs(float(b)))
    except (TypeError, ValueError):
        return str(a) == str(b)


def _fmt(v):
    try:
        return f"{float(v):g}"
    except (TypeError, ValueError):
        return str(v)


def _fmt_list(vals):
    return "[" + ", ".join(_fmt(v) for v in vals) + "]"


def _angles(ev, case, pred):
    vals = [float(a) for a in ev.summary["angle"].values if pred(float(a))]
    if not vals:
        raise MissingCells(f"no angle of the summary satisfies the claim's range (case={case})")
    return vals


def _rho(x, y):
    """Spearman rank correlation (NaN for fewer than three points or a constant series)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size < 3 or np.all(y == y[0]):
        return float("nan")
    return float(spearmanr(x, y).statistic)


def _mm(s):
    return f"{1e3 * float(s):g} mm"


# ---- the criteria ------------------------------------------------------------------------------
def _very_high_at_2(case, floor, factor):
    def ev_fn(ev):
        sp = ev.summary["spacing"].values
        e2 = ev.error(case, angle=2.0)
        hi = _angles(ev, case, lambda a: a >= 5)
        rest = ev.error(case, angle=hi).max("angle")
        ok = [(float(e2.sel(spacing=s)) >= floor) and (float(e2.sel(spacing=s))
                                                         >= factor * float(rest.sel(spacing=s)))
              for s in sp]
        txt = "; ".join(f"{_mm(s)}: {float(e2.sel(spacing=s)):.3g} % vs {float(rest.sel(spacing=s)):.3g} %"
                        for s in sp)
        return ok, f"2 deg vs the largest at >= 5 deg, per spacing: {txt}"
    return ev_fn


def _below_at_ge5(case, limit):
    def ev_fn(ev):
        hi = _angles(ev, case, lambda a: a >= 5)
        e = ev.error(case, angle=hi)
        ok = list((e.values <= limit).ravel())
        worst = e.where(e == e.max(), drop=True)
        return ok, (f"max {float(e.max()):.3g} % (at {_fmt(worst['angle'].values[0])} deg, "
                    f"{_mm(worst['spacing'].values[0])}); {sum(ok)} of {len(ok)} cells <= {limit:g} %")
    return ev_fn


def _falls_with_angle(case):
    def ev_fn(ev):
        e = ev.error(case)
        ang = e["angle"].values
        rhos = {s: _rho(ang, e.sel(spacing=s).values) for s in e["spacing"].values}
        ok = [r < 0 for r in rhos.values()]
        return ok, "Spearman rho(angle, error) per spacing: " + ", ".join(
            f"{_mm(s)} {r:+.2f}" for s, r in rhos.items())
    return ev_fn


def _grows_with_spacing(case, var=None, absolute=False, angle_pred=None):
    def ev_fn(ev):
        da = ev.error(case) if var is None else ev.values(var, case)
        if absolute:
            da = abs(da)
        angs = [float(a) for a in da["angle"].values if angle_pred is None or angle_pred(float(a))]
        if not angs:
            raise MissingCells(f"no angle of the summary in the claim's range (case={case})")
        sp = da["spacing"].values
        rhos = {a: _rho(sp, da.sel(angle=a).values) for a in angs}
        ok = [r > 0 for r in rhos.values()]
        what = "|delta_nu|" if absolute else (var or ev.measure)
        return ok, f"Spearman rho(spacing, {what}) per angle: " + ", ".join(
            f"{_fmt(a)} deg {r:+.2f}" for a, r in rhos.items())
    return ev_fn


def _film_2_grows(case):
    def ev_fn(ev):
        e = ev.error(case, angle=2.0)
        sp = e["spacing"].values
        rho = _rho(sp, e.values)
        small, big = float(e.sel(spacing=sp.min())), float(e.sel(spacing=sp.max()))
        ok = [rho > 0, big >= 2.0 * small]
        return ok, (f"Spearman rho(spacing, error) {rho:+.2f}; {_mm(sp.max())} {big:.3g} % vs "
                    f"{_mm(sp.min())} {small:.3g} %")
    return ev_fn


def _no_monotone_relation_ge5(case):
    def ev_fn(ev):
        hi = _angles(ev, case, lambda a: a >= 5)
        e = ev.error(case, angle=hi)
        ok = [not bool(np.all(np.diff(e.sel(angle=a).values) > 0)) for a in hi]
        return ok, "error strictly rising with spacing at: " + (
            ", ".join(f"{_fmt(a)} deg" for a, k in zip(hi, ok) if not k) or "no angle >= 5 deg")
    return ev_fn


def _sign_without_pattern(case):
    def ev_fn(ev):
        d = ev.values("delta_nu", case).values.ravel()
        pos, neg = int(np.sum(d > 0)), int(np.sum(d < 0))
        minority = min(pos, neg) / max(d.size, 1)
        # one group: both signs in >= 20 % of the cells -> agrees; both signs, but the rarer
        # in fewer -> partly (one of two halves); one sign only -> disagrees
        ok = [minority >= 0.2] if minority >= 0.2 or minority == 0 else [True, False]
        return ok, f"delta_nu > 0 in {pos}, < 0 in {neg} of {d.size} cells"
    return ev_fn


def _amplitude_falls_with_force(ev):
    ok, parts = [], []
    for case in ev.summary["case"].values:
        d = abs(ev.values("delta_nu", str(case)))
        for s in d["spacing"].values:
            r = _rho(d["angle"].values, d.sel(spacing=s).values)
            ok.append(r < 0)
            parts.append(f"{case} {_mm(s)} {r:+.2f}")
    return ok, "Spearman rho(angle, |delta_nu|): " + ", ".join(parts)


def _dissipative_at_low_force(ev):
    ok, parts = [], []
    for case in ev.summary["case"].values:
        d = ev.values("delta_nu_rel", str(case), angle=2.0)
        for s in d["spacing"].values:
            v = float(d.sel(spacing=s))
            ok.append(v > UNDAMPED)
            parts.append(f"{case} {_mm(s)} {v:+.3g}")
    return ok, f"delta_nu/nu at 2 deg (> {UNDAMPED:g} counts): " + ", ".join(parts)


def _most_critical_0p8(case):
    def ev_fn(ev):
        hi = _angles(ev, case, lambda a: a > 2)
        d = abs(ev.values("delta_nu", case, angle=hi, spacing=ev.summary["spacing"].values))
        if not any(_same(s, 0.0008) for s in d["spacing"].values):
            raise MissingCells("spacing=[0.0008] not in the summary")
        worst = [float(d["spacing"].values[int(np.argmax(d.sel(angle=a).values))]) for a in hi]
        ok = [_same(w, 0.0008) for w in worst]
        return ok, "spacing of the largest |delta_nu| per angle: " + ", ".join(
            f"{_fmt(a)} deg {_mm(w)}" for a, w in zip(hi, worst))
    return ev_fn


def _ng(ev):
    if ev.normal_gravity is None:
        raise MissingCells("no normal-gravity runs (results/normal_gravity.nc)")
    return ev.normal_gravity


def _grows_with_normal_gravity(ev):
    ng = _ng(ev)
    ok, parts = [], []
    g = ng["normal_gravity_scale"].values
    for case in ng["case"].values:
        d = ev.values("delta_nu_rel", str(case), ds=ng)
        for a in d["angle"].values:
            for s in d["spacing"].values:
                v = d.sel(angle=a, spacing=s).values
                r = _rho(g, v)
                ok.append(bool(r > 0 and v[-1] > v[0]))
                parts.append(f"{case} {_fmt(a)} deg {_mm(s)}: " + "/".join(f"{x:+.3g}" for x in v))
    return ok, (f"delta_nu/nu at normal_gravity_scale {'/'.join(_fmt(x) for x in g)}: "
                + "; ".join(parts))


def _vanishes_without_gravity(ev):
    ng = _ng(ev)
    if not any(_same(x, 0.0) for x in ng["normal_gravity_scale"].values):
        raise MissingCells("normal_gravity_scale=[0] not in the normal-gravity runs")
    ok, parts = [], []
    for case in ng["case"].values:
        d = ev.values("delta_nu_rel", str(case), ds=ng, normal_gravity_scale=0.0)
        for a in d["angle"].values:
            for s in d["spacing"].values:
                v = float(d.sel(angle=a, spacing=s))
                ok.append(abs(v) <= UNDAMPED)
                parts.append(f"{case} {_fmt(a)} deg {_mm(s)} {v:+.3g}")
    return ok, f"delta_nu/nu without normal gravity (|.| <= {UNDAMPED:g} counts): " + ", ".join(parts)


P, FF = "poiseuille", "falling_film"
CLAIMS = (
    Claim("poiseuille_2deg_very_high", "§4.1, Fig. 5",
          "for the 2 degrees case, the error is very high", "error",
          "per spacing: error(2 deg) >= 10 % and >= 2 x the largest error at >= 5 deg",
          _very_high_at_2(P, 10.0, 2.0)),
    Claim("poiseuille_error_falls_with_angle", "§4.1, Fig. 5",
          "this error reduces as the angle increases", "error",
          "per spacing: Spearman rho(angle, error) < 0", _falls_with_angle(P)),
    Claim("poiseuille_ge5deg_around_5pct", "§4.1, Fig. 5",
          "for the cases with inclination angle higher than 5 degrees, the error is limited "
          "around 5%", "error", "every cell at >= 5 deg: error <= 6 % (5 % and a fifth)",
          _below_at_ge5(P, 6.0)),
    Claim("poiseuille_error_grows_with_spacing", "§4.1, Fig. 5",
          "in general, the error is higher for the cases with bigger particle distances",
          "error", "per angle: Spearman rho(spacing, error) > 0", _grows_with_spacing(P)),
    Claim("poiseuille_delta_nu_sign_without_pattern", "§4.1, Fig. 6",
          "for some cases the viscosity variation is positive or negative ... and the "
          "variation do not follow a pattern", "delta_nu",
          "both signs of delta_nu among the cells, the rarer in >= 20 % of them "
          "(in < 20 %: partly)", _sign_without_pattern(P)),
    Claim("poiseuille_0.8mm_most_critical", "§4.1, Fig. 6",
          "for the other cases the particle distance of 0.0008m is the most critical resolution",
          "delta_nu", "per angle > 2 deg: the largest |delta_nu| is at 0.8 mm",
          _most_critical_0p8(P)),
    Claim("film_2deg_relatively_large", "§4.2, Fig. 9",
          "For the 2 degrees case the error is relatively large", "error",
          "per spacing: error(2 deg) >= 5 % (the bound the paper gives >= 5 deg) and >= 2 x "
          "the largest error at >= 5 deg", _very_high_at_2(FF, 5.0, 2.0)),
    Claim("film_2deg_grows_with_spacing", "§4.2, Fig. 9",
          "it is remarkable the large increase of the error when the particle distance is "
          "increased", "error",
          "at 2 deg: Spearman rho(spacing, error) > 0; error(1 mm) >= 2 x error(0.2 mm)",
          _film_2_grows(FF)),
    Claim("film_no_spacing_relation_ge5deg", "§4.2, Fig. 9",
          "This direct relation between error and particle distance is not obtained in other "
          "inclination angles", "error",
          "per angle >= 5 deg: the error does not rise strictly with the spacing",
          _no_monotone_relation_ge5(FF)),
    Claim("film_ge5deg_below_5pct", "§4.2, Fig. 9",
          "the error for inclination angle larger or equal to 5 degrees are lower than 5%",
          "error", "every cell at >= 5 deg: error <= 5 %", _below_at_ge5(FF, 5.0)),
    Claim("film_delta_nu_sign_without_pattern", "§4.2, Fig. 10",
          "there is no pattern for the positive-negative variation", "delta_nu",
          "both signs of delta_nu among the cells, the rarer in >= 20 % of them "
          "(in < 20 %: partly)", _sign_without_pattern(FF)),
    Claim("film_delta_nu_grows_with_spacing", "§4.2, Fig. 10",
          "in general the bigger particle distances have a bigger viscosity variation",
          "|delta_nu|", "per angle: Spearman rho(spacing, |delta_nu|) > 0",
          _grows_with_spacing(FF, "delta_nu", absolute=True)),
    Claim("dissipative_at_low_force", "§5",
          "A dissipative behaviour was observed in this work for the lower acceleration forces",
          "delta_nu/nu", f"per case and spacing: delta_nu/nu at 2 deg > {UNDAMPED:g}",
          _dissipative_at_low_force),
    Claim("delta_nu_amplitude_falls_with_force", "§5",
          "the variation amplitude decreases with the increase of acceleration forces",
          "|delta_nu|", "per case and spacing: Spearman rho(angle, |delta_nu|) < 0",
          _amplitude_falls_with_force),
    Claim("damping_grows_with_normal_gravity", "§5",
          "this numerical damping increases when the component of acceleration in the "
          "direction perpendicular to the flow increases", "delta_nu/nu",
          "per case, angle, spacing of the normal-gravity runs: Spearman "
          "rho(normal_gravity_scale, delta_nu/nu) > 0 and delta_nu/nu at the largest scale > at 0",
          _grows_with_normal_gravity, needs_normal_gravity=True),
    Claim("damping_vanishes_without_gravity", "§5",
          "and do not occurs when gravity is neglected in the calculation", "delta_nu/nu",
          f"per case, angle, spacing: |delta_nu/nu| <= {UNDAMPED:g} at normal_gravity_scale 0",
          _vanishes_without_gravity, needs_normal_gravity=True),
)
CLAIM_IDS = tuple(c.id for c in CLAIMS)


def verdict(holds) -> str:
    """``agrees`` / ``partly`` / ``disagrees`` from the per-cell results (module docstring)."""
    holds = list(holds)
    if not holds:
        raise ValueError("a claim needs at least one cell to decide")
    f = sum(bool(h) for h in holds) / len(holds)
    return "agrees" if f >= AGREE_AT else "partly" if f >= PARTLY_AT else "disagrees"


def evaluate(claim: Claim, evidence: Evidence) -> dict:
    """One claim on the evidence: holds (k of n), the measured numbers and the verdict.
    Raises MissingCells naming what the evidence lacks."""
    try:
        holds, measured = claim.evaluate(evidence)
    except MissingCells as err:
        raise MissingCells(f"claim {claim.id!r}: {err}") from None
    return dict(holds=f"{sum(map(bool, holds))} of {len(holds)}", measured=measured,
                verdict=verdict(holds))


def _verdict_or_missing(claim, evidence):
    try:
        return evaluate(claim, evidence)
    except MissingCells as err:
        return dict(holds="", measured=f"missing: {err}", verdict="not evaluated")


def claims_table(summary: xr.Dataset, normal_gravity: xr.Dataset | None = None) -> pd.DataFrame:
    """Every claim of :data:`CLAIMS`: the headline verdict (``rel_l2_pct``, snapshot) with the
    numbers behind it, and the verdicts under the other error measures and comparisons."""
    rows = []
    comps = [str(c) for c in summary["comparison"].values]
    for claim in CLAIMS:
        head = Evidence(summary, normal_gravity)
        r = _verdict_or_missing(claim, head)
        row = dict(id=claim.id, section=claim.section, claim=claim.text,
                   quantity=claim.quantity.replace("error", f"error ({MEASURE})")
                   if claim.quantity == "error" else claim.quantity,
                   comparison=COMPARISON, criterion=claim.criterion, measured=r["measured"],
                   holds=r["holds"], verdict=r["verdict"])
        for m in ("error_pct", "mse_max2_pct"):
            if claim.quantity == "error":
                row[f"verdict_{m}"] = _verdict_or_missing(
                    claim, Evidence(summary, normal_gravity, measure=m))["verdict"]
            else:
                row[f"verdict_{m}"] = "same (not an error claim)"
        for c in ("mean", "spinup"):
            row[f"verdict_{c}"] = (_verdict_or_missing(
                claim, Evidence(summary, normal_gravity, comparison=c))["verdict"]
                if c in comps else "not evaluated")
        rows.append(row)
    return pd.DataFrame(rows)


def write_claims(summary: xr.Dataset, normal_gravity: xr.Dataset | None, path):
    """:func:`claims_table` written to ``path`` as CSV (atomically)."""
    from . import io as _io

    df = claims_table(summary, normal_gravity)
    return _io.write_text_atomic(df.to_csv(index=False), path)
