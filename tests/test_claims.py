"""mpsflow.claims on synthetic summaries built to make each claim hold or fail."""
import numpy as np
import pytest
import xarray as xr

from mpsflow import claims
from mpsflow.claims import CLAIMS, Evidence, MissingCells, claims_table, evaluate, verdict

ANGLES = [2.0, 5.0, 7.5, 10.0, 15.0]
SPACINGS = [0.0002, 0.0005, 0.0008, 0.001]
CASES = ["poiseuille", "falling_film"]
COMPS = ["snapshot", "mean", "spinup"]


def summary(err, dnu, measures_scale=None):
    """A summary whose every error measure is ``err(case, angle, spacing)`` (in %, times a
    per-measure factor) and delta_nu/nu ``dnu(case, angle, spacing)``."""
    shape = (len(CASES), len(ANGLES), len(SPACINGS), len(COMPS))
    e = np.zeros(shape)
    d = np.zeros(shape)
    for i, c in enumerate(CASES):
        for j, a in enumerate(ANGLES):
            for k, s in enumerate(SPACINGS):
                e[i, j, k, :] = err(c, a, s)
                d[i, j, k, :] = dnu(c, a, s)
    scale = measures_scale or {}
    dims = ("case", "angle", "spacing", "comparison")
    data = {m: (dims, e * scale.get(m, 1.0)) for m in ("rel_l2_pct", "error_pct", "mse_max2_pct")}
    data["delta_nu_rel"] = (dims, d)
    data["delta_nu"] = (dims, d * 1e-3)
    return xr.Dataset(data, coords=dict(case=CASES, angle=ANGLES, spacing=SPACINGS,
                                        comparison=COMPS))


def normal_gravity(dnu_of_g):
    g = [0.0, 0.25, 0.5, 1.0]
    d = np.array([[[[[dnu_of_g(x)] * len(COMPS)] * 2] * 1] * 2 for x in g], dtype=float)
    dims = ("normal_gravity_scale", "case", "angle", "spacing", "comparison")
    return xr.Dataset({"delta_nu_rel": (dims, d), "delta_nu": (dims, d * 1e-3)},
                      coords=dict(normal_gravity_scale=g, case=CASES, angle=[2.0],
                                  spacing=[0.0005, 0.001], comparison=COMPS))


def paper_like(c, a, s):
    """Errors as the paper describes them: large at 2 deg, growing with spacing, small above."""
    if a == 2.0:
        return 20.0 + 1e4 * s if c == "poiseuille" else 6.0 + 1e4 * s
    return (2.0 + 1e3 * s) / a * 5.0


def damped(c, a, s):
    sign = 1 if (int(a * 2) + int(s * 1e4)) % 2 else -1
    return 0.5 * (2.0 / a) + sign * 0.02 * (1 + s * 1e3)


def by_id(cid):
    return next(c for c in CLAIMS if c.id == cid)


def test_verdict_thresholds():
    assert verdict([True] * 3 + [False]) == "agrees"
    assert verdict([True, False, False, False]) == "partly"
    assert verdict([True] + [False] * 4) == "disagrees"
    with pytest.raises(ValueError):
        verdict([])


def test_paper_like_summary_agrees_with_the_error_claims():
    ev = Evidence(summary(paper_like, damped), normal_gravity(lambda g: 0.3 * g))
    for cid in ("poiseuille_2deg_very_high", "poiseuille_error_falls_with_angle",
                "poiseuille_ge5deg_around_5pct", "poiseuille_error_grows_with_spacing",
                "film_2deg_relatively_large", "film_2deg_grows_with_spacing",
                "film_ge5deg_below_5pct", "dissipative_at_low_force",
                "delta_nu_amplitude_falls_with_force", "damping_grows_with_normal_gravity",
                "damping_vanishes_without_gravity"):
        assert evaluate(by_id(cid), ev)["verdict"] == "agrees", cid


def test_uniform_small_error_disagrees_with_the_damping_claims():
    flat = summary(lambda c, a, s: 1.0, lambda c, a, s: 0.01)
    ev = Evidence(flat, normal_gravity(lambda g: 0.01))
    for cid in ("poiseuille_2deg_very_high", "film_2deg_relatively_large",
                "dissipative_at_low_force", "damping_grows_with_normal_gravity"):
        assert evaluate(by_id(cid), ev)["verdict"] == "disagrees", cid
    # a flow undamped at every gravity agrees that the damping vanishes without it
    assert evaluate(by_id("damping_vanishes_without_gravity"), ev)["verdict"] == "agrees"
    # one sign of delta-nu everywhere is a pattern
    assert evaluate(by_id("poiseuille_delta_nu_sign_without_pattern"), ev)["verdict"] == "disagrees"


def test_limit_claims_count_the_cells_over_the_bound():
    # every >= 5 deg cell at 5.5 %: under the 6 % of "around 5 %", over the film's 5 %
    s = summary(lambda c, a, s_: 30.0 if a == 2 else 5.5, damped)
    ev = Evidence(s)
    assert evaluate(by_id("poiseuille_ge5deg_around_5pct"), ev)["verdict"] == "agrees"
    out = evaluate(by_id("film_ge5deg_below_5pct"), ev)
    assert out["verdict"] == "disagrees" and out["holds"] == "0 of 16"


def test_sign_claim_mixed_partly_and_one_sign():
    def mixed(frac):
        def f(c, a, s):
            k = ANGLES.index(a) * len(SPACINGS) + SPACINGS.index(s)
            return -0.1 if k < frac * 20 else 0.1
        return f
    for frac, want in ((0.5, "agrees"), (0.1, "partly"), (0.0, "disagrees")):
        ev = Evidence(summary(paper_like, mixed(frac)))
        assert evaluate(by_id("film_delta_nu_sign_without_pattern"), ev)["verdict"] == want


def test_most_critical_spacing():
    def peak_at(sp):
        return lambda c, a, s: 0.5 if abs(s - sp) < 1e-9 else 0.1
    assert evaluate(by_id("poiseuille_0.8mm_most_critical"),
                    Evidence(summary(paper_like, peak_at(0.0008))))["verdict"] == "agrees"
    assert evaluate(by_id("poiseuille_0.8mm_most_critical"),
                    Evidence(summary(paper_like, peak_at(0.001))))["verdict"] == "disagrees"


def test_missing_angle_is_named():
    s = summary(paper_like, damped).sel(angle=[5.0, 15.0])
    with pytest.raises(MissingCells, match=r"poiseuille_2deg_very_high.*angle=\[2\] not in the summary"):
        evaluate(by_id("poiseuille_2deg_very_high"), Evidence(s))


def test_nan_cell_is_named():
    s = summary(paper_like, damped)
    s["rel_l2_pct"].loc[dict(case="poiseuille", angle=10.0, spacing=0.0005)] = np.nan
    with pytest.raises(MissingCells, match=r"NaN \(no run\) at case=poiseuille, angle=10, spacing=0.0005"):
        evaluate(by_id("poiseuille_ge5deg_around_5pct"), Evidence(s))


def test_table_marks_unevaluated_claims_with_their_missing_cells():
    s = summary(paper_like, damped).sel(angle=[5.0, 15.0])
    df = claims_table(s, None)
    assert list(df["id"]) == list(claims.CLAIM_IDS)
    row = df.set_index("id").loc["poiseuille_2deg_very_high"]
    assert row["verdict"] == "not evaluated" and "angle=[2]" in row["measured"]
    ng_row = df.set_index("id").loc["damping_grows_with_normal_gravity"]
    assert ng_row["verdict"] == "not evaluated" and "normal-gravity" in ng_row["measured"]
    evaluated = df.set_index("id").loc["poiseuille_ge5deg_around_5pct"]
    assert evaluated["verdict"] == "agrees"
    assert not df["verdict"].isna().any()


def test_table_reports_measure_dependence():
    # rel L2 5.5 % (within "around 5 %"), but the normalised RMS error reads 0.73 x that and the
    # MSE over max^2 0.1 x: the film's "< 5 %" flips with the measure
    s = summary(lambda c, a, s_: 30.0 if a == 2 else 5.5, damped,
                measures_scale={"error_pct": 0.73, "mse_max2_pct": 0.1})
    df = claims_table(s, None).set_index("id")
    row = df.loc["film_ge5deg_below_5pct"]
    assert row["verdict"] == "disagrees"
    assert row["verdict_error_pct"] == "agrees" and row["verdict_mse_max2_pct"] == "agrees"
    assert df.loc["dissipative_at_low_force", "verdict_error_pct"] == "same (not an error claim)"
