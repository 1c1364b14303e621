# Helpers of the ablation and ensemble rules (ablation.smk, ensemble.smk): config checks, path
# builders, per-run parameters.  Uses the helpers of common.smk (fmt, simulate_sets, run_options).


wildcard_constraints:
    dt=r"[0-9]+(\.[0-9]+)?(e-?[0-9]+)?",
    seed=r"[0-9]+",


ABLATION_FIGURES = ("normal_gravity", "convergence")  # results/figures/ablation_{case}_{name}.png
ABLATION_TABLES = ("error_pct", "delta_nu", "delta_nu_at_bound", "convergence_order")
ABLATION_DT_TABLES = ("error_pct", "delta_nu", "delta_nu_at_bound", "convergence_order")


def merged_timing(cfg, case, override):
    """timing.{case} with the keys of ``override[case]`` replaced (ablation / ensemble blocks)."""
    return {**cfg["timing"][case], **(override or {}).get(case, {})}


def ablation_timing(case):
    return merged_timing(config, case, config["ablation"]["timing"])


def _timing_problems(tm, key):
    te, tc, w, dt = tm["t_end"], tm["t_compare"], tm["mean_window"], tm["output_interval"]
    out = []
    if tc > te * (1 + 1e-12):
        out.append(f"config key '{key}.t_compare': {tc} is past t_end={te}")
    for nm, val in (("t_compare", tc), ("t_end", te)):
        ratio = val / dt
        if abs(ratio - round(ratio)) > 1e-6 * max(ratio, 1.0):
            out.append(f"config key '{key}.{nm}': {val} is not a multiple of output_interval={dt}")
    if w > tc * (1 + 1e-12):
        out.append(f"config key '{key}.mean_window': {w} is longer than t_compare={tc}")
    return out


def dt_study_runs(cfg):
    """(variant, dt_max, case, angle, spacing) of every run of the ablation dt study."""
    d = cfg["ablation"]["dt_study"]
    return [(v, dt, c, a, s) for v in d["variants"] for dt in d["dt_max"]
            for c in d["cases"] for a in d["angles"] for s in d["spacings"]]


def ensemble_runs(cfg):
    """(variant, case, angle, spacing, seed) of every ensemble run."""
    e = cfg["ensemble"]
    return [(v, c, a, s, n) for v in e["variants"] for c in e["cases"] for a in e["angles"]
            for s in e["spacings"] for n in e["seeds"]]


def check_ablation_config(cfg):
    """Timing, dt-study and ensemble checks (after check_config filled the schema defaults)."""
    ab, ens = cfg["ablation"], cfg["ensemble"]
    problems = []
    if ab["variants"]:
        for case in ab["cases"]:
            problems += _timing_problems(merged_timing(cfg, case, ab["timing"]),
                                         f"ablation.timing.{case}")
    d = ab["dt_study"]
    for name in d["variants"]:
        if name not in ab["variants"]:
            problems.append(f"config key 'ablation.dt_study.variants': {name!r} is not one of "
                            f"ablation.variants ({sorted(ab['variants'])})")
    if d["variants"]:
        for case in d["cases"]:
            problems += _timing_problems(merged_timing(cfg, case, ab["timing"]),
                                         f"ablation.timing.{case}")
    for name, opts in ens["variants"].items():
        try:
            Scheme.from_dict({**cfg["scheme"], **opts})
        except ConfigError as err:
            problems.append(f"config key 'ensemble.variants.{name}': {err}")
    if ens["variants"]:
        for case in ens["cases"]:
            problems += _timing_problems(merged_timing(cfg, case, ens["timing"]),
                                         f"ensemble.timing.{case}")
    def times(case, block):
        tm = merged_timing(cfg, case, block)
        return {"t_end": tm["t_end"], "output_interval": tm["output_interval"]}

    runs = [(c, a, s, {"normal_gravity_scale": d["normal_gravity_scale"], **times(c, ab["timing"])})
            for v, dt, c, a, s in dt_study_runs(cfg) if v in ab["variants"]]
    runs += [(c, a, s, {"perturbation": ens["perturbation"], "seed": n, **times(c, ens["timing"])})
             for _, c, a, s, n in ensemble_runs(cfg)]
    for case, angle, spacing, extra in runs:
        try:
            RunParams.from_dict(run_options(cfg, case, angle, spacing, extra))
        except ConfigError as err:
            problems.append(f"config keys ablation / ensemble: {err}")
    for name in d["variants"]:
        for dt in d["dt_max"]:
            try:
                Scheme.from_dict({**cfg["scheme"], **ab["variants"].get(name, {}), "dt_max": dt})
            except ConfigError as err:
                problems.append(f"config key 'ablation.dt_study.dt_max': {err}")
    if problems:
        raise WorkflowError("invalid configuration:\n  " + "\n  ".join(dict.fromkeys(problems)))


check_ablation_config(config)


def ablation_analysis_params(wildcards, timing_block, labels):
    """analyse_run keyword arguments with the case's timing taken from ``timing_block``."""
    tm = merged_timing(config, wildcards.case, timing_block)
    an = config["analysis"]
    return dict(t_compare=tm["t_compare"], mean_window=tm["mean_window"],
                eta_points=an["eta_points"], delta_nu_bounds=list(an["delta_nu_bounds"]),
                y_position=an["y_position"], labels=labels)


def ablation_outputs():
    """Every file of the `ablation` target (nothing when ablation.variants is empty)."""
    ab = config["ablation"]
    if not ab["variants"]:
        return []
    out = ["results/ablation.nc"]
    out += [f"results/tables/ablation_{v}.csv" for v in ABLATION_TABLES]
    out += [f"results/figures/ablation_{c}_{n}.png" for c in ab["cases"] for n in ABLATION_FIGURES]
    return out + ablation_dt_outputs()


def ablation_dt_outputs():
    """Every file of the dt study (target `ablation_dt`, also part of `ablation`)."""
    if not (config["ablation"]["variants"] and config["ablation"]["dt_study"]["variants"]):
        return []
    return (["results/ablation_dt.nc", "results/figures/ablation_dt_convergence.png"]
            + [f"results/tables/ablation_dt_{v}.csv" for v in ABLATION_DT_TABLES])


# ---- dt study -------------------------------------------------------------------------------
def dt_scheme_extra(w):
    return {**config["ablation"]["variants"][w.variant], "dt_max": float(w.dt)}


def dt_run_input(w):
    """The run of one dt-study point: the main ablation's run file when that run exists in the
    ablation grid with the same effective dt_max (no duplicate simulation), else its own."""
    ab, d = config["ablation"], config["ablation"]["dt_study"]
    ngs = float(d["normal_gravity_scale"])
    own_dt = Scheme.from_dict({**config["scheme"], **ab["variants"][w.variant]}).dt_max
    in_grid = (any(abs(float(g) - ngs) < 1e-12 for g in ab["normal_gravity_scales"])
               and w.case in ab["cases"]
               and any(fmt(a) == w.angle for a in ab["angles"])
               and any(fmt(s) == w.spacing for s in ab["spacings"]))
    if in_grid and abs(own_dt - float(w.dt)) <= 1e-12 * own_dt:
        return ablation_path("runs", w.variant, ngs, w.case, w.angle, w.spacing)
    return f"results/ablation_dt/runs/{w.variant}/dt{w.dt}/{w.case}/angle{w.angle}/dx{w.spacing}.nc"


def dt_analyses(wildcards=None):
    return [f"results/ablation_dt/analysis/{v}/dt{fmt(dt)}/{c}/angle{fmt(a)}/dx{fmt(s)}.nc"
            for v, dt, c, a, s in dt_study_runs(config)]


# ---- ensembles --------------------------------------------------------------------------------
def ensemble_timing(case):
    return merged_timing(config, case, config["ensemble"]["timing"])


def ensemble_path(kind, variant, case, angle, spacing, seed):
    return (f"results/ensemble/{kind}/{variant}/{case}/angle{fmt(angle)}/dx{fmt(spacing)}/"
            f"seed{int(seed)}.nc")


def ensemble_analyses(wildcards=None):
    return [ensemble_path("analysis", *r) for r in ensemble_runs(config)]


def ensemble_outputs():
    """Every file of the `ensemble` target (nothing when ensemble.variants is empty)."""
    if not config["ensemble"]["variants"]:
        return []
    return ["results/ensemble.nc", "results/tables/ensemble.csv",
            "results/figures/ensemble_delta_nu.png", "results/figures/ensemble_error.png"]
